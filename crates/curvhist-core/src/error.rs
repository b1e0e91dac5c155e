//! The one error type of the core: every failure a caller can cause is a variant with a message,
//! and every variant belongs to one of two classes ([`Error::class`]): input that cannot be
//! processed (the mesh or its arrays) or a bad option or argument. Callers classify errors by
//! this, never by their text.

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
    /// Every edge of the mesh has zero length (all its vertices coincide): no scale to measure
    /// curvature in.
    NoEdgeLength,
    /// More vertices or faces than 32-bit indices can address.
    MeshTooLarge { vertices: usize, faces: usize, limit: u64 },
    /// A table of the topology (e.g. the faces around the edges of a non-manifold fan) would
    /// hold more entries than its 32-bit offsets can address.
    TopologyTooLarge { what: &'static str, entries: u64 },
    /// An array of rows has the wrong shape (e.g. faces that are not triangles).
    ArrayShape { what: &'static str, expected: &'static str, found: Vec<usize> },
    /// An option or argument is outside its valid range (or an unknown name).
    InvalidParameter(String),
    /// Two arrays that must have the same length do not.
    LengthMismatch { what: &'static str, expected: usize, found: usize },
    /// A topology passed with a mesh was built from another mesh.
    TopologyMismatch,
    /// An array argument is not contiguous in memory.
    NotContiguous { what: &'static str },
    /// The computation was stopped by [`crate::cancel::request`] (e.g. Ctrl-C).
    Cancelled,
}

/// The two kinds of failure a caller must tell apart.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorClass {
    /// The input (a mesh, its arrays) cannot be processed: the user's data is at fault.
    Input,
    /// An option or argument is invalid: the calling code (or its settings) is at fault.
    Argument,
    /// The user asked the computation to stop.
    Cancelled,
}

impl Error {
    /// Which kind of failure this is (exhaustive: a new variant must choose).
    pub fn class(&self) -> ErrorClass {
        match self {
            Error::EmptyMesh
            | Error::NonFiniteCoordinate { .. }
            | Error::FaceIndexOutOfRange { .. }
            | Error::NoEdgeLength
            | Error::MeshTooLarge { .. }
            | Error::TopologyTooLarge { .. }
            | Error::ArrayShape { .. } => ErrorClass::Input,
            Error::InvalidParameter(_)
            | Error::LengthMismatch { .. }
            | Error::TopologyMismatch
            | Error::NotContiguous { .. } => ErrorClass::Argument,
            Error::Cancelled => ErrorClass::Cancelled,
        }
    }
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
            Error::NoEdgeLength => {
                write!(f, "mesh has no edge of positive length (all its vertices coincide)")
            }
            Error::MeshTooLarge { vertices, faces, limit } => write!(
                f,
                "the core supports fewer than {limit} vertices and faces, the mesh has \
                 {vertices} and {faces}"
            ),
            Error::TopologyTooLarge { what, entries } => write!(
                f,
                "the mesh's {what} would hold {entries} entries, more than the core's 32-bit \
                 topology can address ({})",
                u32::MAX
            ),
            Error::ArrayShape { what, expected, found } => {
                write!(f, "{what} must have shape {expected}, got {found:?}")
            }
            Error::InvalidParameter(message) => write!(f, "invalid parameter: {message}"),
            Error::LengthMismatch { what, expected, found } => {
                write!(f, "{what}: expected length {expected}, found {found}")
            }
            Error::TopologyMismatch => write!(f, "topology does not belong to this mesh"),
            Error::NotContiguous { what } => write!(f, "{what} must be a contiguous array"),
            Error::Cancelled => write!(f, "cancelled"),
        }
    }
}

impl std::error::Error for Error {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mesh_content_and_options_are_different_classes() {
        assert_eq!(Error::NoEdgeLength.class(), ErrorClass::Input);
        assert_eq!(Error::EmptyMesh.class(), ErrorClass::Input);
        assert_eq!(Error::InvalidParameter("x".into()).class(), ErrorClass::Argument);
        assert_eq!(Error::TopologyMismatch.class(), ErrorClass::Argument);
    }
}
