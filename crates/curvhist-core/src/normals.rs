//! Face and vertex normals. Eq. 3 uses vertex normals directly, so their quality decides the
//! curvature's.

use rayon::prelude::*;

use crate::mesh::Mesh;
use crate::topology::Topology;
use crate::vec3::{add, cross, dot, norm, normalized, scale, sub};
use crate::Vec3;

const UNDEFINED: Vec3 = [f64::NAN; 3];

/// How face normals are weighted into a vertex normal.
///
/// Measured effect on the curvature (`tests/geometry_accuracy.rs`): RMS error of kmin and
/// kmax in units of 1/r, one ring, irregular meshes (jittered vertices, random diagonals,
/// r / mean edge of 15 to 25; mean of 3 seeds), without and with Gaussian noise of
/// 0.05 mean edge along the normal:
///
/// | weighting | sphere r=10 | cylinder r=5 | torus R=10 r=3 | cylinder, noise | torus, noise |
/// |---|---|---|---|---|---|
/// | Area | 0.347 | 0.212 | 0.278 | 0.77 | 0.54 |
/// | Angle | 0.186 | 0.085 | 0.118 | 0.97 | 0.62 |
/// | Max | 0.000 | 0.032 | 0.025 | 1.00 | 0.66 |
///
/// Max is exact on spheres and 3 to 10 times more accurate than the others on clean
/// irregular meshes; from noise of about 0.02 mean edge on, Area is 15 to 30% better (at any
/// ring count), the others being close behind. Max is the default of
/// [`crate::curvature::CurvatureOptions`] because it loses little where it loses and gains
/// much where it gains; for raw noisy scans, Area with more rings is the better choice.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NormalWeighting {
    /// Weight by face area.
    Area,
    /// Weight by the face's angle at the vertex (Thürmer and Wüthrich 1998).
    Angle,
    /// Max (1999): weight by sin(angle) / (|e1| |e2|), exact on spheres.
    Max,
}

impl NormalWeighting {
    /// The lower-case name (`area`, `angle`, `max`).
    pub fn name(self) -> &'static str {
        match self {
            NormalWeighting::Area => "area",
            NormalWeighting::Angle => "angle",
            NormalWeighting::Max => "max",
        }
    }
}

impl std::str::FromStr for NormalWeighting {
    type Err = crate::Error;

    fn from_str(name: &str) -> crate::Result<Self> {
        match name {
            "area" => Ok(NormalWeighting::Area),
            "angle" => Ok(NormalWeighting::Angle),
            "max" => Ok(NormalWeighting::Max),
            other => Err(crate::Error::InvalidParameter(format!(
                "unknown normal weighting {other:?}: expected 'area', 'angle' or 'max'"
            ))),
        }
    }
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
            let sum = topology.vertex_faces.row(v).iter().fold([0.0; 3], |sum, &f| {
                match faces.get(f as usize).map(|face| corner_normal(vertices, face, v, weighting))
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
