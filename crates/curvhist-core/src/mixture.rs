//! Gaussian mixture of a histogram, started from consecutive valley pairs and refined by EM
//! (Section 3.2.2, Fig. 10).
//!
//! # Conventions
//!
//! * **Bins as weighted samples.** EM treats each bin centre as a sample weighted by its
//!   density; bins with a zero, negative or non-finite density are left out.
//! * **Reported std is of the histogram.** A KDE histogram is the sample distribution convolved
//!   with the kernel, so a component fitted to it has variance `sigma^2 + h^2`, where sigma is
//!   the spread of the curvature values themselves. The components report that histogram std;
//!   [`deconvolved_std`] removes the kernel. Evaluating the density at the centres adds no
//!   binning variance worth correcting when the spacing is below h.
//! * **Floor and pruning.** A component's std never falls below half the bin spacing (no
//!   collapse onto one bin), and a component whose weight falls below [`NEGLIGIBLE_WEIGHT`] is
//!   dropped (the others renormalized), as are starting intervals holding less mass.
//! * **Log-likelihood** is the density-weighted mean `sum_j w_j log p(x_j) / sum_j w_j`, which
//!   does not depend on the number of bins or samples.
//! * Components come out in ascending order of mean. Everything is sequential and deterministic.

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

/// Mass fraction below which a starting interval or a fitted component is dropped: 0.1% of the
/// histogram, e.g. 100 vertices of a 100K-vertex mesh, too few to be a curvature class worth a
/// Gaussian. It also keeps the M-step away from dividing by a vanishing weight.
pub const NEGLIGIBLE_WEIGHT: f64 = 1e-3;

/// The spread of the curvature values behind a histogram component of std `histogram_std`
/// built with kernel width `bandwidth`: `sqrt(histogram_std^2 - h^2)`, or 0 when the component
/// is no wider than the kernel (a spread the histogram cannot resolve).
pub fn deconvolved_std(histogram_std: f64, bandwidth: f64) -> f64 {
    (histogram_std * histogram_std - bandwidth * bandwidth).max(0.0).sqrt()
}

/// Starting components from consecutive valley pairs (Fig. 10b): one component between each
/// pair of consecutive valleys (the histogram ends count as valleys), with the weight, mean and
/// standard deviation of the density in that interval.
///
/// A valley bin belongs to the interval on its right; valleys out of range are ignored; intervals
/// holding less than [`NEGLIGIBLE_WEIGHT`] of the mass are dropped and the weights of the others
/// renormalized. With no valleys, one component describes the whole histogram. Empty when the
/// histogram holds no mass.
pub fn initial_from_valleys(centers: &[f64], density: &[f64], valleys: &[usize]) -> Vec<Component> {
    let bins = WeightedBins::new(centers, density);
    let Some(std_floor) = bins.std_floor else {
        return Vec::new();
    };
    let mut cuts: Vec<usize> = valleys.iter().copied().filter(|&v| v < bins.len()).collect();
    cuts.sort_unstable();
    cuts.dedup();
    let edges: Vec<usize> = std::iter::once(0).chain(cuts).chain([bins.len()]).collect();
    let components: Vec<Component> = edges
        .windows(2)
        .filter_map(|edge| bins.interval_component(edge[0]..edge[1], std_floor))
        .collect();
    without_negligible(components)
}

/// A naive start for comparison: `k` equal-weight components with means spread evenly between
/// the 5% and 95% quantiles and the global standard deviation.
///
/// With `k == 1` the mean is halfway between the quantiles. Empty when `k == 0` or the histogram
/// holds no mass.
pub fn naive_initial(centers: &[f64], density: &[f64], k: usize) -> Vec<Component> {
    let bins = WeightedBins::new(centers, density);
    let Some(std_floor) = bins.std_floor else {
        return Vec::new();
    };
    let Some(global) = bins.interval_component(0..bins.len(), std_floor) else {
        return Vec::new();
    };
    let (low, high) = (bins.quantile(0.05), bins.quantile(0.95));
    (0..k)
        .map(|i| {
            let position = if k == 1 { 0.5 } else { i as f64 / (k - 1) as f64 };
            Component {
                weight: 1.0 / k as f64,
                mean: low + position * (high - low),
                std: global.std,
            }
        })
        .collect()
}

