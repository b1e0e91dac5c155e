//! Face and vertex normals. Eq. 3 uses vertex normals directly, so their quality decides the
//! curvature's.

use crate::mesh::Mesh;
use crate::topology::Topology;
use crate::Vec3;

/// How face normals are weighted into a vertex normal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NormalWeighting {
    /// Weight by face area.
    Area,
    /// Weight by the face's angle at the vertex (Thürmer and Wüthrich 1998).
    Angle,
    /// Max (1999): weight by sin(angle) / (|e1| |e2|), exact on spheres.
    Max,
}

/// Unit normal of each face (right-hand rule); `[NaN; 3]` for zero-area faces.
pub fn face_normals(mesh: &Mesh) -> Vec<Vec3> {
    let _ = mesh;
    unimplemented!()
}

/// Unit normal of each vertex; `[NaN; 3]` where it is undefined (isolated vertex, zero sum).
pub fn vertex_normals(mesh: &Mesh, topology: &Topology, weighting: NormalWeighting) -> Vec<Vec3> {
    let _ = (mesh, topology, weighting);
    unimplemented!()
}
