"""Static figures (matplotlib, Agg backend): histograms with peaks, valleys, segmentation
thresholds and the fitted mixture."""

from __future__ import annotations

import os

import numpy as np

from .histogram import Histogram
from .io import atomic_path


def new_figure(width: float, height: float):
    """A matplotlib Figure drawn by the Agg backend, without pyplot (no global state, no GUI
    backend search; imported late, matplotlib costs 0.3-0.8 s to import)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(width, height))
    FigureCanvasAgg(figure)
    return figure


def draw_histogram(axes, histogram: Histogram, title: str, thresholds=()) -> None:
    """Density curve, robust peaks (triangles), valleys (dashed grey lines), segmentation
    thresholds (solid green lines) and the mixture (dotted)."""
    from matplotlib import ticker

    centers, density = histogram.centers, histogram.density
    axes.set_title(title, fontsize=10)
    axes.set_xlabel("normalized curvature (x mean edge length)")
    if not (density > 0).any():  # no vertex with a defined curvature: no log axis possible
        axes.text(
            0.5,
            0.5,
            "no defined curvature",
            ha="center",
            va="center",
            transform=axes.transAxes,
            color="#555555",
        )
        axes.set_yticks([])
        return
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
    for i, x in enumerate(thresholds):
        axes.axvline(x, color="#2ca02c", linewidth=1.0, label="thresholds" if i == 0 else None)
    if histogram.mixture is not None and len(histogram.mixture):
        axes.plot(
            centers,
            histogram.mixture.density(centers),
            color="#ed7d31",
            linewidth=0.9,
            linestyle=":",
            label=f"mixture ({len(histogram.mixture)} components)",
        )
    axes.set_xlim(*visible_range(histogram))
    # Log scale: the dominant peak is tens of times higher than the features beside it.
    top = max(float(density.max(initial=0.0)), 1e-12)
    axes.set_yscale("log")
    axes.set_ylim(top * 1e-4, top * 2.0)
    # Decades only: matplotlib's minor log ticks cost most of the drawing time.
    axes.yaxis.set_major_locator(ticker.LogLocator(base=10.0, numticks=6))
    axes.yaxis.set_minor_locator(ticker.NullLocator())
    axes.yaxis.set_major_formatter(ticker.FuncFormatter(lambda value, _: f"{value:g}"))
    axes.set_ylabel("density (log)")
    axes.legend(fontsize=7, loc="upper right")


def visible_range(histogram: Histogram) -> tuple[float, float]:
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
    histograms: dict[str, Histogram],
    path: str | os.PathLike,
    title: str = "",
    thresholds: dict[str, list[float]] | None = None,
) -> None:
    """One panel per histogram, written atomically to a PNG; ``thresholds`` maps a
    histogram's name to the segmentation thresholds drawn on it."""
    count = len(histograms)
    columns = 2 if count > 1 else 1
    rows = (count + columns - 1) // columns
    figure = new_figure(6 * columns, 3.6 * rows)
    axes = figure.subplots(rows, columns, squeeze=False)
    for ax, (name, histogram) in zip(axes.flat, histograms.items()):
        draw_histogram(ax, histogram, f"{name} curvature", (thresholds or {}).get(name, ()))
    for ax in list(axes.flat)[count:]:
        ax.set_visible(False)
    if title:
        figure.suptitle(title, fontsize=11)
    # Fixed margins rather than tight_layout, which measured every label (0.4 s a figure).
    figure.subplots_adjust(
        left=0.08 / columns * 2,
        right=0.98,
        bottom=0.5 / (3.6 * rows),
        top=1 - 0.45 / (3.6 * rows),
        wspace=0.18,
        hspace=0.45,
    )
    with atomic_path(path) as temporary:
        # zlib level 1: a quarter of the encoding time for a slightly bigger file
        figure.savefig(temporary, dpi=110, format="png", pil_kwargs={"compress_level": 1})
