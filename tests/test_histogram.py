"""Kernel-density histograms (eq. 4-5) and their analysis (Section 3.2) from Python."""

from __future__ import annotations

import numpy as np
import pytest

import curvhist
from curvhist import _core
from support import rng


def test_kde_equals_the_brute_force_sum_of_eq4():
    generator = rng(0)
    values = np.concatenate(
        [generator.normal(0.1, 0.05, 3000), generator.uniform(-2.2, 2.2, 500), [np.nan]]
    )
    fast = curvhist.histogram(values)
    _, brute, count, nonfinite = _core.kde_brute_force(values, 1001, -2.0, 2.0, 0.01)
    assert count == len(values) - 1 and nonfinite == 1
    assert fast.sample_count == count and fast.nonfinite_count == 1
    assert np.max(np.abs(fast.density - brute)) < 1e-12 * brute.max()


def test_kde_of_a_single_value_is_the_gaussian_kernel():
    hist = curvhist.histogram(np.array([0.25]), mixture=False)
    expected = np.exp(-0.5 * ((hist.centers - 0.25) / 0.01) ** 2) / (0.01 * np.sqrt(2 * np.pi))
    assert np.allclose(hist.density, expected, atol=1e-12 * expected.max())
    assert hist.centers[0] == -2.0 and hist.centers[-1] == 2.0 and len(hist.centers) == 1001


def test_density_integrates_to_one_inside_the_range():
    values = rng(1).normal(0.0, 0.2, 20000)
    hist = curvhist.histogram(values)
    assert np.trapezoid(hist.density, hist.centers) == pytest.approx(1.0, abs=1e-6)
    assert hist.mean == pytest.approx(values.mean(), abs=2e-3)
    assert hist.std == pytest.approx(np.hypot(values.std(), 0.01), rel=0.02)


def test_peaks_and_valleys_of_a_three_mode_histogram():
    generator = rng(2)
    values = np.concatenate(
        [
            generator.normal(-0.5, 0.03, 30000),
            generator.normal(0.0, 0.02, 50000),
            generator.normal(0.4, 0.04, 20000),
        ]
    )
    hist = curvhist.histogram(values)
    for mode in (-0.5, 0.0, 0.4):
        assert np.min(np.abs(hist.peaks - mode)) < 0.02
    # Between each pair of modes lies at least one valley.
    for left, right in ((-0.5, 0.0), (0.0, 0.4)):
        assert np.any((hist.valleys > left) & (hist.valleys < right))
    assert hist.mixture is not None
    means = np.sort(hist.mixture.means[hist.mixture.weights > 0.1])
    assert np.allclose(means, [-0.5, 0.0, 0.4], atol=0.02)


def test_single_gaussian_has_one_peak():
    values = rng(3).normal(0.2, 0.05, 50000)
    hist = curvhist.histogram(values)
    assert len(hist.peaks) == 1 and abs(hist.peaks[0] - 0.2) < 0.01


def test_invalid_histogram_options_raise_value_error():
    with pytest.raises(ValueError):
        curvhist.histogram(np.zeros(10), bandwidth=0.0)
    with pytest.raises(ValueError):
        curvhist.histogram(np.zeros(10), range=(1.0, -1.0))
    with pytest.raises(ValueError):
        curvhist.histogram(np.zeros(10), bins=1)


def test_empty_input_gives_a_zero_histogram():
    hist = curvhist.histogram(np.array([np.nan, np.nan]))
    assert hist.sample_count == 0 and hist.nonfinite_count == 2
    assert not np.any(hist.density)
