//! Histogram analysis (Section 3.2): second derivative (eq. 6), robust peaks and valleys,
//! statistics, and the mixture started from the valleys.
//!
//! # Rules
//!
//! * **Robust extrema (Sec. 3.2.1).** A peak is a bin where the second derivative D2 is the
//!   minimum of the window `[i - w, i + w]` and negative; a valley is where D2 is the maximum of
//!   the window and positive (ties go to the leftmost bin).
//! * **Alignment with the density.** The paper's peaks and valleys are bins above (below) their
//!   neighbours; D2 only makes their detection robust. So each D2 extremum is moved to the
//!   density extremum of its run of constant D2 sign (the concave run for a peak, the convex run
//!   for a valley) when the run holds one strictly inside it: the top of the bump, the density
//!   minimum between two overlapping modes. A concave run without a density maximum (a
//!   shoulder) gives no peak: in a sampled KDE, D2 crosses zero at every inflection and its
//!   noise makes such runs everywhere (measured: "shoulders" at 24% of the top on 20K samples).
//!   A convex run without a density minimum keeps its D2 maximum as the valley: the foot of an
//!   isolated bump (at about `mean +- sqrt(3) std` of a Gaussian, where the density is
//!   `exp(-3/2) = 0.22` of its top). Several D2 extrema of one run become one extremum.
//! * **Empty tails.** A bin is ignored when both its density and its |D2| are below
//!   `NEGLIGIBLE = 1e-9` of their maxima over the histogram. That is far above rounding
//!   (1e-16 relative) and the kernel truncation of [`crate::histogram`] (1e-18), and far below
//!   the bump of a single sample among up to 10^9 (whose top is about 1/n of the maximum), so
//!   it removes only the numerical noise of the flat, empty tails.
//!
//! Two selections of valleys serve different purposes:
//!
//! * [`significant_valleys`], for thresholds (Sec. 4.1.1): the segmentation pilot found that
//!   the literal extreme valleys are the feet of sparse tail bumps, which split nothing. It keeps
//!   valleys whose density is at most a fraction (default [`DEFAULT_VALLEY_FRACTION`] = 0.3) of
//!   the dominant peak, and one valley, the lowest, per gap between consecutive peaks.
//! * [`mode_boundaries`], for the mixture start (Sec. 3.2.2): the deepest valley (lowest bin)
//!   between each pair of consecutive peaks, none outside them, so that the consecutive valley
//!   pairs of [`initial_from_valleys`] (the histogram ends count as valleys) give exactly one
//!   interval, tails included, per mode.

use crate::error::{Error, Result};
use crate::histogram::Histogram;
use crate::mixture::{fit_em, initial_from_valleys, Mixture};

/// Options of the analysis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnalysisOptions {
    /// Half-width, in bins, of the sliding window of the robust extrema ("small sliding windows").
    pub window: usize,
    /// Fit the Gaussian mixture (EM) after finding the valleys.
    pub fit_mixture: bool,
    /// EM iteration limit.
    pub max_em_iterations: usize,
    /// Share of the histogram's mass a mode must hold to be significant ([`significant_modes`]).
    pub min_mode_mass: f64,
}

impl Default for AnalysisOptions {
    fn default() -> Self {
        AnalysisOptions {
            window: 3,
            fit_mixture: true,
            max_em_iterations: 200,
            min_mode_mass: DEFAULT_MIN_MODE_MASS,
        }
    }
}

/// Robust peaks and valleys of a histogram, as bin indices, ascending.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Extrema {
    pub peaks: Vec<usize>,
    pub valleys: Vec<usize>,
}

/// Mean and standard deviation of the distribution a histogram describes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Moments {
    pub mean: f64,
    pub std: f64,
}

/// Everything Section 3.2 derives from one histogram.
#[derive(Debug, Clone, PartialEq)]
pub struct HistogramAnalysis {
    /// The robust extrema of Sec. 3.2.1, every one of them.
    pub extrema: Extrema,
    /// The peaks whose mode holds at least `min_mode_mass`, the deepest valley between each
    /// consecutive pair and the outer feet ([`significant_modes`]).
    pub significant: Extrema,
    pub moments: Moments,
    /// `None` when the histogram is empty or `fit_mixture` is off.
    pub mixture: Option<Mixture>,
}

