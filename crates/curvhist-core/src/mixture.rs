//! Gaussian mixture of a histogram, started from consecutive valley pairs and refined by EM
//! (Section 3.2.2, Fig. 10).

/// One Gaussian of the mixture.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Component {
    pub weight: f64,
    pub mean: f64,
    pub std: f64,
}

/// A fitted mixture.
#[derive(Debug, Clone, PartialEq)]
pub struct Mixture {
    pub components: Vec<Component>,
    /// EM iterations run until convergence (or the limit).
    pub iterations: usize,
    pub converged: bool,
    /// Log-likelihood of the histogram (density-weighted) under the mixture.
    pub log_likelihood: f64,
}

/// Starting components from consecutive valley pairs (Fig. 10b): one component between each
/// pair of consecutive valleys (the histogram ends count as valleys), with the weight, mean and
/// standard deviation of the density in that interval.
pub fn initial_from_valleys(centers: &[f64], density: &[f64], valleys: &[usize]) -> Vec<Component> {
    let _ = (centers, density, valleys);
    unimplemented!()
}

/// A naive start for comparison: `k` equal-weight components with means spread evenly between
/// the 5% and 95% quantiles and the global standard deviation.
pub fn naive_initial(centers: &[f64], density: &[f64], k: usize) -> Vec<Component> {
    let _ = (centers, density, k);
    unimplemented!()
}

/// EM on the histogram (bins weighted by density) from `initial`, until the relative change of
/// the log-likelihood is below `tolerance` or `max_iterations` is reached.
pub fn fit_em(
    centers: &[f64],
    density: &[f64],
    initial: &[Component],
    max_iterations: usize,
    tolerance: f64,
) -> Mixture {
    let _ = (centers, density, initial, max_iterations, tolerance);
    unimplemented!()
}
