//! Step 2 of the primitive detection (paper Section 4.2.1-4.2.3): the curvature statistics of
//! a region's interior vertices — the means, standard deviations and modes of its kmin, kmax
//! and mean curvature KDE histograms (Section 3.1, h = 0.01), and the robust statistics of the
//! principal curvatures re-paired by magnitude (the remedy for the min/max inversion of
//! Section 4.2.3). The tolerances of eq. 7-9 are computed from these in [`super::tolerances`].

use crate::analysis::moments;
use crate::histogram::{kde, HistogramSpec};
use crate::linalg::{scatter, symmetric_eigen};
use crate::robust::median_and_spread;
use crate::vec3::{is_finite, normalized, Vec3};

use super::CurvatureView;

/// Summary statistics of a region's curvature (normalized, x mean edge).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CurvatureStats {
    /// Interior vertices with finite curvature used.
    pub count: usize,
    /// Mean and std of the kmin, kmax and mean-curvature KDE histograms (stds include h).
    pub kmin_mean: f64,
    pub kmin_std: f64,
    pub kmax_mean: f64,
    pub kmax_std: f64,
    pub mean_mean: f64,
    pub mean_std: f64,
    /// Highest bin (mode) of the kmin and kmax histograms: where the values are, robust to the
    /// tails that border vertices add.
    pub kmin_mode: f64,
    pub kmax_mode: f64,
    /// Median and robust std (1.4826 MAD) of the curvatures re-paired by magnitude.
    pub small_median: f64,
    pub small_spread: f64,
    pub large_median: f64,
    pub large_spread: f64,
    /// Robust std of the mean curvature.
    pub mean_spread: f64,
    /// Coherence of the `small` principal directions: largest eigenvalue of their scatter over
    /// the count (1 = all parallel, as on a cylinder; 1/2 for directions spread in a plane).
    pub small_direction_coherence: f64,
}

impl CurvatureStats {
    /// The statistics of a region without interior vertex: NaN but for the count (0) and the
    /// direction coherence (0).
    fn without_interior() -> CurvatureStats {
        let nan = f64::NAN;
        CurvatureStats {
            count: 0,
            kmin_mean: nan,
            kmin_std: nan,
            kmax_mean: nan,
            kmax_std: nan,
            mean_mean: nan,
            mean_std: nan,
            kmin_mode: nan,
            kmax_mode: nan,
            small_median: nan,
            small_spread: nan,
            large_median: nan,
            large_spread: nan,
            mean_spread: nan,
            small_direction_coherence: 0.0,
        }
    }
}

/// The statistics of the `interior` vertices' curvature, normalized by `mean_edge`, and the
/// mean direction of their smaller principal curvature (the generator of a cylinder or cone).
/// Without a `histogram` spec the histogram fields (means, stds, modes of kmin, kmax and mean
/// curvature) are NaN: the fits need only the robust statistics.
pub fn region_statistics(
    curvature: &CurvatureView<'_>,
    interior: &[u32],
    mean_edge: f64,
    histogram: Option<&HistogramSpec>,
) -> (CurvatureStats, Option<Vec3>) {
    if interior.is_empty() {
        return (CurvatureStats::without_interior(), None);
    }
    let e = mean_edge;
    let c = curvature;
    let mut stats = CurvatureStats { count: interior.len(), ..Default::default() };
    let kmin: Vec<f64> = interior.iter().map(|&v| c.kmin[v as usize] * e).collect();
    let kmax: Vec<f64> = interior.iter().map(|&v| c.kmax[v as usize] * e).collect();
    let mean: Vec<f64> = kmin.iter().zip(&kmax).map(|(a, b)| 0.5 * (a + b)).collect();
    if let Some(histogram) = histogram {
        (stats.kmin_mean, stats.kmin_std, stats.kmin_mode) = histogram_summary(&kmin, histogram);
        (stats.kmax_mean, stats.kmax_std, stats.kmax_mode) = histogram_summary(&kmax, histogram);
        (stats.mean_mean, stats.mean_std, _) = histogram_summary(&mean, histogram);
    } else {
        let nan = f64::NAN;
        (stats.kmin_mean, stats.kmin_std, stats.kmin_mode) = (nan, nan, nan);
        (stats.kmax_mean, stats.kmax_std, stats.kmax_mode) = (nan, nan, nan);
        (stats.mean_mean, stats.mean_std) = (nan, nan);
    }
    let paired = MagnitudePairs::new(curvature, interior, &kmin, &kmax);
    (stats.small_median, stats.small_spread) = median_and_spread(&paired.small);
    (stats.large_median, stats.large_spread) = median_and_spread(&paired.large);
    stats.mean_spread = median_and_spread(&mean).1;
    let directions = paired.small_directions.iter().copied().filter(|d| is_finite(*d));
    let (values, vectors) = symmetric_eigen(scatter(directions, false));
    let total = values.iter().sum::<f64>();
    stats.small_direction_coherence = if total > 0.0 { values[2] / total } else { f64::NAN };
    (stats, normalized(vectors[2]))
}

/// Mean, std and mode (centre of the highest bin) of the KDE histogram of `values`.
fn histogram_summary(values: &[f64], spec: &HistogramSpec) -> (f64, f64, f64) {
    match kde(values, spec) {
        Ok(h) => {
            let m = moments(&h);
            let top = h
                .density
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.total_cmp(b.1))
                .map_or(f64::NAN, |(i, _)| h.centers[i]);
            (m.mean, m.std, top)
        }
        Err(_) => (f64::NAN, f64::NAN, f64::NAN),
    }
}

/// Each vertex's principal curvatures re-paired by magnitude (Section 4.2.3): `small` with
/// its principal direction, `large`.
struct MagnitudePairs {
    small: Vec<f64>,
    large: Vec<f64>,
    small_directions: Vec<Vec3>,
}

impl MagnitudePairs {
    fn new(c: &CurvatureView<'_>, interior: &[u32], kmin: &[f64], kmax: &[f64]) -> Self {
        let mut small = Vec::with_capacity(interior.len());
        let mut large = Vec::with_capacity(interior.len());
        let mut small_directions = Vec::with_capacity(interior.len());
        for (i, &v) in interior.iter().enumerate() {
            if kmin[i].abs() <= kmax[i].abs() {
                small.push(kmin[i]);
                large.push(kmax[i]);
                small_directions.push(c.dmin[v as usize]);
            } else {
                small.push(kmax[i]);
                large.push(kmin[i]);
                small_directions.push(c.dmax[v as usize]);
            }
        }
        MagnitudePairs { small, large, small_directions }
    }
}
