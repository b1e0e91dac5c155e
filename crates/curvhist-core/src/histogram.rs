//! Normalized kernel-density curvature histograms (Section 3.1, eq. 4-5).
//!
//! The density is evaluated at `bins` equally spaced centres `x_j = lo + j (hi - lo) / (bins - 1)`,
//! both ends included:
//!
//! `f(x_j) = (1/n) sum_i K_h(x_j - x_i)`, with the Gaussian kernel `K_h` of standard deviation h.
//!
//! n counts the finite values only; NaN and infinite values are skipped and counted. A value
//! outside `[lo, hi]` still adds its kernel to the bins within reach, so the density near the
//! ends is not biased by the range cut; the mass outside the range is simply not represented.
//!
//! # How it runs in time linear in n
//!
//! * **Truncation.** The kernel is cut at `KERNEL_REACH = 9` h, where `exp(-9^2/2) = 2.6e-18`.
//!   Each bin then misses at most `2.6e-18 K_h(0)`; even when the values spread uniformly over a
//!   range 400 h wide (the defaults), whose density peak is only about `h / range` of `K_h(0)`,
//!   the error stays below `1e-15` of the maximum. (Only a histogram that sees nothing but the
//!   far tails of values outside its range, a maximum below ~3e-6 `K_h(0)`, is off by more
//!   than 1e-12 of its maximum.) A value therefore touches about `18 h / spacing` bins (45 with
//!   the defaults) instead of all of them.
//! * **Recurrence.** Over equally spaced centres, with `t_m = (x_first + m s h - v) / h` and
//!   `s = spacing / h`,
//!   `exp(-t_m^2 / 2) = exp(-t_0^2 / 2) * exp(-t_0 s)^m * exp(-m^2 s^2 / 2)`:
//!   a start value and a ratio (two `exp` calls per value) times a table shared by all values.
//!   The powers of the ratio are built four lanes at a time (ratio^4 per step), which keeps the
//!   rounding error near 10 ulp and lets the additions pipeline. All exponents stay within
//!   about 162 in magnitude, far from overflow.
//! * **Determinism.** Values are split into chunks whose length depends only on n and `bins`;
//!   each chunk fills its own partial histogram (in parallel) and the partials are summed in
//!   chunk order, so the result does not depend on the number of threads.

use crate::error::{Error, Result};
use rayon::prelude::*;
use std::f64::consts::TAU;

/// Bins, range and Gaussian kernel width of a histogram (the paper's defaults).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HistogramSpec {
    pub bins: usize,
    pub lo: f64,
    pub hi: f64,
    /// Kernel standard deviation h.
    pub bandwidth: f64,
}

impl Default for HistogramSpec {
    fn default() -> Self {
        HistogramSpec { bins: 1001, lo: -2.0, hi: 2.0, bandwidth: 0.01 }
    }
}

/// A kernel-density histogram: density at each bin centre (eq. 4).
#[derive(Debug, Clone, PartialEq)]
pub struct Histogram {
    pub centers: Vec<f64>,
    pub density: Vec<f64>,
    /// Finite values that entered the sum (n of eq. 4).
    pub sample_count: usize,
    /// NaN or infinite values left out.
    pub nonfinite_count: usize,
}

/// Kernel truncation radius, in units of h (see the module documentation).
const KERNEL_REACH: f64 = 9.0;

/// Upper limit on `bins`: 16.7M bins (128 MiB a histogram) is far beyond any useful resolution.
const MAX_BINS: usize = 1 << 24;

/// Chunks are at least this long, so that a partial histogram is worth its allocation.
const MIN_CHUNK_LEN: usize = 1 << 15;

/// Memory budget of all partial histograms together, in f64 (32 MiB).
const PARTIALS_BUDGET: usize = 1 << 22;

/// Most partial histograms kept at once: plenty of parallel slack for any machine.
const MAX_CHUNKS: usize = 64;

