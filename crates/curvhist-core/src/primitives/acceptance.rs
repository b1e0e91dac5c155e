//! Step 5 of the primitive detection (paper Section 4.2, Table 3; Section 4.3 for the noise):
//! a fit is accepted ("extracted") when enough of the region's vertices lie within the distance
//! tolerance; the region's noise is the trimmed RMS of its own vertices' residuals, and its
//! quality coefficient is eq. 11.
//!
//! Beyond the paper, a fit must also explain its points *within the measured noise*
//! ([`judge_misfit`]). Two measurements, neither from the fit being judged:
//! * the mesh's vertex noise sigma, from local quadrics ([`super::vertex_noise`]): the noise
//!   a region's own residuals give is inflated when its fit is wrong, and on a free-form scan
//!   every region's fit is;
//! * the structure of the fit's residuals r_i on the region's own vertices: noise is
//!   independent from vertex to vertex, misfit is smooth along the surface. Their lag-one
//!   correlation over the region's edges, `rho = mean_edges(r_i r_j) / mean(r^2)`, is the share
//!   of the residual variance that is coherent (the decomposition of the segmentation's noise
//!   model, `refine/verify.rs`).
//!
//! A curved fit (not a plane: a plane with structured residuals is a plane with a form error,
//! its flatness) is rejected (the region is `other`) when its residuals are mostly coherent
//! (`rho > 1/2`: the misfit variance exceeds the noise variance within them) *and* their
//! trimmed sigma exceeds the vertex noise by more than `sqrt(max_misfit_ratio)` (variance
//! ratio above [`MAX_MISFIT_RATIO`], chosen by leave-one-part-out). A free-form patch fitted
//! as a large torus or cylinder fails both; a true primitive of a noisy part has white
//! residuals at the vertex noise, and a region that bleeds over a neighbour has coherent
//! residuals on a minority of its vertices only, which the trimmed sigma discounts.

use super::convexity::convexity;
use super::region::{Context, RegionPoints};
use super::PrimitiveOptions;
use super::{CurvatureStats, RegionPrimitive};
use crate::fitting::{Fit, PrimitiveType};
use crate::robust::median_abs;
use crate::topology::Topology;

/// Default of [`PrimitiveOptions::max_misfit_ratio`]: chosen by leave-one-part-out over the
/// 13 synthetic parts (`bench/misfit_loo.py`; figures in `docs/primitives.md`).
pub const MAX_MISFIT_RATIO: f64 = 2.0;

/// Floor of the mesh's noise sigma for the misfit test, x mean edge: the split's noise floor
/// (`refine/split/noise.rs`); a noise-free mesh still has rounding and fitting error.
pub const MISFIT_NOISE_FLOOR: f64 = 0.02;

/// The residuals of a fit on a region's own vertices, split into noise and misfit.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ResidualStructure {
    /// Vertices measured (the region's own, or all when fewer than 10 are its own).
    pub count: usize,
    /// Mean squared residual, mesh units squared.
    pub mean_square: f64,
    /// Lag-one correlation of the residuals along the region's edges (0 for white noise, near
    /// 1 for a smooth misfit; 0 when undefined).
    pub correlation: f64,
}

impl ResidualStructure {
    /// Residuals `distances[i]` of `vertices[i]` (ascending); edges between two of them count.
    fn measure(vertices: &[u32], distances: &[f64], topology: &Topology) -> Self {
        let n = vertices.len();
        let mean_square = distances.iter().map(|d| d * d).sum::<f64>() / n.max(1) as f64;
        let (mut lag, mut edges) = (0.0, 0usize);
        for (i, &v) in vertices.iter().enumerate() {
            for &u in topology.vertex_neighbors.row(v as usize).iter().filter(|&&u| u > v) {
                if let Ok(j) = vertices.binary_search(&u) {
                    lag += distances[i] * distances[j];
                    edges += 1;
                }
            }
        }
        let correlation = if edges > 0 && mean_square > 0.0 {
            (lag / edges as f64 / mean_square).clamp(-1.0, 1.0)
        } else {
            0.0
        };
        ResidualStructure { count: n, mean_square, correlation }
    }

    /// Variance of the spatially coherent part (misfit): `max(rho, 0) x mean(r^2)`.
    pub fn misfit_variance(&self) -> f64 {
        self.correlation.max(0.0) * self.mean_square
    }

    /// Sigma of the independent part (noise): `sqrt((1 - max(rho, 0)) x mean(r^2))`.
    pub fn noise_sigma(&self) -> f64 {
        ((1.0 - self.correlation.max(0.0)) * self.mean_square).sqrt()
    }
}

/// Residuals with a larger lag-one correlation are mostly misfit (module documentation).
pub const STRUCTURED_CORRELATION: f64 = 0.5;

