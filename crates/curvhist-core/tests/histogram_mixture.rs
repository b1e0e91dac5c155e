//! The Gaussian mixture of Sec. 3.2.2: starts, EM recovery of constructed mixtures, and the
//! paper's claim that the valley-pair start converges in fewer iterations than a naive one.

mod common;

use common::histogram::{default_centers, expected_kde, gaussian, mixture_samples, TrueComponent};
use curvhist_core::analysis::{mode_boundaries, peaks_and_valleys};
use curvhist_core::histogram::{kde, Histogram, HistogramSpec};
use curvhist_core::mixture::{
    deconvolved_std, fit_em, initial_from_valleys, naive_initial, Component, Mixture,
};

const H: f64 = 0.01;
const WINDOW: usize = 3;
const TOLERANCE: f64 = 1e-8;
const MAX_ITERATIONS: usize = 2000;

fn sampled_histogram(components: &[TrueComponent], n: usize, seed: u64) -> Histogram {
    kde(&mixture_samples(components, n, seed), &HistogramSpec::default()).unwrap()
}

/// The start `analyze` uses: one interval per mode, between the mode boundaries.
fn valley_start(histogram: &Histogram) -> Vec<Component> {
    let extrema = peaks_and_valleys(&histogram.density, WINDOW);
    let boundaries = mode_boundaries(&histogram.density, &extrema).unwrap();
    initial_from_valleys(&histogram.centers, &histogram.density, &boundaries)
}

fn fit(histogram: &Histogram, start: &[Component]) -> Mixture {
    fit_em(&histogram.centers, &histogram.density, start, MAX_ITERATIONS, TOLERANCE)
}

/// Components match the truth, both in ascending order of mean.
fn assert_recovers(fitted: &Mixture, truth: &[TrueComponent]) {
    let mut truth = truth.to_vec();
    truth.sort_by(|a, b| a.mean.total_cmp(&b.mean));
    assert_eq!(fitted.components.len(), truth.len(), "{fitted:?}");
    for (c, t) in fitted.components.iter().zip(&truth) {
        let std = deconvolved_std(c.std, H);
        assert!((c.mean - t.mean).abs() < 0.1 * t.std, "mean: {c:?} vs {t:?}");
        assert!((std - t.std).abs() < 0.05 * t.std, "std {std}: {c:?} vs {t:?}");
        assert!((c.weight - t.weight).abs() < 0.01, "weight: {c:?} vs {t:?}");
    }
}

/// Constructed multi-modal cases: separated, overlapping, unequal, four modes.
fn cases() -> Vec<Vec<TrueComponent>> {
    vec![
        vec![gaussian(0.5, -0.5, 0.03), gaussian(0.3, 0.0, 0.05), gaussian(0.2, 0.4, 0.02)],
        vec![gaussian(0.6, 0.0, 0.03), gaussian(0.4, 0.15, 0.04)],
        vec![gaussian(0.85, 0.0, 0.02), gaussian(0.1, 0.3, 0.03), gaussian(0.05, -0.6, 0.05)],
        vec![
            gaussian(0.3, -0.9, 0.04),
            gaussian(0.3, -0.3, 0.03),
            gaussian(0.25, 0.2, 0.05),
            gaussian(0.15, 0.8, 0.04),
        ],
    ]
}

#[test]
fn valley_start_gives_one_component_per_separated_mode() {
    let truth = &cases()[0];
    let histogram = sampled_histogram(truth, 200_000, 1);
    let start = valley_start(&histogram);
    assert_eq!(start.len(), 3, "{start:?}");
    for (c, t) in start.iter().zip(truth) {
        assert!((c.mean - t.mean).abs() < 0.01, "{c:?} vs {t:?}");
        assert!((c.weight - t.weight).abs() < 0.02, "{c:?} vs {t:?}");
    }
}

#[test]
fn em_recovers_constructed_mixtures() {
    for (index, truth) in cases().iter().enumerate() {
        let histogram = sampled_histogram(truth, 400_000, 10 + index as u64);
        let fitted = fit(&histogram, &valley_start(&histogram));
        assert!(fitted.converged, "case {index}: {fitted:?}");
        assert_recovers(&fitted, truth);
    }
}

#[test]
fn em_recovers_an_exact_mixture_closely() {
    let truth = &cases()[1];
    let centers = default_centers();
    let density = expected_kde(&centers, truth, H);
    let start = naive_initial(&centers, &density, 2);
    let fitted = fit_em(&centers, &density, &start, 10_000, 1e-13);
    for (c, t) in fitted.components.iter().zip(truth) {
        assert!((c.mean - t.mean).abs() < 1e-4, "{c:?} vs {t:?}");
        assert!((deconvolved_std(c.std, H) - t.std).abs() < 1e-4, "{c:?} vs {t:?}");
        assert!((c.weight - t.weight).abs() < 1e-3, "{c:?} vs {t:?}");
    }
}