/// EM on the histogram (bins weighted by density) from `initial`, until the relative change of
/// the log-likelihood is below `tolerance` or `max_iterations` is reached.
///
/// The change is taken relative to `max(|log-likelihood|, 1)`, so that a log-likelihood near zero
/// cannot stall convergence. Starting components with a non-finite or non-positive weight or a
/// non-finite mean are dropped, stds are floored. When there is nothing to fit (no mass, fewer
/// than two bins, no usable component) the sanitized start comes back with zero iterations,
/// `converged == false` and a NaN log-likelihood.
pub fn fit_em(
    centers: &[f64],
    density: &[f64],
    initial: &[Component],
    max_iterations: usize,
    tolerance: f64,
) -> Mixture {
    let bins = WeightedBins::new(centers, density);
    let start = sanitized(initial, bins.std_floor.unwrap_or(0.0));
    let Some(std_floor) = bins.std_floor.filter(|_| !start.is_empty()) else {
        return Mixture {
            components: start,
            iterations: 0,
            converged: false,
            log_likelihood: f64::NAN,
        };
    };

    let mut components = start;
    let mut statistics = expectation(&bins, &components);
    let mut iterations = 0;
    let mut converged = false;
    while iterations < max_iterations {
        components = maximization(&statistics, std_floor);
        iterations += 1;
        let next = expectation(&bins, &components);
        let change = (next.log_likelihood - statistics.log_likelihood).abs();
        converged = change <= tolerance * statistics.log_likelihood.abs().max(1.0);
        statistics = next;
        if converged {
            break;
        }
    }
    components.sort_by(|a, b| a.mean.total_cmp(&b.mean));
    Mixture { components, iterations, converged, log_likelihood: statistics.log_likelihood }
}

/// The histogram as weighted samples: centres with a positive finite density, and the weights
/// normalized to sum to one.
struct WeightedBins {
    centers: Vec<f64>,
    weights: Vec<f64>,
    /// Half the mean bin spacing; `None` when the histogram holds no mass or has under two bins.
    std_floor: Option<f64>,
}

impl WeightedBins {
    fn new(centers: &[f64], density: &[f64]) -> Self {
        let len = centers.len().min(density.len());
        let (centers, density) = (&centers[..len], &density[..len]);
        let usable = |h: f64| if h.is_finite() && h > 0.0 { h } else { 0.0 };
        let mass: f64 = density.iter().map(|&h| usable(h)).sum();
        let scale = if mass > 0.0 { 1.0 / mass } else { 0.0 };
        let weights = density.iter().map(|&h| usable(h) * scale).collect();
        let spacing =
            if len >= 2 { (centers[len - 1] - centers[0]) / (len - 1) as f64 } else { 0.0 };
        let valid = mass > 0.0 && mass.is_finite() && spacing > 0.0 && spacing.is_finite();
        WeightedBins {
            centers: centers.to_vec(),
            weights,
            std_floor: valid.then_some(0.5 * spacing),
        }
    }

    fn len(&self) -> usize {
        self.centers.len()
    }

    /// Weight, mean and (floored) std of the bins in `range`; `None` when it holds no mass.
    fn interval_component(
        &self,
        range: std::ops::Range<usize>,
        std_floor: f64,
    ) -> Option<Component> {
        let centers = &self.centers[range.clone()];
        let weights = &self.weights[range];
        let weight: f64 = weights.iter().sum();
        if weight <= 0.0 {
            return None;
        }
        let mean = centers.iter().zip(weights).map(|(x, w)| w * x).sum::<f64>() / weight;
        let variance =
            centers.iter().zip(weights).map(|(x, w)| w * (x - mean) * (x - mean)).sum::<f64>()
                / weight;
        Some(Component { weight, mean, std: variance.sqrt().max(std_floor) })
    }

    /// The first centre at which the cumulative weight reaches `q`.
    fn quantile(&self, q: f64) -> f64 {
        let mut cumulative = 0.0;
        for (&x, &w) in self.centers.iter().zip(&self.weights) {
            cumulative += w;
            if cumulative >= q {
                return x;
            }
        }
        self.centers.last().copied().unwrap_or(f64::NAN)
    }
}

