//! Histogram analysis (Section 3.2): second derivative (eq. 6), robust peaks and valleys,
//! statistics, and the mixture started from the valleys.

use crate::histogram::Histogram;
use crate::mixture::Mixture;

/// Options of the analysis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnalysisOptions {
    /// Half-width, in bins, of the sliding window of the robust extrema ("small sliding windows").
    pub window: usize,
    /// Fit the Gaussian mixture (EM) after finding the valleys.
    pub fit_mixture: bool,
    /// EM iteration limit.
    pub max_em_iterations: usize,
}

impl Default for AnalysisOptions {
    fn default() -> Self {
        AnalysisOptions { window: 3, fit_mixture: true, max_em_iterations: 200 }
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
    pub extrema: Extrema,
    pub moments: Moments,
    /// `None` when the histogram is empty or `fit_mixture` is off.
    pub mixture: Option<Mixture>,
}

/// Second derivative of eq. 6: `D2(i) = H(i+1) + H(i-1) - 2 H(i)`; zero at both ends.
pub fn second_derivative(density: &[f64]) -> Vec<f64> {
    let _ = density;
    unimplemented!()
}

/// Robust peaks and valleys from the second derivative (Section 3.2.1).
pub fn peaks_and_valleys(density: &[f64], window: usize) -> Extrema {
    let _ = (density, window);
    unimplemented!()
}

/// Mean and standard deviation of the density over the bin centres.
pub fn moments(histogram: &Histogram) -> Moments {
    let _ = histogram;
    unimplemented!()
}

/// Full analysis of one histogram.
pub fn analyze(histogram: &Histogram, options: &AnalysisOptions) -> HistogramAnalysis {
    let _ = (histogram, options);
    unimplemented!()
}
