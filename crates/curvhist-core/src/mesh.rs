//! A validated triangle mesh: finite coordinates, faces that index existing vertices.

use crate::error::{Error, Result};
use crate::Vec3;

/// Triangle mesh with validated indices. Faces are `[u32; 3]` (enough for 4 billion vertices).
#[derive(Debug, Clone)]
pub struct Mesh {
    vertices: Vec<Vec3>,
    faces: Vec<[u32; 3]>,
}

impl Mesh {
    /// Validate and wrap vertex and face arrays.
    ///
    /// Errors: [`Error::EmptyMesh`], [`Error::NonFiniteCoordinate`], [`Error::FaceIndexOutOfRange`].
    /// Degenerate faces are allowed here; [`crate::repair`] removes them.
    pub fn new(vertices: Vec<Vec3>, faces: Vec<[u32; 3]>) -> Result<Self> {
        if vertices.is_empty() || faces.is_empty() {
            return Err(Error::EmptyMesh);
        }
        if let Some(vertex) = vertices.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(Error::NonFiniteCoordinate { vertex });
        }
        let vertex_count = vertices.len();
        for (face, f) in faces.iter().enumerate() {
            if let Some(&index) = f.iter().find(|&&i| i as usize >= vertex_count) {
                return Err(Error::FaceIndexOutOfRange { face, index: index as i64, vertex_count });
            }
        }
        Ok(Mesh { vertices, faces })
    }

    /// Like [`Mesh::new`] but from signed 64-bit indices (as numpy gives them).
    pub fn from_i64_faces(vertices: Vec<Vec3>, faces: &[[i64; 3]]) -> Result<Self> {
        let vertex_count = vertices.len();
        let mut converted = Vec::with_capacity(faces.len());
        for (face, f) in faces.iter().enumerate() {
            if let Some(&index) = f.iter().find(|&&i| i < 0 || i as u64 >= vertex_count as u64) {
                return Err(Error::FaceIndexOutOfRange { face, index, vertex_count });
            }
            converted.push([f[0] as u32, f[1] as u32, f[2] as u32]);
        }
        Mesh::new(vertices, converted)
    }

    pub fn vertices(&self) -> &[Vec3] {
        &self.vertices
    }

    pub fn faces(&self) -> &[[u32; 3]] {
        &self.faces
    }

    pub fn vertex_count(&self) -> usize {
        self.vertices.len()
    }

    pub fn face_count(&self) -> usize {
        self.faces.len()
    }

    /// Take the arrays back.
    pub fn into_parts(self) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        (self.vertices, self.faces)
    }
}

/// Small vector helpers used across the core.
pub mod vec3 {
    use crate::Vec3;

    #[inline]
    pub fn sub(a: Vec3, b: Vec3) -> Vec3 {
        [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
    }
    #[inline]
    pub fn add(a: Vec3, b: Vec3) -> Vec3 {
        [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
    }
    #[inline]
    pub fn scale(a: Vec3, s: f64) -> Vec3 {
        [a[0] * s, a[1] * s, a[2] * s]
    }
    #[inline]
    pub fn dot(a: Vec3, b: Vec3) -> f64 {
        a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    }
    #[inline]
    pub fn cross(a: Vec3, b: Vec3) -> Vec3 {
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    }
    #[inline]
    pub fn norm(a: Vec3) -> f64 {
        dot(a, a).sqrt()
    }
    /// Unit vector, or `None` for a (near) zero vector.
    #[inline]
    pub fn normalized(a: Vec3) -> Option<Vec3> {
        let n = norm(a);
        if n > 0.0 && n.is_finite() {
            Some(scale(a, 1.0 / n))
        } else {
            None
        }
    }
}
