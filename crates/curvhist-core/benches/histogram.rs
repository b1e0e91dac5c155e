//! Timing of the KDE histogram and of its analysis, printed as one JSON object.
//!
//! `cargo bench -p curvhist-core --bench histogram`. Values are a fixed mixture of curvature-like
//! modes (a dominant plane peak, cylinder and fillet modes, sparse tails); each figure is the
//! median of several runs, on the rayon pool of the machine and on a single thread.

use curvhist_core::analysis::{analyze, AnalysisOptions};
use curvhist_core::histogram::{kde, HistogramSpec};
use std::time::Instant;

const SIZES: [usize; 3] = [100_000, 1_000_000, 3_000_000];
const RUNS: usize = 7;

/// SplitMix64 and Box-Muller: deterministic samples without extra dependencies.
struct Samples(u64);

impl Samples {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        (((z ^ (z >> 31)) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// Curvature-like values: (weight, mean, std) modes plus 2% spread uniformly over the range.
fn curvature_like(n: usize) -> Vec<f64> {
    let modes = [(0.6, 0.0, 0.015), (0.2, 0.12, 0.02), (0.1, 0.45, 0.05), (0.08, -0.3, 0.04)];
    let mut samples = Samples(2024);
    (0..n)
        .map(|_| {
            let mut pick = samples.uniform();
            for &(weight, mean, std) in &modes {
                if pick < weight {
                    return mean + std * samples.normal();
                }
                pick -= weight;
            }
            -2.0 + 4.0 * samples.uniform()
        })
        .collect()
}

/// Median wall time of `run`, in milliseconds.
fn median_ms(mut run: impl FnMut()) -> f64 {
    let mut times: Vec<f64> = (0..RUNS)
        .map(|_| {
            let start = Instant::now();
            run();
            start.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[RUNS / 2]
}

fn main() {
    let spec = HistogramSpec::default();
    let single = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("a thread pool");
    let mut kde_rows = Vec::new();
    for n in SIZES {
        let values = curvature_like(n);
        let pool_ms = median_ms(|| drop(kde(&values, &spec).expect("a valid spec")));
        let single_ms = single.install(|| median_ms(|| drop(kde(&values, &spec).expect("spec"))));
        kde_rows.push(format!(
            "{{\"values\": {n}, \"ms\": {pool_ms:.3}, \"ms_1_thread\": {single_ms:.3}, \
             \"ns_per_value\": {:.2}}}",
            pool_ms * 1e6 / n as f64
        ));
    }

    let histogram = kde(&curvature_like(1_000_000), &spec).expect("a valid spec");
    let options = AnalysisOptions::default();
    let extrema_only = AnalysisOptions { fit_mixture: false, ..options };
    let analysis = analyze(&histogram, &options);
    let mixture = analysis.mixture.as_ref().expect("a mixture");
    let analysis_ms = median_ms(|| drop(analyze(&histogram, &options)));
    let extrema_ms = median_ms(|| drop(analyze(&histogram, &extrema_only)));

    println!(
        "{{\"bench\": \"histogram\", \"threads\": {}, \"bins\": {}, \"bandwidth\": {}, \
         \"runs\": {RUNS}, \"kde\": [{}], \"analysis\": {{\"values\": 1000000, \
         \"ms_with_mixture\": {analysis_ms:.3}, \"ms_extrema_and_moments\": {extrema_ms:.3}, \
         \"peaks\": {}, \"valleys\": {}, \"components\": {}, \"em_iterations\": {}}}}}",
        rayon::current_num_threads(),
        spec.bins,
        spec.bandwidth,
        kde_rows.join(", "),
        analysis.extrema.peaks.len(),
        analysis.extrema.valleys.len(),
        mixture.components.len(),
        mixture.iterations,
    );
}
