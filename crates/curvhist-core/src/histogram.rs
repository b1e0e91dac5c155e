//! Normalized kernel-density curvature histograms (Section 3.1, eq. 4-5).

use crate::error::Result;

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

/// Kernel-density histogram in time linear in `values.len()`.
pub fn kde(values: &[f64], spec: &HistogramSpec) -> Result<Histogram> {
    let _ = (values, spec);
    unimplemented!()
}

/// The literal O(n x bins) sum of eq. 4 (reference for tests).
pub fn kde_brute_force(values: &[f64], spec: &HistogramSpec) -> Result<Histogram> {
    let _ = (values, spec);
    unimplemented!()
}
