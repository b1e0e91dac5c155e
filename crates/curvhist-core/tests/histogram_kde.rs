//! The fast KDE histogram (eq. 4-5) against the direct double sum, and its invariants.

mod common;

use common::histogram::{gaussian, mixture_samples};
use common::rng::Rng;
use curvhist_core::histogram::{kde, kde_brute_force, Histogram, HistogramSpec};
use curvhist_core::Error;

fn max_abs(values: &[f64]) -> f64 {
    values.iter().fold(0.0, |m, v| m.max(v.abs()))
}

/// Largest difference between two densities, relative to the larger maximum.
fn relative_difference(a: &Histogram, b: &Histogram) -> f64 {
    relative_difference_with_floor(a, b, 0.0)
}

/// As [`relative_difference`], with the scale at least `floor`.
fn relative_difference_with_floor(a: &Histogram, b: &Histogram, floor: f64) -> f64 {
    let scale = max_abs(&a.density).max(max_abs(&b.density)).max(floor);
    let worst = a.density.iter().zip(&b.density).fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()));
    if scale == 0.0 {
        worst
    } else {
        worst / scale
    }
}

fn assert_matches_brute_force(values: &[f64], spec: &HistogramSpec) {
    let fast = kde(values, spec).unwrap();
    let reference = kde_brute_force(values, spec).unwrap();
    assert_eq!(fast.centers, reference.centers);
    assert_eq!(fast.sample_count, reference.sample_count);
    assert_eq!(fast.nonfinite_count, reference.nonfinite_count);
    // The truncated tail costs at most 2.6e-18 of the kernel peak K_h(0) = 1 / (h sqrt(2 pi)), a
    // bound that matters only when the range sees nothing but far tails of outside values.
    let kernel_peak = 1.0 / (spec.bandwidth * std::f64::consts::TAU.sqrt());
    let difference = relative_difference_with_floor(&fast, &reference, 3e-6 * kernel_peak);
    assert!(
        difference <= 1e-12,
        "{spec:?}, n = {}: relative difference {difference:e}",
        values.len()
    );
}

/// Random values over and beyond the range, with NaN and infinities mixed in.
fn random_values(rng: &mut Rng, n: usize, spec: &HistogramSpec) -> Vec<f64> {
    let margin = 12.0 * spec.bandwidth;
    (0..n)
        .map(|i| match i % 17 {
            5 => f64::NAN,
            11 => f64::INFINITY,
            13 => f64::NEG_INFINITY,
            _ => rng.uniform_in(spec.lo - margin, spec.hi + margin),
        })
        .collect()
}

fn test_specs() -> Vec<HistogramSpec> {
    vec![
        HistogramSpec::default(),
        HistogramSpec { bins: 57, lo: -1.0, hi: 0.5, bandwidth: 0.03 },
        // Kernel much wider than a bin, reaching across the whole range.
        HistogramSpec { bins: 201, lo: 0.0, hi: 1.0, bandwidth: 0.2 },
        // Kernel narrower than a bin.
        HistogramSpec { bins: 11, lo: -1.0, hi: 1.0, bandwidth: 0.05 },
        // Three bins five kernels apart. (Far from the origin, e.g. [10, 10.001] with h = 1e-4,
        // both sums lose digits to x - x_i itself: ulp(10) / h = 2e-11.)
        HistogramSpec { bins: 3, lo: -0.01, hi: 0.01, bandwidth: 0.002 },
    ]
}

#[test]
fn equals_brute_force_on_random_values() {
    let mut rng = Rng::new(7);
    for spec in test_specs() {
        for n in [1, 2, 7, 100, 1000] {
            let values = random_values(&mut rng, n, &spec);
            assert_matches_brute_force(&values, &spec);
        }
    }
}

#[test]
fn equals_brute_force_at_and_beyond_the_range_ends() {
    let spec = HistogramSpec::default();
    let h = spec.bandwidth;
    let values = [
        spec.lo,
        spec.hi,
        spec.lo - 0.5 * h,
        spec.hi + 3.0 * h,
        spec.lo - 8.99 * h,
        spec.hi + 9.01 * h,
        spec.lo + 1e-13,
        spec.hi - 1e-13,
        1e300,
        -1e300,
        f64::NAN,
    ];
    assert_matches_brute_force(&values, &spec);
    let histogram = kde(&values, &spec).unwrap();
    assert_eq!(histogram.sample_count, 10);
    assert_eq!(histogram.nonfinite_count, 1);
    assert!(histogram.density[0] > 0.0 && histogram.density[1000] > 0.0);
}

