//! Second derivative (eq. 6), robust peaks and valleys (Sec. 3.2.1), valley selections, moments
//! and the full analysis, on histograms whose answer is known.

mod common;

use common::histogram::{
    default_bin_of, default_centers, expected_kde, gaussian, mixture_samples, TrueComponent,
};
use curvhist_core::analysis::{
    analyze, mode_boundaries, moments, peaks_and_valleys, second_derivative, significant_valleys,
    AnalysisOptions, Extrema, DEFAULT_VALLEY_FRACTION,
};
use curvhist_core::histogram::{kde, Histogram, HistogramSpec};
use curvhist_core::Error;

const H: f64 = 0.01;
const WINDOW: usize = 3;

/// Three modes of different widths and weights (the brief's example).
const THREE_MODES: [TrueComponent; 3] =
    [gaussian(0.5, -0.5, 0.03), gaussian(0.3, 0.0, 0.05), gaussian(0.2, 0.4, 0.02)];

fn analytic_histogram(components: &[TrueComponent]) -> Histogram {
    let centers = default_centers();
    let density = expected_kde(&centers, components, H);
    Histogram { centers, density, sample_count: 1, nonfinite_count: 0 }
}

fn sampled_histogram(components: &[TrueComponent], n: usize, seed: u64) -> Histogram {
    kde(&mixture_samples(components, n, seed), &HistogramSpec::default()).unwrap()
}

fn assert_near_bin(found: usize, expected: f64, tolerance_bins: usize) {
    let expected = default_bin_of(expected);
    assert!(found.abs_diff(expected) <= tolerance_bins, "bin {found}, expected about {expected}");
}

#[test]
fn second_derivative_is_exact_on_small_cases() {
    assert_eq!(second_derivative(&[0.0, 1.0, 4.0, 9.0, 16.0]), vec![0.0, 2.0, 2.0, 2.0, 0.0]);
    assert_eq!(second_derivative(&[1.0, 0.0, 1.0]), vec![0.0, 2.0, 0.0]);
    assert_eq!(second_derivative(&[3.0, 5.0, 2.0, 2.0]), vec![0.0, -5.0, 3.0, 0.0]);
    assert_eq!(second_derivative(&[1.0, 2.0]), vec![0.0, 0.0]);
    assert!(second_derivative(&[]).is_empty());
}

#[test]
fn a_single_gaussian_gives_one_peak_bracketed_by_its_feet() {
    let sigma: f64 = 0.05;
    let histogram = analytic_histogram(&[gaussian(1.0, 0.2, sigma)]);
    let extrema = peaks_and_valleys(&histogram.density, WINDOW);
    assert_eq!(extrema.peaks, vec![default_bin_of(0.2)]);
    // D2 is largest at the inflection shoulders, mean +- sqrt(3) times the histogram std.
    let foot = 3.0_f64.sqrt() * (sigma * sigma + H * H).sqrt();
    assert_eq!(extrema.valleys.len(), 2, "{extrema:?}");
    assert_near_bin(extrema.valleys[0], 0.2 - foot, 1);
    assert_near_bin(extrema.valleys[1], 0.2 + foot, 1);
}

#[test]
fn three_modes_give_three_peaks_at_their_means() {
    let histogram = analytic_histogram(&THREE_MODES);
    let extrema = peaks_and_valleys(&histogram.density, WINDOW);
    assert_eq!(extrema.peaks.len(), 3, "{extrema:?}");
    for (&peak, mode) in extrema.peaks.iter().zip(&THREE_MODES) {
        assert_near_bin(peak, mode.mean, 1);
    }
    // One boundary between each pair of consecutive modes, in the emptiest part of the gap.
    let boundaries = mode_boundaries(&histogram.density, &extrema).unwrap();
    assert_eq!(boundaries.len(), 2);
    assert!(boundaries[0] > default_bin_of(-0.4) && boundaries[0] < default_bin_of(-0.15));
    assert!(boundaries[1] > default_bin_of(0.15) && boundaries[1] < default_bin_of(0.33));
}

#[test]
fn three_modes_are_found_in_a_sampled_histogram() {
    let histogram = sampled_histogram(&THREE_MODES, 200_000, 17);
    let extrema = peaks_and_valleys(&histogram.density, WINDOW);
    let top = histogram.density.iter().fold(0.0_f64, |m, &h| m.max(h));
    // Sparse tail samples make small bumps of their own; the modes are the substantial peaks.
    let modes: Vec<usize> =
        extrema.peaks.iter().copied().filter(|&p| histogram.density[p] > 0.05 * top).collect();
    assert_eq!(modes.len(), 3, "{extrema:?}");
    for (&peak, mode) in modes.iter().zip(&THREE_MODES) {
        assert_near_bin(peak, mode.mean, 2);
    }
}