/// Default of [`significant_valleys`]: the segmentation pilot's 0.3 of the dominant peak.
pub const DEFAULT_VALLEY_FRACTION: f64 = 0.3;

/// Default of [`AnalysisOptions::min_mode_mass`]: a mode must hold 0.5% of the values.
pub const DEFAULT_MIN_MODE_MASS: f64 = 0.005;

/// Relative level of density and |D2| below which a bin is empty tail (see the module notes).
const NEGLIGIBLE: f64 = 1e-9;

/// Relative change of the log-likelihood at which [`analyze`] stops EM.
const EM_TOLERANCE: f64 = 1e-8;

/// Second derivative of eq. 6: `D2(i) = H(i+1) + H(i-1) - 2 H(i)`; zero at both ends.
pub fn second_derivative(density: &[f64]) -> Vec<f64> {
    let mut d2 = vec![0.0; density.len()];
    if density.len() >= 3 {
        let interior = &mut d2[1..density.len() - 1];
        for (value, h) in interior.iter_mut().zip(density.windows(3)) {
            *value = h[2] + h[0] - 2.0 * h[1];
        }
    }
    d2
}

/// Robust peaks and valleys from the second derivative (Section 3.2.1), with `window` the
/// half-width of the sliding window in bins (0 accepts every sign-correct bin; larger windows
/// ignore fluctuations narrower than the window). See the module notes for the rules.
pub fn peaks_and_valleys(density: &[f64], window: usize) -> Extrema {
    let d2 = second_derivative(density);
    let informative = informative_bins(density, &d2);
    let negated_d2: Vec<f64> = d2.iter().map(|v| -v).collect();

    let mut peaks: Vec<usize> = window_minima(&d2, window)
        .filter(|&i| informative[i])
        .filter_map(|i| density_top(density, &d2, i))
        .collect();
    let mut valleys: Vec<usize> = window_minima(&negated_d2, window)
        .filter(|&i| informative[i])
        .map(|i| align_valley(density, &d2, i))
        .collect();
    peaks.dedup();
    valleys.dedup();
    Extrema { peaks, valleys }
}

/// Bins that are not empty tail: density or |D2| at least `NEGLIGIBLE` of its maximum.
fn informative_bins(density: &[f64], d2: &[f64]) -> Vec<bool> {
    let density_max = density.iter().fold(0.0_f64, |m, &h| m.max(h));
    let d2_max = d2.iter().fold(0.0_f64, |m, &v| m.max(v.abs()));
    density
        .iter()
        .zip(d2)
        .map(|(&h, &v)| h > NEGLIGIBLE * density_max || v.abs() > NEGLIGIBLE * d2_max)
        .collect()
}

/// Negative bins that are the leftmost minimum of their window `[i - w, i + w]`, ascending.
fn window_minima(values: &[f64], window: usize) -> impl Iterator<Item = usize> + '_ {
    (0..values.len()).filter(move |&i| {
        let lo = i.saturating_sub(window);
        let hi = i.saturating_add(window).min(values.len() - 1);
        let v = values[i];
        v < 0.0
            && values[lo..i].iter().all(|&u| v < u)
            && values[i + 1..=hi].iter().all(|&u| v <= u)
    })
}

/// The bins around `i` whose D2 has the same sign as `d2[i]`, as an inclusive range.
fn sign_run(d2: &[f64], i: usize) -> (usize, usize) {
    let same_sign = |j: usize| (d2[j] > 0.0) == (d2[i] > 0.0) && d2[j] != 0.0;
    let mut start = i;
    while start > 0 && same_sign(start - 1) {
        start -= 1;
    }
    let mut end = i;
    while end + 1 < d2.len() && same_sign(end + 1) {
        end += 1;
    }
    (start, end)
}

/// The density maximum of the concave run of `i`, if strictly inside the run.
fn density_top(density: &[f64], d2: &[f64], i: usize) -> Option<usize> {
    let (start, end) = sign_run(d2, i);
    let top =
        (start..=end).fold(start, |best, j| if density[j] > density[best] { j } else { best });
    (start < top && top < end).then_some(top)
}

