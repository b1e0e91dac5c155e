//! Scale selection: the ring count of the curvature estimator chosen from the histogram
//! (Section 3.1.2's warning made a rule: the analysis breaks down when the curvature noise nears
//! the kernel width h, so the scale is widened until it does not). The dominant peak of the
//! one-ring histogram is measured (its half width at half maximum on the side away from zero,
//! the kernel's share removed); when that noise exceeds `noise_target` kernel widths, the ring
//! count is raised, each ring dividing the noise by about 2.2 (the segmentation pilot's
//! measurement on the synthetic set), up to `max_rings`.

use std::sync::Arc;

use super::options::SegmentationOptions;
use crate::curvature::Curvature;
use crate::error::Result;
use crate::histogram::{kde, Histogram};
use crate::topology::Topology;

/// Noise of the dominant peak of a histogram, in the histogram's units: the half width at half
/// maximum on the side away from zero (the folded side of a one-sided value is cut), divided by
/// `sqrt(2 ln 2)`, with the kernel's variance removed. NaN for an empty histogram.
pub fn dominant_peak_noise(histogram: &Histogram, bandwidth: f64) -> f64 {
    let d = &histogram.density;
    let Some((top, &peak)) = d.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)) else {
        return f64::NAN;
    };
    if peak.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return f64::NAN;
    }
    let half = 0.5 * peak;
    let outward_right = histogram.centers[top] >= 0.0;
    let mut i = top;
    let crossing = if outward_right {
        while i + 1 < d.len() && d[i] > half {
            i += 1;
        }
        interpolate_crossing(histogram, i - 1, i, half)
    } else {
        while i > 0 && d[i] > half {
            i -= 1;
        }
        interpolate_crossing(histogram, i + 1, i, half)
    };
    let hwhm = (crossing - histogram.centers[top]).abs();
    let sigma = hwhm / (2.0 * std::f64::consts::LN_2).sqrt();
    (sigma * sigma - bandwidth * bandwidth).max(0.0).sqrt()
}

/// Where the density crosses `level` between bins `inside` and `outside` (linear).
fn interpolate_crossing(h: &Histogram, inside: usize, outside: usize, level: f64) -> f64 {
    let (a, b) = (h.density[inside], h.density[outside]);
    let t = if a != b { ((a - level) / (a - b)).clamp(0.0, 1.0) } else { 0.0 };
    h.centers[inside] + t * (h.centers[outside] - h.centers[inside])
}

/// Measured noise reduction of the segmentation curvature per extra ring (synthetic set,
/// planar faces).
const NOISE_REDUCTION_PER_RING: f64 = 2.2;

/// The ring count the histogram asks for: from the one-ring noise of the dominant peak,
/// `1 + ceil(log(noise / target) / log(2.2))`, clamped to `[1, max_rings]`. Returns
/// (rings, one-ring noise in units of h).
pub fn choose_rings(
    one_ring_values: &[f64],
    options: &SegmentationOptions,
) -> Result<(usize, f64)> {
    let h = options.histogram.bandwidth;
    let histogram = kde(one_ring_values, &options.histogram)?;
    let noise = dominant_peak_noise(&histogram, h) / h;
    // NaN noise (an empty histogram) keeps one ring too.
    if noise.is_nan() || noise <= options.noise_target {
        return Ok((1, noise));
    }
    let extra = ((noise / options.noise_target).ln() / NOISE_REDUCTION_PER_RING.ln()).ceil();
    let rings = (1.0 + extra).clamp(1.0, options.max_rings as f64) as usize;
    Ok((rings, noise))
}

/// The curvature at the scale used, and how that scale was chosen.
pub(super) struct Scale {
    pub rings: usize,
    /// Noise of the one-ring segmentation curvature in units of h (NaN when `rings` was given).
    pub noise_one_ring: f64,
    pub curvature: Arc<Curvature>,
}

/// Curvature at `options.rings`, or at the ring count [`choose_rings`] asks for;
/// `curvature_at(rings)` gives the curvature at a ring count (computed, or shared with other
/// stages: see `super::segment_with_curvature`).
pub(super) fn curvature_at_scale(
    topology: &Topology,
    options: &SegmentationOptions,
    curvature_at: &super::CurvatureSource<'_>,
) -> Result<Scale> {
    if let Some(rings) = options.rings {
        return Ok(Scale { rings, noise_one_ring: f64::NAN, curvature: curvature_at(rings)? });
    }
    let one_ring = curvature_at(1)?;
    let one_ring_values = options.curvature.values(&one_ring, topology.mean_edge_length);
    let (rings, noise_one_ring) = choose_rings(&one_ring_values, options)?;
    if rings == 1 {
        return Ok(Scale { rings, noise_one_ring, curvature: one_ring });
    }
    // Let go of the one ring (unless the caller holds it) before the wider rings are computed:
    // the two are not held at once.
    drop((one_ring, one_ring_values));
    let curvature = curvature_at(rings)?;
    Ok(Scale { rings, noise_one_ring, curvature })
}

/// Noise of the values used, in units of h: the one-ring measurement when one ring was kept,
/// otherwise measured again on `values`.
pub(super) fn noise_used(
    scale: &Scale,
    values: &[f64],
    options: &SegmentationOptions,
) -> Result<f64> {
    if scale.rings == 1 && !scale.noise_one_ring.is_nan() {
        return Ok(scale.noise_one_ring);
    }
    let histogram = kde(values, &options.histogram)?;
    Ok(dominant_peak_noise(&histogram, options.histogram.bandwidth) / options.histogram.bandwidth)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::histogram::HistogramSpec;

    /// Deterministic normal samples (Box-Muller on a fixed LCG).
    fn gaussian(count: usize, center: f64, sigma: f64) -> Vec<f64> {
        let mut state = 12345u64;
        let mut uniform = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        (0..count)
            .map(|_| {
                let (a, b) = (uniform(), uniform());
                center + sigma * (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
            })
            .collect()
    }

    #[test]
    fn dominant_peak_noise_recovers_a_gaussian_width() {
        let sigma = 0.05;
        let values = gaussian(200_000, 0.3, sigma);
        let spec = HistogramSpec::default();
        let estimate = dominant_peak_noise(&kde(&values, &spec).unwrap(), spec.bandwidth);
        assert!((estimate / sigma - 1.0).abs() < 0.05, "estimate {estimate}");
    }

    #[test]
    fn dominant_peak_noise_of_an_empty_histogram_is_nan() {
        let spec = HistogramSpec::default();
        assert!(dominant_peak_noise(&kde(&[], &spec).unwrap(), spec.bandwidth).is_nan());
    }

    #[test]
    fn rings_grow_with_the_log_of_the_noise_and_stop_at_max_rings() {
        let options = SegmentationOptions::default();
        let h = options.histogram.bandwidth;
        // Noise / target = 0.5, 2, 6.7: 1 ring, 1 + ceil(0.88) = 2, 1 + ceil(2.41) = 4.
        let rings = |sigma: f64, options: &SegmentationOptions| {
            choose_rings(&gaussian(100_000, 0.0, sigma), options).unwrap().0
        };
        assert_eq!(rings(0.75 * h, &options), 1);
        assert_eq!(rings(3.0 * h, &options), 2);
        assert_eq!(rings(10.0 * h, &options), 4);
        assert_eq!(rings(10.0 * h, &SegmentationOptions { max_rings: 3, ..options }), 3);
    }
}
