"""Normalized kernel-density curvature histograms and their analysis (paper Sections 3.1-3.2).

The histogram is the Gaussian-kernel density of eq. 4-5 evaluated at each bin centre (computed
in Rust in time linear in the number of values, equal to the brute-force sum). The analysis
finds robust peaks and valleys from the second derivative (eq. 6), the mean and standard
deviation, and a Gaussian mixture whose components start between consecutive valleys and are
refined by EM (Fig. 10).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _core

_SPEC = _core.defaults()["histogram"]
_ANALYSIS = _core.defaults()["analysis"]

#: The paper's histogram (Section 5.1): 1001 bins over [-2, 2], kernel deviation h = 0.01
#: (the core's ``HistogramSpec::default()``).
DEFAULT_BINS: int = _SPEC["bins"]
DEFAULT_RANGE: tuple[float, float] = (_SPEC["lo"], _SPEC["hi"])
DEFAULT_BANDWIDTH: float = _SPEC["bandwidth"]


@dataclass(frozen=True)
class Mixture:
    """Gaussian mixture of a histogram (Section 3.2.2).

    Attributes
    ----------
    weights, means, stds : (k,) float64
        Component weights (summing to 1), means and standard deviations, in the histogram's
        units (normalized curvature).
    iterations : int
        EM iterations until convergence.
    converged : bool
    log_likelihood : float
        Density-weighted log-likelihood of the histogram bins.
    """

    weights: np.ndarray
    means: np.ndarray
    stds: np.ndarray
    iterations: int
    converged: bool
    log_likelihood: float

    @classmethod
    def from_core(cls, fields: dict) -> Mixture:
        components = np.array(fields["components"], dtype=np.float64).reshape(-1, 3)
        return cls(
            weights=components[:, 0],
            means=components[:, 1],
            stds=components[:, 2],
            iterations=int(fields["iterations"]),
            converged=bool(fields["converged"]),
            log_likelihood=float(fields["log_likelihood"]),
        )

    def __len__(self) -> int:
        return len(self.weights)

    def density(self, x: np.ndarray) -> np.ndarray:
        """Mixture density at ``x``."""
        x = np.asarray(x, dtype=np.float64)[..., None]
        gauss = np.exp(-0.5 * ((x - self.means) / self.stds) ** 2) / (
            self.stds * np.sqrt(2 * np.pi)
        )
        return gauss @ self.weights

    def to_dict(self) -> dict:
        return {
            "weights": self.weights.tolist(),
            "means": self.means.tolist(),
            "stds": self.stds.tolist(),
            "iterations": self.iterations,
            "converged": self.converged,
            "log_likelihood": self.log_likelihood,
        }


@dataclass(frozen=True)
class Histogram:
    """A kernel-density histogram with its analysis.

    Attributes
    ----------
    centers : (bins,) float64
        Bin centres, from ``range[0]`` to ``range[1]`` inclusive.
    density : (bins,) float64
        Eq. 4 at each centre; integrates to the share of values inside the range.
    bandwidth : float
        Kernel standard deviation h.
    sample_count : int
        Finite values used (n of eq. 4); ``nonfinite_count`` NaN or infinite values were left out.
    peak_bins, valley_bins : (k,) int64
        Bin indices of the significant peaks (modes holding at least ``min_mode_mass`` of the
        values) and of the valleys bracketing them: the deepest bin between consecutive peaks
        and the feet outside the first and last.
    raw_peak_bins, raw_valley_bins : (k,) int64
        Every robust peak and valley of Section 3.2.1 (second-derivative extrema in a sliding
        window), including the bumps of isolated values in sparse tails.
    peaks, valleys : (k,) float64
        Positions (bin centres) of the significant peaks and valleys.
    mean, std : float
        Mean and standard deviation of the density.
    mixture : Mixture or None
        Gaussian mixture started from consecutive valley pairs, refined by EM.
    """

    centers: np.ndarray
    density: np.ndarray
    bandwidth: float
    sample_count: int
    nonfinite_count: int
    peak_bins: np.ndarray
    valley_bins: np.ndarray
    raw_peak_bins: np.ndarray
    raw_valley_bins: np.ndarray
    mean: float
    std: float
    mixture: Mixture | None

    @property
    def peaks(self) -> np.ndarray:
        return self.centers[self.peak_bins]

    @property
    def valleys(self) -> np.ndarray:
        return self.centers[self.valley_bins]

    @property
    def second_derivative(self) -> np.ndarray:
        """Eq. 6: ``H(i+1) + H(i-1) - 2 H(i)``."""
        return _core.second_derivative(self.density)

    def summary(self) -> dict:
        """JSON-ready summary (no per-bin arrays)."""
        return {
            "bins": len(self.centers),
            "range": [float(self.centers[0]), float(self.centers[-1])],
            "bandwidth": self.bandwidth,
            "sample_count": self.sample_count,
            "nonfinite_count": self.nonfinite_count,
            "mean": self.mean,
            "std": self.std,
            "peaks": self.peaks.tolist(),
            "valleys": self.valleys.tolist(),
            "raw_peak_count": len(self.raw_peak_bins),
            "raw_valley_count": len(self.raw_valley_bins),
            "mixture": self.mixture.to_dict() if self.mixture else None,
        }


def histogram(
    values,
    bins: int = DEFAULT_BINS,
    range: tuple[float, float] = DEFAULT_RANGE,  # noqa: A002 - numpy's name for it
    bandwidth: float = DEFAULT_BANDWIDTH,
    *,
    window: int = _ANALYSIS["window"],
    mixture: bool = _ANALYSIS["fit_mixture"],
    max_em_iterations: int = _ANALYSIS["max_em_iterations"],
    min_mode_mass: float = _ANALYSIS["min_mode_mass"],
) -> Histogram:
    """Kernel-density histogram of ``values`` (eq. 4-5) and its analysis (Section 3.2).

    Parameters
    ----------
    values : (n,) float
        Usually a normalized curvature (:meth:`Curvature.normalized`); NaN values are skipped
        and counted.
    bins : int, default 1001
        Number of bin centres over ``range`` (both ends included). More bins resolve finer
        structure but the kernel, not the bins, sets the resolution.
    range : (float, float), default (-2, 2)
        Histogram range in normalized curvature; values outside still contribute to the bins
        their kernel reaches.
    bandwidth : float, default 0.01
        Kernel standard deviation h. Larger h smooths noise but merges close modes; the
        analysis breaks down when the curvature noise exceeds about h (Section 3.1.2).
    window : int, default 3
        Half-width in bins of the sliding window of robust peaks and valleys.
    mixture : bool, default True
        Fit the Gaussian mixture (one component per significant mode to start with).
    min_mode_mass : float, default 0.005
        Share of the values a mode must hold to count as a peak. Lower it to see smaller
        features; the raw extrema are always in ``raw_peak_bins``.

    Returns
    -------
    Histogram
    """
    values = np.ascontiguousarray(values, dtype=np.float64).ravel()
    lo, hi = range
    centers, density, sample_count, nonfinite = _core.kde(
        values, bins=bins, lo=lo, hi=hi, bandwidth=bandwidth
    )
    analysis = _core.analyze_histogram(
        centers,
        density,
        sample_count,
        window=window,
        fit_mixture=mixture,
        max_em_iterations=max_em_iterations,
        min_mode_mass=min_mode_mass,
    )
    return Histogram(
        centers=centers,
        density=density,
        bandwidth=float(bandwidth),
        sample_count=int(sample_count),
        nonfinite_count=int(nonfinite),
        peak_bins=np.asarray(analysis["peaks"], dtype=np.int64),
        valley_bins=np.asarray(analysis["valleys"], dtype=np.int64),
        raw_peak_bins=np.asarray(analysis["raw_peaks"], dtype=np.int64),
        raw_valley_bins=np.asarray(analysis["raw_valleys"], dtype=np.int64),
        mean=float(analysis["mean"]),
        std=float(analysis["std"]),
        mixture=Mixture.from_core(analysis["mixture"]) if analysis["mixture"] else None,
    )