/// The density minimum of the convex run of `i` when it is strictly inside the run, else `i`.
fn align_valley(density: &[f64], d2: &[f64], i: usize) -> usize {
    let (start, end) = sign_run(d2, i);
    let bottom =
        (start..=end).fold(start, |best, j| if density[j] < density[best] { j } else { best });
    if start < bottom && bottom < end {
        bottom
    } else {
        i
    }
}

/// Valleys usable as segmentation thresholds (Sec. 4.1.1, pruned as the pilot found necessary):
/// those whose density is at most `fraction` of the highest peak (of the whole density when
/// there is no peak), then, within each gap between consecutive peaks (and before the first and
/// after the last peak), only the lowest. Raising `fraction` keeps shallower valleys.
///
/// Errors: `InvalidParameter` when `fraction` is not in (0, 1] or an index is out of range.
pub fn significant_valleys(
    density: &[f64],
    extrema: &Extrema,
    fraction: f64,
) -> Result<Vec<usize>> {
    if !(fraction > 0.0 && fraction <= 1.0) {
        return Err(Error::InvalidParameter(format!(
            "valley fraction must be in (0, 1], got {fraction}"
        )));
    }
    check_indices(density, extrema)?;
    let dominant = if extrema.peaks.is_empty() {
        density.iter().fold(0.0_f64, |m, &h| m.max(h))
    } else {
        extrema.peaks.iter().fold(0.0_f64, |m, &p| m.max(density[p]))
    };
    let mut deep: Vec<usize> =
        extrema.valleys.iter().copied().filter(|&v| density[v] <= fraction * dominant).collect();
    deep.sort_unstable();
    deep.dedup();
    Ok(lowest_per_gap(density, &extrema.peaks, deep.into_iter()))
}

/// The lowest-density valley (leftmost on ties) of each gap between consecutive peaks.
fn lowest_per_gap(
    density: &[f64],
    peaks: &[usize],
    valleys: impl Iterator<Item = usize>,
) -> Vec<usize> {
    let mut kept: Vec<(usize, usize)> = Vec::new(); // (gap, valley)
    for valley in valleys {
        let gap = peaks.partition_point(|&p| p < valley);
        match kept.last_mut() {
            Some((last_gap, best)) if *last_gap == gap => {
                if density[valley] < density[*best] {
                    *best = valley;
                }
            }
            _ => kept.push((gap, valley)),
        }
    }
    kept.into_iter().map(|(_, valley)| valley).collect()
}

/// Interval boundaries for the mixture start: the lowest bin (leftmost on ties) strictly between
/// each pair of consecutive peaks, i.e. the deepest valley separating them. Given to
/// [`initial_from_valleys`], this yields one interval per mode, tails included.
///
/// Errors: `InvalidParameter` when an index is out of range.
pub fn mode_boundaries(density: &[f64], extrema: &Extrema) -> Result<Vec<usize>> {
    check_indices(density, extrema)?;
    let boundaries = extrema
        .peaks
        .windows(2)
        .filter(|pair| pair[0] + 1 < pair[1])
        .map(|pair| {
            let between = pair[0] + 1..pair[1];
            between
                .clone()
                .fold(between.start, |best, j| if density[j] < density[best] { j } else { best })
        })
        .collect();
    Ok(boundaries)
}

fn check_indices(density: &[f64], extrema: &Extrema) -> Result<()> {
    let out_of_range = extrema.peaks.iter().chain(&extrema.valleys).find(|&&i| i >= density.len());
    match out_of_range {
        Some(i) => Err(Error::InvalidParameter(format!(
            "extremum index {i} is outside a histogram of {} bins",
            density.len()
        ))),
        None => Ok(()),
    }
}

/// Mean and standard deviation of the density over the bin centres (density-weighted). This is
/// the spread of the smoothed histogram: it includes the kernel's h^2 and only the mass inside
/// the range. NaN for both when the histogram holds no mass.
pub fn moments(histogram: &Histogram) -> Moments {
    let bins = || histogram.centers.iter().zip(&histogram.density);
    let mass: f64 = bins().map(|(_, &h)| h).sum();
    if !(mass > 0.0 && mass.is_finite()) {
        return Moments { mean: f64::NAN, std: f64::NAN };
    }
    let mean = bins().map(|(&x, &h)| h * x).sum::<f64>() / mass;
    let variance = bins().map(|(&x, &h)| h * (x - mean) * (x - mean)).sum::<f64>() / mass;
    Moments { mean, std: variance.sqrt() }
}

