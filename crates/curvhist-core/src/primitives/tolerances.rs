//! Step 2 of the primitive detection, continued: the tolerances of a region (paper Section
//! 4.2.1-4.2.3, eq. 7-9) and the distance tolerance of its fit, from its curvature statistics
//! (adaptive mode) or from the mesh's mean edge length (fixed mode, the paper's "mesh analysis"
//! baseline).

use super::region::Context;
use super::{CurvatureStats, ToleranceMode};
use crate::fitting::PrimitiveType;

/// Ratio (robust std of normalized mean curvature) / (noise sigma / mean edge) of the
/// estimator at `rings`, measured on the planes of the synthetic set (Gaussian noise along the
/// normal, oracle regions, interior vertices; `bench/primitives_synthetic.py`).
pub fn curvature_noise_gain(rings: usize) -> f64 {
    match rings {
        0 | 1 => 0.40,
        2 => 0.165,
        3 => 0.080,
        4 => 0.048,
        r => 0.048 * (4.0 / r as f64).powi(2),
    }
}

/// Ratio of the noise spread of one principal curvature (the zero one of a cylinder) to that of
/// the mean curvature, measured alongside [`curvature_noise_gain`] (1.12-1.17 at rings 1-4).
pub const PRINCIPAL_NOISE_RATIO: f64 = 1.15;

/// Ratio for the constant (tube) curvature of a torus (measured 1.2 at rings 1-2).
pub const TUBE_NOISE_RATIO: f64 = 1.2;

/// Tolerances of a region. Curvatures normalized (x mean edge), distances in mesh units.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Tolerances {
    /// Eq. 7: (sigma_min + sigma_max) / 2 (fixed mode: the fixed curvature tolerance).
    pub plane_zero: f64,
    /// Eq. 8: [min(mu_min - s_min, mu_max - s_max), max(mu_min + s_min, mu_max + s_max)].
    pub sphere_interval: [f64; 2],
    /// Eq. 9: std of the histogram around zero (the `small` curvature: its robust spread
    /// combined with the kernel width h, i.e. the std of its KDE histogram).
    pub cylinder_zero: f64,
    /// Inlier distance.
    pub distance: f64,
    /// Noise predicted from the curvature spread (mesh units), behind the adaptive distance.
    pub curvature_noise_sigma: f64,
}

/// Eq. 7: the zero-curvature tolerance of a plane, (sigma_min + sigma_max) / 2.
pub fn plane_zero_tolerance(sigma_min: f64, sigma_max: f64) -> f64 {
    0.5 * (sigma_min + sigma_max)
}

/// Eq. 8: the curvature similarity interval of a sphere,
/// [min(mu_min - sigma_min, mu_max - sigma_max), max(mu_min + sigma_min, mu_max + sigma_max)].
pub fn sphere_interval(mu_min: f64, sigma_min: f64, mu_max: f64, sigma_max: f64) -> [f64; 2] {
    [(mu_min - sigma_min).min(mu_max - sigma_max), (mu_min + sigma_min).max(mu_max + sigma_max)]
}

impl Context<'_> {
    /// The region's tolerances given its statistics and (curvature) type.
    pub(super) fn tolerances(&self, s: &CurvatureStats, kind: PrimitiveType) -> Tolerances {
        let e = self.mean_edge;
        let gain = curvature_noise_gain(self.curvature.rings);
        // The curvature spread that is noise only, given the type: mean curvature for
        // planes, spheres and free forms, the zero curvature of cylinders and cones, the
        // constant one of tori (each scaled to the mean curvature's gain).
        let noise_spread = match kind {
            PrimitiveType::Cylinder | PrimitiveType::Cone => s.small_spread / PRINCIPAL_NOISE_RATIO,
            PrimitiveType::Torus => s.large_spread / TUBE_NOISE_RATIO,
            _ => s.mean_spread,
        };
        let curvature_noise_sigma = noise_spread / gain * e;
        match self.options.mode {
            ToleranceMode::Adaptive => Tolerances {
                plane_zero: plane_zero_tolerance(s.kmin_std, s.kmax_std),
                sphere_interval: sphere_interval(s.kmin_mean, s.kmin_std, s.kmax_mean, s.kmax_std),
                cylinder_zero: s.small_spread.hypot(self.options.histogram.bandwidth),
                distance: (self.options.inlier_sigmas * curvature_noise_sigma)
                    .max(self.options.distance_floor * e)
                    .min(self.options.distance_cap * e),
                curvature_noise_sigma,
            },
            ToleranceMode::Fixed => {
                let t = self.options.fixed_curvature_tolerance;
                let centre = 0.5 * (s.kmin_mean + s.kmax_mean);
                Tolerances {
                    plane_zero: t,
                    sphere_interval: [centre - t, centre + t],
                    cylinder_zero: t,
                    distance: self.options.fixed_distance_tolerance * e,
                    curvature_noise_sigma,
                }
            }
        }
    }
}