#[test]
fn overlapping_modes_share_one_valley_at_the_density_minimum() {
    let histogram = analytic_histogram(&[gaussian(0.5, -0.05, 0.03), gaussian(0.5, 0.08, 0.03)]);
    let extrema = peaks_and_valleys(&histogram.density, WINDOW);
    assert_eq!(extrema.peaks.len(), 2, "{extrema:?}");
    let between: Vec<usize> = extrema
        .valleys
        .iter()
        .copied()
        .filter(|&v| extrema.peaks[0] < v && v < extrema.peaks[1])
        .collect();
    assert_eq!(between.len(), 1, "{extrema:?}");
    let lowest_between = (extrema.peaks[0]..extrema.peaks[1])
        .min_by(|&a, &b| histogram.density[a].total_cmp(&histogram.density[b]))
        .unwrap();
    assert_eq!(between[0], lowest_between);
}

#[test]
fn a_shoulder_is_not_a_peak() {
    // A small mode on the flank of a large one: its own concave run, but no density maximum.
    let histogram = analytic_histogram(&[gaussian(0.85, 0.0, 0.03), gaussian(0.15, 0.075, 0.025)]);
    let right_flank = &histogram.density[default_bin_of(0.0)..];
    assert!(right_flank.windows(2).all(|pair| pair[1] <= pair[0]), "not a shoulder");
    let d2 = second_derivative(&histogram.density);
    let concave_runs = d2.windows(2).filter(|pair| pair[0] >= 0.0 && pair[1] < 0.0).count();
    assert_eq!(concave_runs, 2, "the shoulder has a concave run of its own");
    let extrema = peaks_and_valleys(&histogram.density, WINDOW);
    assert_eq!(extrema.peaks, vec![default_bin_of(0.0)], "{extrema:?}");
}

#[test]
fn sampled_inflections_make_no_peaks() {
    // Few samples: D2 noise flips sign around each inflection point; only the modes remain.
    let histogram = sampled_histogram(&THREE_MODES, 20_000, 1);
    let extrema = peaks_and_valleys(&histogram.density, WINDOW);
    let top = histogram.density.iter().fold(0.0_f64, |m, &h| m.max(h));
    let substantial: Vec<usize> =
        extrema.peaks.iter().copied().filter(|&p| histogram.density[p] > 1e-3 * top).collect();
    assert_eq!(substantial.len(), 3, "{extrema:?}");
}

#[test]
fn flat_and_empty_histograms_have_no_extrema() {
    for density in [vec![0.0; 1001], vec![0.25; 1001], vec![], vec![1.0]] {
        assert_eq!(peaks_and_valleys(&density, WINDOW), Extrema::default());
    }
}

#[test]
fn truncated_tails_add_no_extrema() {
    // One value: the kernel is cut at 9 h, where the density drops from 1e-18 of its top to 0.
    let histogram = kde(&[0.1], &HistogramSpec::default()).unwrap();
    let extrema = peaks_and_valleys(&histogram.density, WINDOW);
    assert_eq!(extrema.peaks, vec![default_bin_of(0.1)]);
    assert_eq!(extrema.valleys.len(), 2, "{extrema:?}");
}

#[test]
fn a_wider_window_ignores_narrower_fluctuations() {
    let histogram = sampled_histogram(&THREE_MODES, 20_000, 5);
    let narrow = peaks_and_valleys(&histogram.density, 1);
    let wide = peaks_and_valleys(&histogram.density, 8);
    assert!(wide.peaks.len() <= narrow.peaks.len());
    assert!(wide.valleys.len() <= narrow.valleys.len());
}

#[test]
fn significant_valleys_keep_the_deep_ones() {
    // A dominant plane-like peak and a small, separated edge bump: the feet outside, and one
    // valley at the emptiest bin of the gap (the two inner feet share one convex run).
    let histogram = analytic_histogram(&[gaussian(0.97, 0.0, 0.02), gaussian(0.03, 0.5, 0.04)]);
    let extrema = peaks_and_valleys(&histogram.density, WINDOW);
    assert_eq!(extrema.peaks.len(), 2);
    assert_eq!(extrema.valleys.len(), 3, "{extrema:?}");
    let top = histogram.density[extrema.peaks[0]];
    let kept = significant_valleys(&histogram.density, &extrema, DEFAULT_VALLEY_FRACTION).unwrap();
    assert_eq!(kept, extrema.valleys);
    // A stricter fraction drops the outer foot of the big peak, at 0.22 of its top.
    let strict = significant_valleys(&histogram.density, &extrema, 0.1).unwrap();
    assert_eq!(strict, extrema.valleys[1..].to_vec());
    assert!(histogram.density[extrema.valleys[0]] > 0.2 * top);
}