/// Kernel-density histogram in time linear in `values.len()`.
///
/// Errors: `InvalidParameter` when `bins < 3` (or above 2^24), `lo >= hi`, a bound or
/// `hi - lo` is not finite, or `bandwidth` is not a positive finite number. Empty input (or only
/// non-finite values) gives a zero density with `sample_count == 0`.
pub fn kde(values: &[f64], spec: &HistogramSpec) -> Result<Histogram> {
    validate(spec)?;
    let grid = KernelGrid::new(spec);
    let chunk_len = chunk_length(values.len(), spec.bins);
    let partials: Vec<(Vec<f64>, usize)> = values
        .par_chunks(chunk_len)
        .map(|chunk| crate::cancel::check().map(|()| grid.partial_sum(chunk)))
        .collect::<Result<_>>()?;

    let mut sums = vec![0.0; spec.bins];
    let mut sample_count = 0;
    for (partial, finite) in &partials {
        for (sum, term) in sums.iter_mut().zip(partial) {
            *sum += term;
        }
        sample_count += finite;
    }
    Ok(normalized(spec, sums, sample_count, values.len()))
}

/// The same histogram by the direct double sum of eq. 4 over every bin and every value, in time
/// `O(n bins)`: the reference the fast [`kde`] is tested against.
pub fn kde_brute_force(values: &[f64], spec: &HistogramSpec) -> Result<Histogram> {
    validate(spec)?;
    let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    let sums = bin_centers(spec)
        .iter()
        .map(|&x| {
            finite
                .iter()
                .map(|&v| {
                    let t = (x - v) / spec.bandwidth;
                    (-0.5 * t * t).exp()
                })
                .sum()
        })
        .collect();
    Ok(normalized(spec, sums, finite.len(), values.len()))
}

fn validate(spec: &HistogramSpec) -> Result<()> {
    let invalid = |message: String| Err(Error::InvalidParameter(message));
    if spec.bins < 3 || spec.bins > MAX_BINS {
        return invalid(format!("histogram bins must be in [3, {MAX_BINS}], got {}", spec.bins));
    }
    if !(spec.lo.is_finite() && spec.hi.is_finite() && (spec.hi - spec.lo).is_finite()) {
        return invalid(format!("histogram range [{}, {}] must be finite", spec.lo, spec.hi));
    }
    if spec.lo >= spec.hi {
        return invalid(format!("histogram range needs lo < hi, got [{}, {}]", spec.lo, spec.hi));
    }
    let peak = 1.0 / (spec.bandwidth * TAU.sqrt());
    if !(spec.bandwidth > 0.0 && spec.bandwidth.is_finite() && peak.is_finite()) {
        return invalid(format!(
            "kernel bandwidth must be a positive finite number, got {}",
            spec.bandwidth
        ));
    }
    Ok(())
}

fn bin_spacing(spec: &HistogramSpec) -> f64 {
    (spec.hi - spec.lo) / (spec.bins - 1) as f64
}

/// Bin centres `lo + j spacing`, the last one exactly `hi`.
fn bin_centers(spec: &HistogramSpec) -> Vec<f64> {
    let spacing = bin_spacing(spec);
    let mut centers: Vec<f64> = (0..spec.bins).map(|j| spec.lo + j as f64 * spacing).collect();
    centers[spec.bins - 1] = spec.hi;
    centers
}

/// Turns kernel sums `sum_i exp(-t^2/2)` into the density of eq. 4-5.
fn normalized(
    spec: &HistogramSpec,
    mut sums: Vec<f64>,
    sample_count: usize,
    value_count: usize,
) -> Histogram {
    if sample_count > 0 {
        let scale = 1.0 / (sample_count as f64 * spec.bandwidth * TAU.sqrt());
        sums.iter_mut().for_each(|sum| *sum *= scale);
    }
    Histogram {
        centers: bin_centers(spec),
        density: sums,
        sample_count,
        nonfinite_count: value_count - sample_count,
    }
}

