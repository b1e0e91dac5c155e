//! Principal curvatures per vertex with the estimator of Beniere et al.: normal curvature from
//! each neighbour by eq. 3, then a least-squares fit of Euler's formula (eq. 1) in a tangent
//! frame (the linear regression of Chen and Schmitt).
//!
//! Conventions: outward normals give convex curvature positive (a sphere of radius r gives
//! +1/r); curvatures are in inverse mesh units; `kmin <= kmax`; the principal directions are
//! unit tangent vectors whose sign is arbitrary.

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::mesh::Mesh;
use crate::normals::NormalWeighting;
use crate::topology::{RingScratch, Topology};
use crate::vec3::{cross, dot, normalized, sub};
use crate::Vec3;

/// Options of the curvature estimator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurvatureOptions {
    /// Neighbourhood of the eq.-3 samples, in rings of the mesh graph (1 = one ring, the
    /// neighbours of the paper). Default 1; must be at least 1.
    ///
    /// Raising it averages noise out, at a cost linear in the number of samples (about 6, 18,
    /// 36, 60 for rings 1 to 4). One ring is very sensitive to noise: measured RMS (median)
    /// error of kmin and kmax in units of 1/r, Max normals, irregular meshes with
    /// r / mean edge of about 25 (sphere) and 15 (cylinder), vertices moved along the normal
    /// by Gaussian noise of sigma x mean edge (`tests/geometry_accuracy.rs`):
    ///
    /// | surface | sigma | rings 1 | rings 2 | rings 3 | rings 4 |
    /// |---|---|---|---|---|---|
    /// | sphere r=10 | 0 | 0.000 | 0.000 | 0.000 | 0.000 |
    /// | sphere r=10 | 0.05 | 3.61 (0.80) | 0.57 (0.28) | 0.29 (0.14) | 0.17 (0.08) |
    /// | sphere r=10 | 0.15 | 8.49 (2.12) | 1.44 (0.76) | 0.72 (0.37) | 0.44 (0.22) |
    /// | sphere r=10 | 0.30 | 13.7 (3.28) | 2.21 (1.24) | 1.15 (0.63) | 0.72 (0.39) |
    /// | cylinder r=5 | 0 | 0.032 | 0.007 | 0.004 | 0.002 |
    /// | cylinder r=5 | 0.05 | 2.14 (0.36) | 0.22 (0.14) | 0.11 (0.07) | 0.07 (0.05) |
    /// | cylinder r=5 | 0.15 | 3.00 (1.01) | 0.57 (0.36) | 0.29 (0.19) | 0.18 (0.12) |
    /// | cylinder r=5 | 0.30 | 4.90 (1.63) | 0.87 (0.57) | 0.43 (0.29) | 0.27 (0.18) |
    ///
    /// Wider rings also blur curvature across sharp edges between primitives, which these
    /// smooth test surfaces do not show.
    pub rings: usize,
    /// Weighting of the vertex normals. Default [`NormalWeighting::Max`], see there for the
    /// comparison.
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
    /// The vertex normals the estimate used, scaled to unit length (NaN where zero or NaN).
    pub normals: Vec<Vec3>,
    /// Vertices where the fit was undefined (NaN).
    pub undefined_count: usize,
}

/// Weight of each eq.-3 sample in the least-squares fit of eq. 1, `d` being the distance from
/// the vertex to the neighbour.
///
/// Uniform is the most accurate in every case measured (`tests/geometry_accuracy.rs`: sphere,
/// cylinder, torus, rings 1 to 4, noise 0 to 0.3 mean edge); distance weights throw away
/// the averaging that the outer rings bring. Cylinder r=5, Max normals, RMS error in units of
/// 1/r at rings 1 / 2 / 4:
///
/// | weighting | no noise | noise 0.15 mean edge |
/// |---|---|---|
/// | Uniform | 0.032 / 0.007 / 0.002 | 3.00 / 0.57 / 0.18 |
/// | 1 / d | 0.034 / 0.011 / 0.006 | 3.04 / 0.72 / 0.33 |
/// | 1 / d^2 | 0.037 / 0.019 / 0.014 | 3.12 / 0.98 / 0.65 |
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SampleWeighting {
    /// Every neighbour counts the same.
    Uniform,
    /// Weight 1 / d.
    InverseDistance,
    /// Weight 1 / d^2.
    InverseSquaredDistance,
}

