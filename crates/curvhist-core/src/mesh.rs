//! A validated triangle mesh: finite coordinates, faces that index existing vertices.

use crate::error::{Error, Result};
use crate::vec3::Vec3;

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
        Mesh::from_signed_faces(vertices, faces)
    }

    /// Like [`Mesh::new`] but from signed indices of any width (numpy's int32 or int64):
    /// a negative index or one past the vertices is [`Error::FaceIndexOutOfRange`].
    pub fn from_signed_faces<I: Copy + Into<i64>>(
        vertices: Vec<Vec3>,
        faces: &[[I; 3]],
    ) -> Result<Self> {
        let vertex_count = vertices.len();
        let mut converted = Vec::with_capacity(faces.len());
        for (face, f) in faces.iter().enumerate() {
            let f = f.map(Into::<i64>::into);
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

    /// The faces to change in place, for the repair's orientation (which only swaps corners
    /// of a face: every index stays valid).
    pub(crate) fn faces_mut(&mut self) -> &mut [[u32; 3]] {
        &mut self.faces
    }

    pub fn vertex_count(&self) -> usize {
        self.vertices.len()
    }

    pub fn face_count(&self) -> usize {
        self.faces.len()
    }

    /// Area of every triangle: half the length of the cross product of its edges from the
    /// first corner, written out term by term in the order of `curvhist.geometry.
    /// triangle_areas`, so that both give the same bits.
    pub fn face_areas(&self) -> Vec<f64> {
        use rayon::prelude::*;
        let v = &self.vertices;
        self.faces
            .par_iter()
            .map(|&[a, b, c]| {
                let (p0, p1, p2) = (v[a as usize], v[b as usize], v[c as usize]);
                let e1 = [p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]];
                let e2 = [p2[0] - p0[0], p2[1] - p0[1], p2[2] - p0[2]];
                let cx = e1[1] * e2[2] - e1[2] * e2[1];
                let cy = e1[2] * e2[0] - e1[0] * e2[2];
                let cz = e1[0] * e2[1] - e1[1] * e2[0];
                0.5 * (cx * cx + cy * cy + cz * cz).sqrt()
            })
            .collect()
    }

    /// Per face (those numbered in `faces`, default all), the mean of a per-vertex field over
    /// its corners that hold a finite value; NaN where none does. Summed corner by corner and
    /// divided once, as `curvhist.report.style.face_mean_curvature` did in numpy (same bits).
    /// Errors: [`Error::ArrayShape`] when `per_vertex` is not one value per vertex,
    /// [`Error::FaceIndexOutOfRange`] for a face number past the faces.
    pub fn face_means(&self, per_vertex: &[f64], faces: Option<&[u32]>) -> Result<Vec<f64>> {
        use rayon::prelude::*;
        if per_vertex.len() != self.vertex_count() {
            return Err(Error::LengthMismatch {
                what: "per-vertex values",
                expected: self.vertex_count(),
                found: per_vertex.len(),
            });
        }
        let mean_of = |&[a, b, c]: &[u32; 3]| {
            // non-finite corners count as 0.0, added in corner order (the numpy sum's bits)
            let corner = |v: u32| per_vertex[v as usize];
            let (va, vb, vc) = (corner(a), corner(b), corner(c));
            let kept = |v: f64| if v.is_finite() { v } else { 0.0 };
            let count = [va, vb, vc].iter().filter(|v| v.is_finite()).count();
            let total = kept(va) + kept(vb) + kept(vc);
            if count == 0 {
                f64::NAN
            } else {
                total / count as f64
            }
        };
        let Some(chosen) = faces else {
            return Ok(self.faces.par_iter().map(mean_of).collect());
        };
        if let Some(position) = chosen.iter().position(|&f| f as usize >= self.face_count()) {
            return Err(Error::FaceIndexOutOfRange {
                face: position,
                index: i64::from(chosen[position]),
                vertex_count: self.face_count(),
            });
        }
        Ok(chosen.par_iter().map(|&f| mean_of(&self.faces[f as usize])).collect())
    }

    /// Take the arrays back.
    pub fn into_parts(self) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        (self.vertices, self.faces)
    }
}
