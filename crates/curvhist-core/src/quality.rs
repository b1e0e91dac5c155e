//! Mesh quality from curvature spread (Sections 4.3 and 5.4): the deviations of the mixture
//! components of the whole-mesh mean-curvature histogram (Table 4a), of the regions' histograms
//! (Fig. 30, Table 4b), the verdict of eq. 10 and a physical noise estimate.
//!
//! All deviations are of normalized curvature (x mean edge length), the units of the
//! histogram and of its kernel width h.

use crate::fitting::PrimitiveType;
use crate::mixture::Mixture;
use crate::primitives::RegionPrimitive;

/// Eq. 10: good below 2 h, middle below 3 h, bad otherwise.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    Good,
    Middle,
    Bad,
    /// No deviation to judge (NaN).
    Unknown,
}

impl Verdict {
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Good => "good",
            Verdict::Middle => "middle",
            Verdict::Bad => "bad",
            Verdict::Unknown => "unknown",
        }
    }
}

/// Eq. 10 for a deviation `sigma` of a histogram built with kernel width `bandwidth`.
pub fn verdict(sigma: f64, bandwidth: f64) -> Verdict {
    let usable = sigma.is_finite() && bandwidth > 0.0;
    if !usable {
        Verdict::Unknown
    } else if sigma < 2.0 * bandwidth {
        Verdict::Good
    } else if sigma < 3.0 * bandwidth {
        Verdict::Middle
    } else {
        Verdict::Bad
    }
}

/// Table 4a: the mixture of the whole-mesh mean curvature histogram.
#[derive(Debug, Clone, PartialEq)]
pub struct MixtureQuality {
    /// Std of each component, in the order of the mixture (ascending means).
    pub stds: Vec<f64>,
    pub weights: Vec<f64>,
    pub means: Vec<f64>,
    /// Components flagged as sharp outliers (Section 4.3: a primitive gives a sharp mode,
    /// noise a smooth one): std below `sharp_ratio` x the weight-median std.
    pub outlier: Vec<bool>,
    /// Mean and weight (point-count) weighted mean of the stds, all components.
    pub mean: f64,
    pub weighted_mean: f64,
    /// The same without the outliers.
    pub mean_without_outliers: f64,
    pub weighted_mean_without_outliers: f64,
}

/// Share of the weight-median std under which a component is sharp. Default of
/// [`mixture_quality`] callers.
pub const SHARP_RATIO: f64 = 0.5;

/// Table 4a statistics of a mixture.
pub fn mixture_quality(mixture: &Mixture, sharp_ratio: f64) -> MixtureQuality {
    let stds: Vec<f64> = mixture.components.iter().map(|c| c.std).collect();
    let weights: Vec<f64> = mixture.components.iter().map(|c| c.weight).collect();
    let means: Vec<f64> = mixture.components.iter().map(|c| c.mean).collect();
    let median = weighted_median(&stds, &weights);
    let outlier: Vec<bool> = stds.iter().map(|&s| s < sharp_ratio * median).collect();
    let all = vec![false; stds.len()];
    MixtureQuality {
        mean: masked_mean(&stds, None, &all),
        weighted_mean: masked_mean(&stds, Some(&weights), &all),
        mean_without_outliers: masked_mean(&stds, None, &outlier),
        weighted_mean_without_outliers: masked_mean(&stds, Some(&weights), &outlier),
        stds,
        weights,
        means,
        outlier,
    }
}

