"""Static figures (matplotlib, Agg backend): histograms with peaks, valleys and mixture."""

from __future__ import annotations

import os

import numpy as np

from .histogram import Histogram
from .io import atomic_path


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def draw_histogram(axes, histogram: Histogram, title: str) -> None:
    """Density curve, robust peaks (triangles), valleys (dashed lines) and the mixture."""
    centers, density = histogram.centers, histogram.density
    axes.plot(centers, density, color="#1f4e79", linewidth=1.2, label="KDE density")
    if len(histogram.peak_bins):
        axes.plot(
            histogram.peaks,
            density[histogram.peak_bins],
            "v",
            color="#c00000",
            markersize=5,
            label="peaks",
        )
    for i, x in enumerate(histogram.valleys):
        axes.axvline(
            x, color="#7f7f7f", linestyle="--", linewidth=0.7, label="valleys" if i == 0 else None
        )
    if histogram.mixture is not None and len(histogram.mixture):
        axes.plot(
            centers,
            histogram.mixture.density(centers),
            color="#ed7d31",
            linewidth=0.9,
            linestyle=":",
            label=f"mixture ({len(histogram.mixture)} components)",
        )
    axes.set_xlim(*_visible_range(histogram))
    # Log scale: the dominant peak is tens of times higher than the features beside it.
    top = max(float(density.max(initial=0.0)), 1e-12)
    axes.set_yscale("log")
    axes.set_ylim(top * 1e-4, top * 2.0)
    axes.set_title(title, fontsize=10)
    axes.set_xlabel("normalized curvature (x mean edge length)")
    axes.set_ylabel("density (log)")
    axes.legend(fontsize=7, loc="upper right")


def _visible_range(histogram: Histogram) -> tuple[float, float]:
    """Zoom to where the density is visible (1e-3 of its maximum), with a margin."""
    significant = np.flatnonzero(histogram.density > 1e-3 * histogram.density.max(initial=0))
    if len(significant) == 0:
        return float(histogram.centers[0]), float(histogram.centers[-1])
    lo, hi = histogram.centers[significant[0]], histogram.centers[significant[-1]]
    margin = max(0.05 * (hi - lo), 5 * histogram.bandwidth)
    return float(max(lo - margin, histogram.centers[0])), float(
        min(hi + margin, histogram.centers[-1])
    )


def save_histogram_figure(
    histograms: dict[str, Histogram], path: str | os.PathLike, title: str = ""
) -> None:
    """One panel per histogram, written atomically to a PNG."""
    plt = _pyplot()
    count = len(histograms)
    columns = 2 if count > 1 else 1
    rows = (count + columns - 1) // columns
    figure, axes = plt.subplots(rows, columns, figsize=(6 * columns, 3.6 * rows), squeeze=False)
    for ax, (name, histogram) in zip(axes.flat, histograms.items()):
        draw_histogram(ax, histogram, f"{name} curvature")
    for ax in list(axes.flat)[count:]:
        ax.set_visible(False)
    if title:
        figure.suptitle(title, fontsize=11)
    figure.tight_layout()
    with atomic_path(path) as temporary:
        figure.savefig(temporary, dpi=110, format="png")
    plt.close(figure)
