//! The one error type of the core: every failure a caller can cause is a variant with a message.

use std::fmt;

/// Errors returned by the core. Display gives a one-line message for users.
#[derive(Debug, Clone, PartialEq)]
pub enum Error {
    /// The mesh has no vertices or no faces.
    EmptyMesh,
    /// A vertex coordinate is NaN or infinite.
    NonFiniteCoordinate { vertex: usize },
    /// A face refers to a vertex index that does not exist.
    FaceIndexOutOfRange { face: usize, index: i64, vertex_count: usize },
    /// An option or argument is outside its valid range.
    InvalidParameter(String),
    /// Two arrays that must have the same length do not.
    LengthMismatch { what: &'static str, expected: usize, found: usize },
    /// The computation was stopped by [`crate::cancel::request`] (e.g. Ctrl-C).
    Cancelled,
}

/// Result type of the core.
pub type Result<T> = std::result::Result<T, Error>;

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::EmptyMesh => write!(f, "mesh is empty (no vertices or no faces)"),
            Error::NonFiniteCoordinate { vertex } => {
                write!(f, "vertex {vertex} has a NaN or infinite coordinate")
            }
            Error::FaceIndexOutOfRange { face, index, vertex_count } => write!(
                f,
                "face {face} refers to vertex {index}, but the mesh has {vertex_count} vertices"
            ),
            Error::InvalidParameter(message) => write!(f, "invalid parameter: {message}"),
            Error::LengthMismatch { what, expected, found } => {
                write!(f, "{what}: expected length {expected}, found {found}")
            }
            Error::Cancelled => write!(f, "cancelled"),
        }
    }
}

impl std::error::Error for Error {}