/// Reject the accepted fits whose residuals are structured ([`STRUCTURED_CORRELATION`]) and
/// whose trimmed sigma squared exceeds `options.max_misfit_ratio` times the mesh's vertex noise
/// variance (`vertex_noise`, floored at [`MISFIT_NOISE_FLOOR`] mean edges); every fitted
/// region gets its ratio.
pub fn judge_misfit(
    regions: &mut [RegionPrimitive],
    vertex_noise: f64,
    mean_edge: f64,
    options: &PrimitiveOptions,
) {
    let floor = MISFIT_NOISE_FLOOR * mean_edge;
    let sigma = if vertex_noise.is_finite() { vertex_noise.max(floor) } else { floor };
    for r in regions.iter_mut().filter(|r| r.shape.is_some()) {
        r.mesh_noise_sigma = sigma;
        r.misfit_ratio = (r.noise_sigma / sigma).powi(2);
        let correlation = r.residual_structure.correlation;
        // A plane with structured residuals is a plane with a form error (its flatness, which
        // inspection measures); free forms are fitted by curved types.
        if r.accepted
            && r.kind != PrimitiveType::Plane
            && correlation > STRUCTURED_CORRELATION
            && r.misfit_ratio > options.max_misfit_ratio
        {
            r.accepted = false;
            r.kind = PrimitiveType::Other;
            r.type_reason = format!(
                "{}; rejected: structured residuals (correlation {:.2} along edges), sigma \
                 {:.3e} = {:.1} x the mesh's vertex noise {:.3e}",
                r.type_reason,
                correlation,
                r.noise_sigma,
                r.misfit_ratio.sqrt(),
                sigma
            );
        }
    }
}

/// Std of residuals: RMS of those within 4 robust sigmas of zero, corrected for the truncation
/// (x 1 / sqrt(0.99893)) and the fitted parameters (x sqrt(n / (n - p))).
pub fn trimmed_sigma(residuals: &[f64], parameters: usize) -> f64 {
    let n = residuals.len();
    if n <= parameters + 1 {
        return f64::NAN;
    }
    let robust = 1.4826 * median_abs(&mut residuals.to_vec());
    let cut = 4.0 * robust;
    let kept: Vec<f64> = residuals.iter().copied().filter(|r| r.abs() <= cut).collect();
    if kept.len() <= parameters {
        return robust;
    }
    let rms = (kept.iter().map(|r| r * r).sum::<f64>() / kept.len() as f64).sqrt();
    rms / 0.99893f64.sqrt() * (kept.len() as f64 / (kept.len() - parameters) as f64).sqrt()
}

/// Eq. 11 (paper): plane and sphere sigma_mean, cylinder max(sigma_min, sigma_max); extended
/// to cones (the zero curvature's std, eq. 9 style), tori (the constant curvature's std) and
/// other (sigma_mean). Normalized curvature units.
pub fn quality_coefficient(kind: PrimitiveType, s: &CurvatureStats) -> f64 {
    match kind {
        PrimitiveType::Plane | PrimitiveType::Sphere | PrimitiveType::Other => s.mean_std,
        PrimitiveType::Cylinder => s.kmin_std.max(s.kmax_std),
        PrimitiveType::Cone => s.small_spread,
        PrimitiveType::Torus => s.large_spread,
    }
}

impl Context<'_> {
    /// Distances, inliers, noise, convexity and the verdict of the chosen fit, into `out`.
    pub(super) fn accept(
        &self,
        out: &mut RegionPrimitive,
        region: &RegionPoints,
        (kind, fit, reason): (PrimitiveType, Fit, String),
        curvature_reason: &str,
    ) {
        let RegionPoints { vertices, points, centroid } = region;
        let shape = fit.shape.canonical(*centroid, self.mean_normal(vertices));
        out.shape = Some(shape);
        out.fitted_kind = kind;
        out.convex = convexity(&shape, points, vertices, self.curvature.normals);
        let prepared = shape.prepared();
        let distances: Vec<f64> = points.iter().map(|&p| prepared.distance(p)).collect();
        out.rms = (distances.iter().map(|d| d * d).sum::<f64>() / distances.len() as f64).sqrt();
        let tol = out.tolerances.distance;
        out.inlier_share =
            distances.iter().filter(|d| d.abs() <= tol).count() as f64 / distances.len() as f64;
        let (own_vertices, own): (Vec<u32>, Vec<f64>) = vertices
            .iter()
            .zip(&distances)
            .filter(|(&v, _)| self.owns(out.label, v))
            .map(|(&v, &d)| (v, d))
            .unzip();
        let (residuals, structure) = if own.len() >= 10 {
            let structure = ResidualStructure::measure(&own_vertices, &own, self.topology);
            (own, structure)
        } else {
            let structure = ResidualStructure::measure(vertices, &distances, self.topology);
            (distances, structure)
        };
        out.residual_structure = structure;
        out.noise_count = residuals.len();
        out.noise_sigma = trimmed_sigma(&residuals, kind.parameter_count());
        out.noise_source = "fit";
        out.accepted = out.inlier_share >= self.options.min_inlier_share;
        out.quality = quality_coefficient(kind, &out.stats);
        if out.accepted {
            out.kind = kind;
            out.type_reason = format!("{curvature_reason}; {reason}");
        } else {
            out.type_reason = format!(
                "{curvature_reason}; {reason}; rejected: only {:.0}% of the vertices within \
                 {:.3} of the {}",
                100.0 * out.inlier_share,
                tol,
                kind.name()
            );
        }
    }
}