/// Full analysis of one histogram: robust extrema, moments and, when `fit_mixture` is on and the
/// histogram holds mass, the EM mixture started from one interval per mode
/// ([`mode_boundaries`], then [`initial_from_valleys`]), stopped at a relative log-likelihood
/// change of 1e-8 or `max_em_iterations`.
pub fn analyze(histogram: &Histogram, options: &AnalysisOptions) -> HistogramAnalysis {
    let extrema = peaks_and_valleys(&histogram.density, options.window);
    let significant = significant_modes(&histogram.density, &extrema, options.min_mode_mass);
    let moments = moments(histogram);
    let mixture = if options.fit_mixture && histogram.sample_count > 0 {
        fit_mixture(histogram, &significant, options.max_em_iterations)
    } else {
        None
    };
    HistogramAnalysis { extrema, significant, moments, mixture }
}

/// The modes that hold at least `min_mass` of the histogram's mass.
///
/// In the sparse tails of a curvature histogram every isolated vertex makes a bump of its own,
/// which the robust extrema of Sec. 3.2.1 report as a peak. Such a bump is a fluctuation, not a
/// "dominant curvature value". So the lightest mode (its mass between the deepest valleys to
/// its neighbouring peaks) is merged into its neighbours, repeatedly, until every remaining mode
/// holds `min_mass`, or one is left. The valleys returned are the deepest bins between
/// consecutive remaining peaks plus, outside the first and last peak, the nearest robust valley
/// (the foot of the extreme bump), so that consecutive valley pairs bracket every mode.
pub fn significant_modes(density: &[f64], extrema: &Extrema, min_mass: f64) -> Extrema {
    let total: f64 = density.iter().sum();
    let mut peaks = extrema.peaks.clone();
    if total.is_nan() || total <= 0.0 || check_indices(density, extrema).is_err() {
        return Extrema::default();
    }
    while peaks.len() > 1 {
        let current = Extrema { peaks: peaks.clone(), valleys: Vec::new() };
        let boundaries = mode_boundaries(density, &current).unwrap_or_default();
        let masses = mode_masses(density, &boundaries);
        let (lightest, mass) = masses
            .iter()
            .copied()
            .enumerate()
            .fold((0, f64::INFINITY), |best, (i, m)| if m < best.1 { (i, m) } else { best });
        if mass >= min_mass * total {
            break;
        }
        peaks.remove(lightest);
    }
    let current = Extrema { peaks: peaks.clone(), valleys: Vec::new() };
    let mut valleys = mode_boundaries(density, &current).unwrap_or_default();
    if let (Some(&first), Some(&last)) = (peaks.first(), peaks.last()) {
        if let Some(&foot) = extrema.valleys.iter().rev().find(|&&v| v < first) {
            valleys.insert(0, foot);
        }
        if let Some(&foot) = extrema.valleys.iter().find(|&&v| v > last) {
            valleys.push(foot);
        }
    }
    Extrema { peaks, valleys }
}

/// Mass of each interval between consecutive boundaries (the histogram ends included).
fn mode_masses(density: &[f64], boundaries: &[usize]) -> Vec<f64> {
    let mut edges = Vec::with_capacity(boundaries.len() + 2);
    edges.push(0);
    edges.extend_from_slice(boundaries);
    edges.push(density.len());
    edges.windows(2).map(|pair| density[pair[0]..pair[1]].iter().sum()).collect()
}

fn fit_mixture(histogram: &Histogram, extrema: &Extrema, max_iterations: usize) -> Option<Mixture> {
    // The extrema come from this very density, so their indices are always in range.
    let boundaries = mode_boundaries(&histogram.density, extrema).unwrap_or_default();
    let initial = initial_from_valleys(&histogram.centers, &histogram.density, &boundaries);
    if initial.is_empty() {
        return None;
    }
    Some(fit_em(&histogram.centers, &histogram.density, &initial, max_iterations, EM_TOLERANCE))
}
