//! Face and vertex normals. Eq. 3 uses vertex normals directly, so their quality decides the
//! curvature's.

use rayon::prelude::*;

use crate::mesh::vec3::{add, cross, dot, norm, normalized, scale, sub};
use crate::mesh::Mesh;
use crate::topology::Topology;
use crate::Vec3;

const UNDEFINED: Vec3 = [f64::NAN; 3];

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
    let vertices = mesh.vertices();
    mesh.faces()
        .par_iter()
        .map(|&[a, b, c]| {
            let [pa, pb, pc] = [a, b, c].map(|v| vertices[v as usize]);
            normalized(cross(sub(pb, pa), sub(pc, pa))).unwrap_or(UNDEFINED)
        })
        .collect()
}

/// Unit normal of each vertex; `[NaN; 3]` where it is undefined (isolated vertex, zero sum).
///
/// `topology` must be the one built from `mesh`; vertices it does not cover get NaN.
/// Faces whose contribution is undefined (zero area, zero-length edge) are left out.
pub fn vertex_normals(mesh: &Mesh, topology: &Topology, weighting: NormalWeighting) -> Vec<Vec3> {
    let vertices = mesh.vertices();
    let faces = mesh.faces();
    let rows = topology.vertex_faces.len();
    (0..vertices.len())
        .into_par_iter()
        .map(|v| {
            if v >= rows {
                return UNDEFINED;
            }
            let sum = topology
                .vertex_faces
                .row(v)
                .iter()
                .fold([0.0; 3], |sum, &f| {
                    match faces
                        .get(f as usize)
                        .map(|face| corner_normal(vertices, face, v, weighting))
                    {
                        Some(contribution) if contribution.iter().all(|c| c.is_finite()) => {
                            add(sum, contribution)
                        }
                        _ => sum,
                    }
                });
            normalized(sum).unwrap_or(UNDEFINED)
        })
        .collect()
}

/// The face normal at corner `vertex` scaled by the weight of `weighting`. Its direction
/// follows the face orientation whatever the corner, since (e1, e2) turn like the face does.
fn corner_normal(
    vertices: &[Vec3],
    face: &[u32; 3],
    vertex: usize,
    weighting: NormalWeighting,
) -> Vec3 {
    let Some(k) = face.iter().position(|&c| c as usize == vertex) else {
        return UNDEFINED;
    };
    let corner = vertices[vertex];
    let e1 = sub(vertices[face[(k + 1) % 3] as usize], corner);
    let e2 = sub(vertices[face[(k + 2) % 3] as usize], corner);
    // |e1 x e2| = |e1| |e2| sin(angle) = twice the face area.
    let doubled_area_normal = cross(e1, e2);
    match weighting {
        NormalWeighting::Area => doubled_area_normal,
        NormalWeighting::Angle => {
            let sine_term = norm(doubled_area_normal);
            if sine_term == 0.0 {
                return [0.0; 3];
            }
            let angle = sine_term.atan2(dot(e1, e2));
            scale(doubled_area_normal, angle / sine_term)
        }
        // sin(angle) / (|e1| |e2|) times the unit normal.
        NormalWeighting::Max => scale(doubled_area_normal, 1.0 / (dot(e1, e1) * dot(e2, e2))),
    }
}
