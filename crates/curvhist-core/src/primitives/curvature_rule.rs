//! Step 3 of the primitive detection: the paper's curvature rule (Section 4.2.1-4.2.3), the
//! type a region's curvature histograms give before any fit.
//!
//! plane: both histogram peaks within the eq.-7 tolerance of zero; sphere: the kmin and kmax
//! peaks closer than sigma_min + sigma_max (the eq.-8 intervals overlap), same sign; cylinder:
//! the smaller curvature within the eq.-9 tolerance of zero and the larger constant; cone: the
//! smaller zero and the larger varying; torus: the larger constant and the smaller non-zero;
//! otherwise other.

use super::region::Context;
use super::{CurvatureStats, ToleranceMode, Tolerances};
use crate::fitting::PrimitiveType;

/// A type and the sentence saying why.
type Verdict = (PrimitiveType, String);

impl Context<'_> {
    /// The paper's curvature rule (module documentation).
    pub(super) fn curvature_type(&self, s: &CurvatureStats, t: &Tolerances) -> Verdict {
        if s.count == 0 || !s.kmin_mean.is_finite() {
            return (PrimitiveType::Other, "curvature: no interior vertex".into());
        }
        self.umbilic_type(s, t).unwrap_or_else(|| self.axial_type(s, t))
    }

    /// Plane (eq. 7) or sphere (eq. 8): the two principal curvatures alike.
    fn umbilic_type(&self, s: &CurvatureStats, t: &Tolerances) -> Option<Verdict> {
        let zero_plane = t.plane_zero.max(self.options.histogram.bandwidth);
        if s.kmin_mode.abs() <= zero_plane && s.kmax_mode.abs() <= zero_plane {
            return Some((
                PrimitiveType::Plane,
                format!(
                    "curvature: plane (kmin, kmax peaks {:.3}, {:.3} within eq.7 {:.3})",
                    s.kmin_mode, s.kmax_mode, zero_plane
                ),
            ));
        }
        let similar = match self.options.mode {
            ToleranceMode::Adaptive => (s.kmax_mode - s.kmin_mode).abs() <= s.kmin_std + s.kmax_std,
            ToleranceMode::Fixed => (s.kmax_mode - s.kmin_mode).abs() <= 2.0 * t.plane_zero,
        };
        (similar && s.kmin_mode.signum() == s.kmax_mode.signum()).then(|| {
            (
                PrimitiveType::Sphere,
                format!(
                    "curvature: sphere (kmin, kmax peaks {:.3}, {:.3} in eq.8 [{:.3}, {:.3}])",
                    s.kmin_mode, s.kmax_mode, t.sphere_interval[0], t.sphere_interval[1]
                ),
            )
        })
    }

    /// Cylinder, cone (eq. 9: the smaller curvature zero), torus or other, from the
    /// curvatures paired by magnitude.
    fn axial_type(&self, s: &CurvatureStats, t: &Tolerances) -> Verdict {
        let zero = t.cylinder_zero.max(self.options.histogram.bandwidth);
        if s.small_median.abs() <= zero {
            let kind = if varies(s.large_spread, s.small_spread, s.large_median) {
                PrimitiveType::Cone
            } else {
                PrimitiveType::Cylinder
            };
            return (
                kind,
                format!(
                    "curvature: {} (small {:.3} within eq.9 {:.3}, large {:.3} +- {:.3})",
                    kind.name(),
                    s.small_median,
                    zero,
                    s.large_median,
                    s.large_spread
                ),
            );
        }
        // Torus: the tube curvature is constant; the other varies over a whole torus and is
        // (nearly) constant on a fillet strip, where both are then non-zero and different.
        if !varies(s.large_spread, s.small_spread.min(s.large_spread), s.large_median) {
            return (
                PrimitiveType::Torus,
                format!(
                    "curvature: torus (large {:.3} +- {:.3} constant, small {:.3} +- {:.3} \
                     non-zero)",
                    s.large_median, s.large_spread, s.small_median, s.small_spread
                ),
            );
        }
        (
            PrimitiveType::Other,
            format!(
                "curvature: no primitive signature (small {:.3} +- {:.3}, large {:.3} +- {:.3})",
                s.small_median, s.small_spread, s.large_median, s.large_spread
            ),
        )
    }
}

/// Whether a curvature of robust `spread` around `level` varies beyond the `noise` seen on
/// the other one (plus 5% of its size).
fn varies(spread: f64, noise: f64, level: f64) -> bool {
    spread * spread > noise * noise + (0.05 * level).powi(2)
}
