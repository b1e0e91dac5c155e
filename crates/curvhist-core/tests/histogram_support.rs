//! Helpers shared by the `histogram_*` tests (included with `#[path]`; as a test target of its
//! own it holds no tests): a tiny deterministic PRNG and constructed Gaussian mixtures.
#![allow(dead_code)]

use std::f64::consts::TAU;

/// SplitMix64: a small, well-mixed deterministic generator (no `rand` crate needed).
pub struct SplitMix64(u64);

impl SplitMix64 {
    pub fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in (0, 1), never exactly 0.
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    pub fn uniform_in(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// Standard normal by Box-Muller.
    pub fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (TAU * v).cos()
    }

    /// Fisher-Yates shuffle.
    pub fn shuffle<T>(&mut self, items: &mut [T]) {
        for i in (1..items.len()).rev() {
            let j = (self.next_u64() % (i as u64 + 1)) as usize;
            items.swap(i, j);
        }
    }
}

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
    let mut rng = SplitMix64::new(seed);
    let mut values = Vec::with_capacity(n);
    for c in components {
        let count = (c.weight * n as f64).round() as usize;
        values.extend((0..count).map(|_| c.mean + c.std * rng.normal()));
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