/// Values per chunk: a function of the input size only, never of the thread count.
fn chunk_length(value_count: usize, bins: usize) -> usize {
    let max_chunks = (PARTIALS_BUDGET / bins).clamp(1, MAX_CHUNKS);
    value_count.div_ceil(max_chunks).max(MIN_CHUNK_LEN)
}

/// The bin grid and the kernel factors shared by all values.
struct KernelGrid {
    lo: f64,
    spacing: f64,
    bandwidth: f64,
    last_bin: usize,
    /// Kernel reach in bins of the grid: `KERNEL_REACH h / spacing`.
    reach_in_bins: f64,
    /// `exp(-m^2 s^2 / 2)` for m = 0, 1, ..., as many as a value's reach can span.
    offset_factors: Vec<f64>,
}

impl KernelGrid {
    fn new(spec: &HistogramSpec) -> Self {
        let spacing = bin_spacing(spec);
        let reach_in_bins = KERNEL_REACH * spec.bandwidth / spacing;
        let span = (2.0 * reach_in_bins).min(spec.bins as f64) as usize + 1;
        let s = spacing / spec.bandwidth;
        let offset_factors = (0..span)
            .map(|m| {
                let ms = m as f64 * s;
                (-0.5 * ms * ms).exp()
            })
            .collect();
        KernelGrid {
            lo: spec.lo,
            spacing,
            bandwidth: spec.bandwidth,
            last_bin: spec.bins - 1,
            reach_in_bins,
            offset_factors,
        }
    }

    /// Kernel sums of one chunk of values, and how many of them were finite.
    fn partial_sum(&self, values: &[f64]) -> (Vec<f64>, usize) {
        let mut sums = vec![0.0; self.last_bin + 1];
        let mut finite = 0;
        for &value in values.iter().filter(|v| v.is_finite()) {
            finite += 1;
            self.add_kernel(value, &mut sums);
        }
        (sums, finite)
    }

    /// Adds `exp(-((x_j - value) / h)^2 / 2)` to every bin j within the kernel reach.
    fn add_kernel(&self, value: f64, sums: &mut [f64]) {
        let Some((first, last)) = self.bins_within_reach(value) else {
            return;
        };
        let t0 = (self.lo + first as f64 * self.spacing - value) / self.bandwidth;
        let start = (-0.5 * t0 * t0).exp();
        let ratio = (-t0 * self.spacing / self.bandwidth).exp();
        let run = last - first + 1;
        add_gaussian_run(&mut sums[first..=last], &self.offset_factors[..run], start, ratio);
    }

    /// First and last bin within `KERNEL_REACH h` of `value`, if any.
    fn bins_within_reach(&self, value: f64) -> Option<(usize, usize)> {
        let position = (value - self.lo) / self.spacing;
        let first = (position - self.reach_in_bins).ceil().max(0.0);
        let last = (position + self.reach_in_bins).floor().min(self.last_bin as f64);
        (first <= last).then_some((first as usize, last as usize))
    }
}

/// Adds `start * ratio^m * factors[m]` to `bins[m]`. The powers run in four independent lanes,
/// each multiplied by ratio^4, so the additions do not wait on one long multiplication chain.
fn add_gaussian_run(bins: &mut [f64], factors: &[f64], start: f64, ratio: f64) {
    let ratio2 = ratio * ratio;
    let ratio4 = ratio2 * ratio2;
    let mut powers = [start, start * ratio, start * ratio2, start * ratio2 * ratio];
    let mut bin_quads = bins.chunks_exact_mut(4);
    let mut factor_quads = factors.chunks_exact(4);
    for (bin_quad, factor_quad) in (&mut bin_quads).zip(&mut factor_quads) {
        for lane in 0..4 {
            bin_quad[lane] += powers[lane] * factor_quad[lane];
            powers[lane] *= ratio4;
        }
    }
    let tail = bin_quads.into_remainder().iter_mut().zip(factor_quads.remainder());
    for ((bin, factor), power) in tail.zip(powers) {
        *bin += power * factor;
    }
}