#[test]
fn equals_brute_force_on_a_clustered_sample() {
    let components = [gaussian(0.6, -0.5, 0.02), gaussian(0.4, 0.3, 0.05)];
    let values = mixture_samples(&components, 5000, 3);
    assert_matches_brute_force(&values, &HistogramSpec::default());
}

#[test]
fn centers_span_the_range_with_both_ends() {
    let histogram = kde(&[0.0], &HistogramSpec::default()).unwrap();
    assert_eq!(histogram.centers.len(), 1001);
    assert_eq!(histogram.centers[0], -2.0);
    assert_eq!(histogram.centers[1000], 2.0);
    assert!((histogram.centers[1] - histogram.centers[0] - 0.004).abs() < 1e-15);
    assert!((histogram.centers[500]).abs() < 1e-15);
}

#[test]
fn integrates_to_one_for_values_well_inside_the_range() {
    let components = [gaussian(0.5, -0.4, 0.05), gaussian(0.5, 0.6, 0.2)];
    let values = mixture_samples(&components, 20_000, 11);
    let spec = HistogramSpec::default();
    let histogram = kde(&values, &spec).unwrap();
    let spacing = (spec.hi - spec.lo) / (spec.bins - 1) as f64;
    let integral: f64 = histogram.density.iter().sum::<f64>() * spacing;
    assert!((integral - 1.0).abs() < 1e-9, "integral {integral}");
}

#[test]
fn invariant_under_permutation_of_the_values() {
    let components = [gaussian(0.7, 0.0, 0.03), gaussian(0.3, 0.5, 0.1)];
    let mut values = mixture_samples(&components, 100_000, 5);
    let spec = HistogramSpec::default();
    let original = kde(&values, &spec).unwrap();
    Rng::new(99).shuffle(&mut values);
    let shuffled = kde(&values, &spec).unwrap();
    assert!(relative_difference(&original, &shuffled) < 1e-13);
}

#[test]
fn identical_bits_with_one_or_two_threads() {
    let components = [gaussian(0.5, -0.2, 0.04), gaussian(0.5, 0.4, 0.08)];
    let values = mixture_samples(&components, 300_000, 21);
    let spec = HistogramSpec::default();
    let run_with = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| kde(&values, &spec).unwrap())
    };
    assert_eq!(run_with(1), run_with(2));
}

#[test]
fn empty_input_gives_zero_density() {
    let spec = HistogramSpec::default();
    for values in [vec![], vec![f64::NAN, f64::INFINITY]] {
        let histogram = kde(&values, &spec).unwrap();
        assert_eq!(histogram.sample_count, 0);
        assert_eq!(histogram.nonfinite_count, values.len());
        assert_eq!(histogram.density, vec![0.0; 1001]);
        assert_eq!(histogram.centers.len(), 1001);
    }
}

#[test]
fn values_out_of_reach_count_but_add_nothing() {
    let histogram = kde(&[5.0, -7.5], &HistogramSpec::default()).unwrap();
    assert_eq!(histogram.sample_count, 2);
    assert!(histogram.density.iter().all(|&h| h == 0.0));
}

#[test]
fn invalid_specs_are_rejected() {
    let good = HistogramSpec::default();
    let bad = [
        HistogramSpec { bins: 2, ..good },
        HistogramSpec { bins: 0, ..good },
        HistogramSpec { bins: usize::MAX, ..good },
        HistogramSpec { lo: 2.0, hi: 2.0, ..good },
        HistogramSpec { lo: 3.0, hi: 2.0, ..good },
        HistogramSpec { lo: f64::NAN, ..good },
        HistogramSpec { hi: f64::INFINITY, ..good },
        HistogramSpec { lo: -f64::MAX, hi: f64::MAX, ..good },
        HistogramSpec { bandwidth: 0.0, ..good },
        HistogramSpec { bandwidth: -0.01, ..good },
        HistogramSpec { bandwidth: f64::NAN, ..good },
        HistogramSpec { bandwidth: f64::INFINITY, ..good },
        HistogramSpec { bandwidth: 1e-320, ..good },
    ];
    for spec in bad {
        for result in [kde(&[0.0], &spec), kde_brute_force(&[0.0], &spec)] {
            assert!(matches!(result, Err(Error::InvalidParameter(_))), "{spec:?} accepted");
        }
    }
}