fn weighted_median(values: &[f64], weights: &[f64]) -> f64 {
    let mut pairs: Vec<(f64, f64)> = values.iter().copied().zip(weights.iter().copied()).collect();
    pairs.retain(|(v, w)| v.is_finite() && w.is_finite() && *w > 0.0);
    if pairs.is_empty() {
        return f64::NAN;
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let total: f64 = pairs.iter().map(|p| p.1).sum();
    let mut cumulative = 0.0;
    for (v, w) in &pairs {
        cumulative += w;
        if cumulative >= 0.5 * total {
            return *v;
        }
    }
    pairs[pairs.len() - 1].0
}

fn masked_mean(values: &[f64], weights: Option<&[f64]>, skip: &[bool]) -> f64 {
    let mut sum = 0.0;
    let mut total = 0.0;
    for (i, &v) in values.iter().enumerate() {
        if skip[i] || !v.is_finite() {
            continue;
        }
        let w = weights.map_or(1.0, |w| w[i]);
        sum += w * v;
        total += w;
    }
    if total > 0.0 {
        sum / total
    } else {
        f64::NAN
    }
}

/// Table 4b and Fig. 30: region deviations and their summaries.
#[derive(Debug, Clone, PartialEq)]
pub struct RegionQuality {
    /// Regions with curvature statistics (at least one interior vertex).
    pub count: usize,
    /// Min and max of the regions' sigma_mean.
    pub min: f64,
    pub max: f64,
    /// Mean and vertex-count weighted mean of sigma_min, sigma_max and sigma_mean.
    pub mean_sigma_min: f64,
    pub mean_sigma_max: f64,
    pub mean_sigma_mean: f64,
    pub weighted_sigma_min: f64,
    pub weighted_sigma_max: f64,
    pub weighted_sigma_mean: f64,
    /// Mean of the eq. 11 coefficients, vertex weighted.
    pub weighted_quality: f64,
    /// Pooled noise sigma of the fitted regions (RMS weighted by their vertex counts), mesh
    /// units; NaN when no region was fitted.
    pub noise_sigma: f64,
    /// Vertices behind `noise_sigma`.
    pub noise_count: usize,
}

/// Summaries over regions (Table 4b).
pub fn region_quality(regions: &[RegionPrimitive]) -> RegionQuality {
    let with_stats: Vec<&RegionPrimitive> =
        regions.iter().filter(|r| r.stats.count > 0 && r.stats.mean_std.is_finite()).collect();
    let field = |f: fn(&RegionPrimitive) -> f64| -> (Vec<f64>, Vec<f64>) {
        let values = with_stats.iter().map(|r| f(r)).collect();
        let weights = with_stats.iter().map(|r| r.stats.count as f64).collect();
        (values, weights)
    };
    let none = vec![false; with_stats.len()];
    let summary = |f: fn(&RegionPrimitive) -> f64| {
        let (v, w) = field(f);
        (masked_mean(&v, None, &none), masked_mean(&v, Some(&w), &none))
    };
    let (mean_sigma_min, weighted_sigma_min) = summary(|r| r.stats.kmin_std);
    let (mean_sigma_max, weighted_sigma_max) = summary(|r| r.stats.kmax_std);
    let (mean_sigma_mean, weighted_sigma_mean) = summary(|r| r.stats.mean_std);
    let (_, weighted_quality) = summary(|r| r.quality);
    let means: Vec<f64> = with_stats.iter().map(|r| r.stats.mean_std).collect();
    let (mut squares, mut count) = (0.0, 0usize);
    for r in regions {
        if r.accepted && r.noise_source == "fit" && r.noise_sigma.is_finite() {
            squares += r.noise_sigma * r.noise_sigma * r.noise_count as f64;
            count += r.noise_count;
        }
    }
    RegionQuality {
        count: with_stats.len(),
        min: means.iter().copied().fold(f64::INFINITY, f64::min),
        max: means.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        mean_sigma_min,
        mean_sigma_max,
        mean_sigma_mean,
        weighted_sigma_min,
        weighted_sigma_max,
        weighted_sigma_mean,
        weighted_quality,
        noise_sigma: if count > 0 { (squares / count as f64).sqrt() } else { f64::NAN },
        noise_count: count,
    }
}

/// Types counted per kind among accepted regions (Table 3 style).
pub fn extracted_count(regions: &[RegionPrimitive]) -> usize {
    regions.iter().filter(|r| r.accepted && r.kind != PrimitiveType::Other).count()
}
