//! Principal curvatures per vertex with the estimator of Beniere et al.: normal curvature from
//! each neighbour by eq. 3, then a least-squares fit of Euler's formula (eq. 1) in a tangent
//! frame (the linear regression of Chen and Schmitt).

use crate::error::Result;
use crate::mesh::Mesh;
use crate::normals::NormalWeighting;
use crate::topology::Topology;
use crate::Vec3;

/// Options of the curvature estimator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurvatureOptions {
    /// Neighbourhood of the eq.-3 samples, in rings of the mesh graph (1 = one ring).
    pub rings: usize,
    /// Weighting of the vertex normals.
    pub normal_weighting: NormalWeighting,
}

impl Default for CurvatureOptions {
    fn default() -> Self {
        CurvatureOptions { rings: 1, normal_weighting: NormalWeighting::Max }
    }
}

/// Per-vertex curvature. Undefined vertices hold NaN in every field.
#[derive(Debug, Clone)]
pub struct Curvature {
    pub kmin: Vec<f64>,
    pub kmax: Vec<f64>,
    /// (kmin + kmax) / 2.
    pub mean: Vec<f64>,
    /// kmin * kmax.
    pub gauss: Vec<f64>,
    /// Unit principal directions (tangent), `dmin` for `kmin`.
    pub dmin: Vec<Vec3>,
    pub dmax: Vec<Vec3>,
    /// The vertex normals the estimate used.
    pub normals: Vec<Vec3>,
    /// Vertices where the fit was undefined (NaN).
    pub undefined_count: usize,
}

/// Estimate principal curvatures with given vertex normals.
pub fn principal_curvatures(
    mesh: &Mesh,
    topology: &Topology,
    normals: &[Vec3],
    rings: usize,
) -> Result<Curvature> {
    let _ = (mesh, topology, normals, rings);
    unimplemented!()
}

/// Normals and principal curvatures in one call.
pub fn compute(mesh: &Mesh, topology: &Topology, options: &CurvatureOptions) -> Result<Curvature> {
    let normals = crate::normals::vertex_normals(mesh, topology, options.normal_weighting);
    principal_curvatures(mesh, topology, &normals, options.rings)
}