/// Starting components EM can use: finite, positive weight, finite mean, std at least the floor.
fn sanitized(initial: &[Component], std_floor: f64) -> Vec<Component> {
    let usable = initial
        .iter()
        .filter(|c| c.weight.is_finite() && c.weight > 0.0 && c.mean.is_finite())
        .map(|c| Component {
            std: if c.std.is_finite() { c.std.max(std_floor) } else { std_floor },
            ..*c
        })
        .collect();
    without_negligible(usable)
}

/// Drops components under [`NEGLIGIBLE_WEIGHT`] of the total (keeping the heaviest if all are)
/// and renormalizes the weights.
fn without_negligible(components: Vec<Component>) -> Vec<Component> {
    let total: f64 = components.iter().map(|c| c.weight).sum();
    let heaviest = components.iter().map(|c| c.weight).fold(0.0, f64::max);
    let threshold = (NEGLIGIBLE_WEIGHT * total).min(heaviest);
    let kept: Vec<Component> = components.into_iter().filter(|c| c.weight >= threshold).collect();
    let kept_total: f64 = kept.iter().map(|c| c.weight).sum();
    kept.into_iter().map(|c| Component { weight: c.weight / kept_total, ..c }).collect()
}

/// Per-component sums of one E-step, taken about the component's current mean (which keeps the
/// variance free of cancellation), and the log-likelihood of the current components.
struct Statistics {
    components: Vec<Component>,
    /// sum_j w_j r_jk
    mass: Vec<f64>,
    /// sum_j w_j r_jk (x_j - mean_k)
    first_moment: Vec<f64>,
    /// sum_j w_j r_jk (x_j - mean_k)^2
    second_moment: Vec<f64>,
    log_likelihood: f64,
}

/// E-step: responsibilities `r_jk` of each component for each bin, by log-sum-exp so that bins
/// far from every component do not underflow to 0/0.
fn expectation(bins: &WeightedBins, components: &[Component]) -> Statistics {
    let k = components.len();
    let log_normalizers: Vec<f64> = components
        .iter()
        .map(|c| c.weight.ln() - c.std.ln() - 0.5 * std::f64::consts::TAU.ln())
        .collect();
    let mut statistics = Statistics {
        components: components.to_vec(),
        mass: vec![0.0; k],
        first_moment: vec![0.0; k],
        second_moment: vec![0.0; k],
        log_likelihood: 0.0,
    };
    let mut log_terms = vec![0.0; k];
    for (&x, &w) in bins.centers.iter().zip(&bins.weights).filter(|(_, &w)| w > 0.0) {
        for ((term, c), log_normalizer) in
            log_terms.iter_mut().zip(components).zip(&log_normalizers)
        {
            let t = (x - c.mean) / c.std;
            *term = log_normalizer - 0.5 * t * t;
        }
        let largest = log_terms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let total: f64 = log_terms.iter().map(|l| (l - largest).exp()).sum();
        statistics.log_likelihood += w * (largest + total.ln());
        for (index, (term, c)) in log_terms.iter().zip(components).enumerate() {
            let share = w * (term - largest).exp() / total;
            let offset = x - c.mean;
            statistics.mass[index] += share;
            statistics.first_moment[index] += share * offset;
            statistics.second_moment[index] += share * offset * offset;
        }
    }
    statistics
}

/// M-step: weights, means and floored stds from the E-step sums; negligible components dropped.
fn maximization(statistics: &Statistics, std_floor: f64) -> Vec<Component> {
    let updated: Vec<Component> = (0..statistics.components.len())
        .filter(|&k| statistics.mass[k] > 0.0)
        .map(|k| {
            let mass = statistics.mass[k];
            let shift = statistics.first_moment[k] / mass;
            let variance = statistics.second_moment[k] / mass - shift * shift;
            Component {
                weight: mass,
                mean: statistics.components[k].mean + shift,
                std: variance.max(0.0).sqrt().max(std_floor),
            }
        })
        .collect();
    without_negligible(updated)
}
