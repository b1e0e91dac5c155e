//! Constructed Gaussian mixtures and their expected KDE, for the `histogram_*` tests.

use std::f64::consts::TAU;

use super::rng::Rng;

/// A Gaussian of a constructed mixture: weight, mean, std (of the values, before any kernel).
#[derive(Debug, Clone, Copy)]
pub struct TrueComponent {
    pub weight: f64,
    pub mean: f64,
    pub std: f64,
}

pub const fn gaussian(weight: f64, mean: f64, std: f64) -> TrueComponent {
    TrueComponent { weight, mean, std }
}

/// `n` samples of the mixture, `round(weight n)` from each component, in component order.
pub fn mixture_samples(components: &[TrueComponent], n: usize, seed: u64) -> Vec<f64> {
    let mut rng = Rng::new(seed);
    let mut values = Vec::with_capacity(n);
    for c in components {
        let count = (c.weight * n as f64).round() as usize;
        values.extend((0..count).map(|_| c.mean + c.std * rng.gaussian()));
    }
    values
}

/// The expected KDE of the mixture: each component widened by the kernel, `sigma^2 + h^2`.
pub fn expected_kde(centers: &[f64], components: &[TrueComponent], bandwidth: f64) -> Vec<f64> {
    centers
        .iter()
        .map(|&x| {
            components
                .iter()
                .map(|c| {
                    let s = (c.std * c.std + bandwidth * bandwidth).sqrt();
                    let t = (x - c.mean) / s;
                    c.weight * (-0.5 * t * t).exp() / (s * TAU.sqrt())
                })
                .sum()
        })
        .collect()
}

/// The paper's bin centres: 1001 over [-2, 2].
pub fn default_centers() -> Vec<f64> {
    (0..1001).map(|j| -2.0 + j as f64 * 0.004).collect()
}

/// Index of the bin centre nearest to `x` on the default grid.
pub fn default_bin_of(x: f64) -> usize {
    ((x + 2.0) / 0.004).round() as usize
}