impl SampleWeighting {
    #[inline]
    fn weight(self, squared_distance: f64) -> f64 {
        match self {
            SampleWeighting::Uniform => 1.0,
            SampleWeighting::InverseDistance => 1.0 / squared_distance.sqrt(),
            SampleWeighting::InverseSquaredDistance => 1.0 / squared_distance,
        }
    }
}

/// The sample weighting [`principal_curvatures`] uses.
pub const DEFAULT_SAMPLE_WEIGHTING: SampleWeighting = SampleWeighting::Uniform;

/// Below this reciprocal condition of the fit (see [`EulerFit::solve`]) the sample directions
/// are too close to parallel to separate the three coefficients of eq. 1.
const MIN_FIT_CONDITION: f64 = 1e-6;

/// A neighbour whose offset is this close to the normal (|tangent part|^2 / |offset|^2)
/// carries no usable direction.
const MIN_TANGENT_FRACTION: f64 = 1e-6;

/// Estimate principal curvatures with given vertex normals.
///
/// `rings`: neighbourhood of the samples in graph rings, see [`CurvatureOptions::rings`].
/// Vertices with fewer than 3 usable samples, nearly parallel sample directions or a NaN
/// normal get NaN and are counted in `undefined_count`. Errors: [`Error::InvalidParameter`] for
/// `rings = 0`, [`Error::LengthMismatch`] if `normals` or `topology` do not match the mesh.
pub fn principal_curvatures(
    mesh: &Mesh,
    topology: &Topology,
    normals: &[Vec3],
    rings: usize,
) -> Result<Curvature> {
    principal_curvatures_weighted(mesh, topology, normals, rings, DEFAULT_SAMPLE_WEIGHTING)
}

/// [`principal_curvatures`] with an explicit weighting of the least-squares samples.
pub fn principal_curvatures_weighted(
    mesh: &Mesh,
    topology: &Topology,
    normals: &[Vec3],
    rings: usize,
    sample_weighting: SampleWeighting,
) -> Result<Curvature> {
    check_inputs(mesh, topology, normals, rings)?;
    // Eq. 3 needs unit normals: a sphere's N = (P - C) / r is what makes it give 1 / r.
    let normals: Vec<Vec3> =
        normals.par_iter().map(|&n| normalized(n).unwrap_or([f64::NAN; 3])).collect();
    let estimator =
        Estimator { points: mesh.vertices(), normals: &normals, topology, rings, sample_weighting };
    // Enough vertices per task that the per-task scratch costs nothing next to the work.
    const VERTICES_PER_TASK: usize = 4096;
    let ((kmin, kmax), (dmin, dmax)): PrincipalColumns = (0..mesh.vertex_count())
        .into_par_iter()
        .with_min_len(VERTICES_PER_TASK)
        .map_init(RingScratch::new, |scratch, v| {
            let cancelled = crate::cancel::is_requested(); // then skip: check() below says so
            let p = if cancelled { None } else { estimator.at_vertex(v, scratch) };
            let p = p.unwrap_or(Principal::UNDEFINED);
            ((p.kmin, p.kmax), (p.dmin, p.dmax))
        })
        .unzip();
    crate::cancel::check()?;
    Ok(Curvature {
        mean: kmin.par_iter().zip(&kmax).map(|(k1, k2)| 0.5 * (k1 + k2)).collect(),
        gauss: kmin.par_iter().zip(&kmax).map(|(k1, k2)| k1 * k2).collect(),
        undefined_count: kmin.par_iter().filter(|k| k.is_nan()).count(),
        kmin,
        kmax,
        dmin,
        dmax,
        normals,
    })
}

/// (kmin, kmax), (dmin, dmax): one entry a vertex.
type PrincipalColumns = ((Vec<f64>, Vec<f64>), (Vec<Vec3>, Vec<Vec3>));

/// Normals and principal curvatures in one call.
pub fn compute(mesh: &Mesh, topology: &Topology, options: &CurvatureOptions) -> Result<Curvature> {
    let normals = crate::normals::vertex_normals(mesh, topology, options.normal_weighting);
    principal_curvatures(mesh, topology, &normals, options.rings)
}