#[test]
fn valley_start_needs_fewer_iterations_than_the_naive_start() {
    for (index, truth) in cases().iter().enumerate() {
        let histogram = sampled_histogram(truth, 200_000, 100 + index as u64);
        let from_valleys = fit(&histogram, &valley_start(&histogram));
        let naive_start = naive_initial(&histogram.centers, &histogram.density, truth.len());
        let naive = fit(&histogram, &naive_start);
        eprintln!(
            "case {index}: valley start {} iterations, naive start {} iterations",
            from_valleys.iterations, naive.iterations
        );
        assert!(from_valleys.converged, "case {index}");
        assert!(from_valleys.iterations < naive.iterations, "case {index}");
        assert!(from_valleys.log_likelihood >= naive.log_likelihood - 1e-6, "case {index}");
    }
}

#[test]
fn initial_from_valleys_describes_the_intervals() {
    let centers = default_centers();
    let truth = [gaussian(0.7, -0.3, 0.03), gaussian(0.3, 0.3, 0.04)];
    let density = expected_kde(&centers, &truth, H);

    let whole = initial_from_valleys(&centers, &density, &[]);
    assert_eq!(whole.len(), 1);
    assert!((whole[0].weight - 1.0).abs() < 1e-12);
    assert!((whole[0].mean - (0.7 * -0.3 + 0.3 * 0.3)).abs() < 1e-9);

    let split = initial_from_valleys(&centers, &density, &[500]);
    assert_eq!(split.len(), 2);
    assert!((split[0].mean + 0.3).abs() < 1e-6 && (split[1].mean - 0.3).abs() < 1e-6);
    assert!((split[0].weight - 0.7).abs() < 1e-6);
    // Hist std = sqrt(sigma^2 + h^2).
    assert!((deconvolved_std(split[1].std, H) - 0.04).abs() < 1e-6);

    // Intervals with negligible mass (the far empty tails) are dropped; bad indices ignored.
    let with_tails = initial_from_valleys(&centers, &density, &[100, 500, 900, 5000]);
    assert_eq!(with_tails.len(), 2);
}

#[test]
fn naive_start_spreads_equal_components_between_the_quantiles() {
    let centers = default_centers();
    let density = expected_kde(&centers, &[gaussian(1.0, 0.0, 0.1)], H);
    let start = naive_initial(&centers, &density, 3);
    assert_eq!(start.len(), 3);
    assert!(start.iter().all(|c| (c.weight - 1.0 / 3.0).abs() < 1e-15));
    // 5% and 95% quantiles of N(0, 0.1^2 + h^2): +-1.645 sigma, to a bin.
    let q = 1.645 * (0.1_f64 * 0.1 + H * H).sqrt();
    assert!((start[0].mean + q).abs() < 0.005 && (start[2].mean - q).abs() < 0.005);
    assert!(start[1].mean.abs() < 0.005);
    assert!(naive_initial(&centers, &density, 0).is_empty());
    assert!((naive_initial(&centers, &density, 1)[0].mean).abs() < 0.005);
}

#[test]
fn std_is_floored_and_dead_components_are_dropped() {
    let centers = default_centers();
    let density = expected_kde(&centers, &[gaussian(1.0, 0.0, 0.02)], H);
    let start = [
        Component { weight: 0.5, mean: 0.0, std: 0.0 },
        Component { weight: 0.5, mean: 1.8, std: 0.001 },
    ];
    let fitted = fit_em(&centers, &density, &start, 100, TOLERANCE);
    assert_eq!(fitted.components.len(), 1, "{fitted:?}");
    assert!(fitted.components[0].std >= 0.002);
    assert!((fitted.components[0].weight - 1.0).abs() < 1e-12);
}

#[test]
fn degenerate_inputs_return_without_fitting() {
    let centers = default_centers();
    let zero = vec![0.0; centers.len()];
    let start = [Component { weight: 1.0, mean: 0.0, std: 0.1 }];
    let fitted = fit_em(&centers, &zero, &start, 100, TOLERANCE);
    assert_eq!(fitted.iterations, 0);
    assert!(!fitted.converged && fitted.log_likelihood.is_nan());
    assert!(initial_from_valleys(&centers, &zero, &[]).is_empty());
    assert!(naive_initial(&centers, &zero, 2).is_empty());

    let density = expected_kde(&centers, &[gaussian(1.0, 0.0, 0.05)], H);
    let unusable = [Component { weight: f64::NAN, mean: 0.0, std: 0.1 }];
    assert!(fit_em(&centers, &density, &unusable, 100, TOLERANCE).components.is_empty());
    let no_iterations = fit_em(&centers, &density, &start, 0, TOLERANCE);
    assert_eq!(no_iterations.iterations, 0);
    assert!(no_iterations.log_likelihood.is_finite());
    // Mismatched lengths use the common prefix instead of failing.
    let short = fit_em(&centers[..600], &density, &start, 100, TOLERANCE);
    assert!(short.converged);
}

#[test]
fn fitting_is_deterministic() {
    let histogram = sampled_histogram(&cases()[3], 100_000, 3);
    let start = valley_start(&histogram);
    assert_eq!(fit(&histogram, &start), fit(&histogram, &start));
}