#[test]
fn significant_valleys_keep_the_lowest_one_per_gap() {
    let density = [0.0, 0.1, 0.5, 1.0, 0.3, 0.2, 0.25, 0.15, 0.6, 0.05, 0.02, 0.9, 0.4, 0.1];
    let extrema = Extrema { peaks: vec![3, 8, 11], valleys: vec![1, 4, 5, 7, 9, 10, 12, 13] };
    let kept = significant_valleys(&density, &extrema, 0.3).unwrap();
    // Gap before 3: {1}; between 3 and 8: {4, 5, 7} -> 7; between 8 and 11: {9, 10} -> 10;
    // after 11: {13} (12 is too high).
    assert_eq!(kept, vec![1, 7, 10, 13]);
}

#[test]
fn valley_selections_reject_bad_arguments() {
    let density = vec![0.0, 1.0, 0.0];
    let fine = Extrema { peaks: vec![1], valleys: vec![] };
    for fraction in [0.0, -0.1, 1.5, f64::NAN] {
        let result = significant_valleys(&density, &fine, fraction);
        assert!(matches!(result, Err(Error::InvalidParameter(_))), "fraction {fraction}");
    }
    let out_of_range = Extrema { peaks: vec![1], valleys: vec![3] };
    assert!(matches!(
        significant_valleys(&density, &out_of_range, 0.3),
        Err(Error::InvalidParameter(_))
    ));
    assert!(matches!(mode_boundaries(&density, &out_of_range), Err(Error::InvalidParameter(_))));
}

#[test]
fn moments_match_the_mixture() {
    let histogram = analytic_histogram(&THREE_MODES);
    let m = moments(&histogram);
    let mean: f64 = THREE_MODES.iter().map(|c| c.weight * c.mean).sum();
    let second: f64 =
        THREE_MODES.iter().map(|c| c.weight * (c.std * c.std + H * H + c.mean * c.mean)).sum();
    assert!((m.mean - mean).abs() < 1e-9, "{m:?}");
    assert!((m.std - (second - mean * mean).sqrt()).abs() < 1e-9, "{m:?}");

    let empty = Histogram { density: vec![0.0; 1001], ..histogram };
    assert!(moments(&empty).mean.is_nan() && moments(&empty).std.is_nan());
}

#[test]
fn analyze_fits_one_component_per_mode() {
    let histogram = sampled_histogram(&THREE_MODES, 200_000, 23);
    let analysis = analyze(&histogram, &AnalysisOptions::default());
    let mixture = analysis.mixture.expect("a mixture");
    assert!(mixture.converged);
    assert_eq!(mixture.components.len(), 3, "{mixture:?}");
    for (fitted, truth) in mixture.components.iter().zip(&THREE_MODES) {
        assert!((fitted.mean - truth.mean).abs() < 0.005, "{fitted:?} vs {truth:?}");
    }
}

#[test]
fn analyze_skips_the_mixture_when_asked_or_empty() {
    let histogram = sampled_histogram(&THREE_MODES, 10_000, 1);
    let options = AnalysisOptions { fit_mixture: false, ..AnalysisOptions::default() };
    assert!(analyze(&histogram, &options).mixture.is_none());

    let empty = kde(&[], &HistogramSpec::default()).unwrap();
    let analysis = analyze(&empty, &AnalysisOptions::default());
    assert!(analysis.mixture.is_none());
    assert_eq!(analysis.extrema, Extrema::default());
}

#[test]
fn sparse_tail_bumps_are_not_significant_modes() {
    // Two real modes plus 40 isolated values spread over the right tail (as the vertices of a
    // sharp edge are): each isolated value makes a robust peak of its own.
    let mut values =
        mixture_samples(&[gaussian(0.7, 0.0, 0.01), gaussian(0.3, 0.3, 0.02)], 20_000, 5);
    values.extend((0..40).map(|i| 0.6 + 0.03 * i as f64));
    let histogram = kde(&values, &HistogramSpec::default()).unwrap();
    let analysis = analyze(&histogram, &AnalysisOptions::default());
    assert!(analysis.extrema.peaks.len() > 30, "raw peaks: {}", analysis.extrema.peaks.len());
    assert_eq!(analysis.significant.peaks.len(), 2);
    assert_near_bin(analysis.significant.peaks[0], 0.0, 2);
    assert_near_bin(analysis.significant.peaks[1], 0.3, 2);
    // Valleys bracket each mode: the foot left of the first, one between, the foot right of the last.
    let valleys = &analysis.significant.valleys;
    assert_eq!(valleys.len(), 3);
    assert!(valleys[0] < default_bin_of(0.0) && valleys[2] > default_bin_of(0.3));
    assert!(valleys[1] > default_bin_of(0.05) && valleys[1] < default_bin_of(0.25));
    let mixture = analysis.mixture.unwrap();
    assert!(mixture.converged, "EM did not converge in {} iterations", mixture.iterations);
}

#[test]
fn significant_modes_keep_at_least_the_dominant_peak() {
    let histogram = sampled_histogram(&[gaussian(1.0, 0.1, 0.02)], 50, 9);
    let analysis =
        analyze(&histogram, &AnalysisOptions { min_mode_mass: 0.9, ..Default::default() });
    assert_eq!(analysis.significant.peaks.len(), 1);
}