fn check_inputs(mesh: &Mesh, topology: &Topology, normals: &[Vec3], rings: usize) -> Result<()> {
    if rings == 0 {
        return Err(Error::InvalidParameter("rings must be at least 1".into()));
    }
    let vertex_count = mesh.vertex_count();
    if normals.len() != vertex_count {
        return Err(Error::LengthMismatch {
            what: "normals",
            expected: vertex_count,
            found: normals.len(),
        });
    }
    let adjacency = &topology.vertex_neighbors;
    if adjacency.len() != vertex_count {
        return Err(Error::LengthMismatch {
            what: "topology vertex rows",
            expected: vertex_count,
            found: adjacency.len(),
        });
    }
    let consistent = adjacency.offsets.last().map(|&o| o as usize) == Some(adjacency.indices.len())
        && adjacency.offsets.windows(2).all(|w| w[0] <= w[1])
        && adjacency.indices.iter().all(|&v| (v as usize) < vertex_count);
    if !consistent {
        return Err(Error::TopologyMismatch);
    }
    Ok(())
}

/// Principal curvatures and directions of one vertex.
#[derive(Debug, Clone, Copy)]
struct Principal {
    kmin: f64,
    kmax: f64,
    dmin: Vec3,
    dmax: Vec3,
}

impl Principal {
    const UNDEFINED: Principal =
        Principal { kmin: f64::NAN, kmax: f64::NAN, dmin: [f64::NAN; 3], dmax: [f64::NAN; 3] };
}

/// Everything the per-vertex estimate reads.
struct Estimator<'a> {
    points: &'a [Vec3],
    normals: &'a [Vec3],
    topology: &'a Topology,
    rings: usize,
    sample_weighting: SampleWeighting,
}

impl Estimator<'_> {
    fn at_vertex(&self, vertex: usize, scratch: &mut RingScratch) -> Option<Principal> {
        let normal = self.normals[vertex];
        if !normal.iter().all(|c| c.is_finite()) {
            return None;
        }
        let frame = TangentFrame::around(normal)?;
        let point = self.points[vertex];
        let mut fit = EulerFit::default();
        for &neighbor in self.topology.ring_neighborhood(vertex, self.rings, scratch) {
            let neighbor = neighbor as usize;
            self.add_sample(
                &mut fit,
                &frame,
                point,
                normal,
                self.points[neighbor],
                self.normals[neighbor],
            );
        }
        let [a, b, c] = fit.solve()?;
        Some(frame.principal(a, b, c))
    }

    /// One eq.-3 sample: normal curvature towards the neighbour, at the angle of the
    /// neighbour's offset projected on the tangent plane.
    #[inline]
    fn add_sample(
        &self,
        fit: &mut EulerFit,
        frame: &TangentFrame,
        point: Vec3,
        normal: Vec3,
        neighbor_point: Vec3,
        neighbor_normal: Vec3,
    ) {
        let offset = sub(neighbor_point, point);
        let squared_distance = dot(offset, offset);
        let normal_curvature = dot(offset, sub(neighbor_normal, normal)) / squared_distance; // eq. 3
        let (x, y) = (dot(offset, frame.e1), dot(offset, frame.e2));
        let squared_tangent = x * x + y * y;
        if !normal_curvature.is_finite()
            || squared_tangent <= MIN_TANGENT_FRACTION * squared_distance
        {
            return;
        }
        let inverse_length = 1.0 / squared_tangent.sqrt();
        let (cos, sin) = (x * inverse_length, y * inverse_length);
        fit.add(cos, sin, normal_curvature, self.sample_weighting.weight(squared_distance));
    }
}

/// Orthonormal tangent basis (e1, e2) with e1 x e2 = normal.
struct TangentFrame {
    e1: Vec3,
    e2: Vec3,
}

impl TangentFrame {
    fn around(normal: Vec3) -> Option<TangentFrame> {
        // Cross with the coordinate axis least aligned with the normal: never near zero.
        let smallest = (0..3).min_by(|&i, &j| normal[i].abs().total_cmp(&normal[j].abs()))?;
        let mut axis = [0.0; 3];
        axis[smallest] = 1.0;
        let e1 = normalized(cross(axis, normal))?;
        Some(TangentFrame { e1, e2: cross(normal, e1) })
    }

