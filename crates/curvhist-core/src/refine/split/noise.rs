//! Tolerances of the split derived from the measured vertex noise and the mean edge length.

use super::{DISTANCE_SIGMAS, TILT_SIGMAS};

/// Tolerances derived from the measured vertex noise and the mean edge length.
pub(super) struct Noise {
    /// Vertex noise along the normal, floored at 2% of an edge (noise-free meshes still have
    /// rounding and fitting error), mesh units.
    pub(super) sigma: f64,
    /// Whether the measured noise is above that floor (a noisy mesh, not a clean tessellation).
    pub(super) measured: bool,
    /// Standard deviation of a face's mean corner distance: sigma / sqrt(3).
    pub(super) face_sigma: f64,
    /// Standard deviation of one tilt component of a face normal, radians: for corners moved
    /// by sigma along the normal, the gradient of the linear interpolant on an equilateral
    /// triangle of side e has per-axis variance 2 sigma^2 / e^2.
    pub(super) tilt: f64,
    pub(super) distance_tolerance: f64,
    /// Squared sine of the largest normal angle within the noise.
    pub(super) tilt_squared_tolerance: f64,
    /// Smallest length of a fit's size, mesh units.
    pub(super) step: f64,
}

impl Noise {
    pub(super) fn new(noise_sigma: f64, mean_edge: f64) -> Noise {
        let edge = if mean_edge.is_finite() && mean_edge > 0.0 { mean_edge } else { 1.0 };
        let floor = 0.02 * edge;
        let sigma = if noise_sigma.is_finite() { noise_sigma.max(floor) } else { floor };
        let face_sigma = sigma / 3f64.sqrt();
        let tilt = (2f64.sqrt() * sigma / edge).max(0.02);
        Noise {
            sigma,
            measured: noise_sigma.is_finite() && noise_sigma > floor,
            face_sigma,
            tilt,
            distance_tolerance: DISTANCE_SIGMAS * face_sigma,
            tilt_squared_tolerance: (TILT_SIGMAS * tilt)
                .clamp(8f64.to_radians(), 80f64.to_radians())
                .sin()
                .powi(2),
            step: 1e-3 * edge,
        }
    }
}
