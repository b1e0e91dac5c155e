//! Step 5 of the primitive detection (paper Section 4.2, Table 3; Section 4.3 for the noise):
//! a fit is accepted ("extracted") when enough of the region's vertices lie within the distance
//! tolerance; the region's noise is the trimmed RMS of its own vertices' residuals, and its
//! quality coefficient is eq. 11.

use super::convexity::convexity;
use super::region::{Context, RegionPoints};
use super::{CurvatureStats, RegionPrimitive};
use crate::fitting::{Fit, PrimitiveType};
use crate::robust::median_abs;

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
        let own: Vec<f64> = vertices
            .iter()
            .zip(&distances)
            .filter(|(&v, _)| self.owns(out.label, v))
            .map(|(_, &d)| d)
            .collect();
        let residuals = if own.len() >= 10 { own } else { distances };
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