    /// Eigen-decomposition of the second fundamental form [[a, b], [b, c]] in this frame.
    fn principal(&self, a: f64, b: f64, c: f64) -> Principal {
        let mean = 0.5 * (a + c);
        let half_difference = 0.5 * (a - c);
        let radius = half_difference.hypot(b);
        // Eigenvector of kmax = mean + radius, from whichever row of (A - kmax I) is better
        // conditioned; any direction will do at an umbilic (radius = 0).
        let (x, y) = if half_difference >= 0.0 {
            (half_difference + radius, b)
        } else {
            (b, radius - half_difference)
        };
        let length = x.hypot(y);
        let (x, y) = if length > 0.0 { (x / length, y / length) } else { (1.0, 0.0) };
        let along = |u: f64, v: f64| [0, 1, 2].map(|i| u * self.e1[i] + v * self.e2[i]);
        Principal {
            kmin: mean - radius,
            kmax: mean + radius,
            dmin: along(-y, x),
            dmax: along(x, y),
        }
    }
}

/// Normal equations of the weighted least-squares fit of eq. 1 written as
/// k_n = a cos^2(phi) + 2 b cos(phi) sin(phi) + c sin^2(phi).
#[derive(Default)]
struct EulerFit {
    /// Upper triangle of sum w u u^T with u = (cos^2, 2 cos sin, sin^2): m00 m01 m02 m11 m12 m22.
    gram: [f64; 6],
    /// sum w u k_n.
    rhs: [f64; 3],
    samples: usize,
}

impl EulerFit {
    #[inline]
    fn add(&mut self, cos: f64, sin: f64, normal_curvature: f64, weight: f64) {
        let u = [cos * cos, 2.0 * cos * sin, sin * sin];
        let g = &mut self.gram;
        g[0] += weight * u[0] * u[0];
        g[1] += weight * u[0] * u[1];
        g[2] += weight * u[0] * u[2];
        g[3] += weight * u[1] * u[1];
        g[4] += weight * u[1] * u[2];
        g[5] += weight * u[2] * u[2];
        for (r, ui) in self.rhs.iter_mut().zip(u) {
            *r += weight * ui * normal_curvature;
        }
        self.samples += 1;
    }

    /// (a, b, c) by Cramer's rule, or `None` with fewer than 3 samples or when the Gram
    /// matrix is ill-conditioned. The reciprocal condition used is det / (trace / 3)^3: the
    /// product of the eigenvalues over the cube of their mean, 1 for perfectly spread
    /// directions, near 0 when one eigenvalue is tiny.
    fn solve(&self) -> Option<[f64; 3]> {
        if self.samples < 3 {
            return None;
        }
        let [m00, m01, m02, m11, m12, m22] = self.gram;
        let cofactor00 = m11 * m22 - m12 * m12;
        let cofactor01 = m02 * m12 - m01 * m22;
        let cofactor02 = m01 * m12 - m02 * m11;
        let determinant = m00 * cofactor00 + m01 * cofactor01 + m02 * cofactor02;
        let mean_eigenvalue = (m00 + m11 + m22) / 3.0;
        let condition = determinant / (mean_eigenvalue * mean_eigenvalue * mean_eigenvalue);
        if condition.is_nan() || condition <= MIN_FIT_CONDITION {
            return None;
        }
        let cofactor11 = m00 * m22 - m02 * m02;
        let cofactor12 = m01 * m02 - m00 * m12;
        let cofactor22 = m00 * m11 - m01 * m01;
        let [r0, r1, r2] = self.rhs;
        let inverse_det = 1.0 / determinant;
        Some([
            (cofactor00 * r0 + cofactor01 * r1 + cofactor02 * r2) * inverse_det,
            (cofactor01 * r0 + cofactor11 * r1 + cofactor12 * r2) * inverse_det,
            (cofactor02 * r0 + cofactor12 * r1 + cofactor22 * r2) * inverse_det,
        ])
    }
}
