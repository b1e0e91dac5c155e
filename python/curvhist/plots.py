"""Static figures: the histograms with peaks, valleys, segmentation thresholds and the fitted
mixture, drawn straight into a PNG with Pillow (lines, markers, text; no plotting library).

The page layout is that of the matplotlib figure curvhist drew before 0.3 (same size, margins,
colours, fonts and ticks): Pillow draws it in about 30 ms and 4 MB where matplotlib took
0.3-0.5 s and 36 MB resident (its import alone 0.3-0.8 s). Everything is drawn at twice the
resolution and halved, which smooths the lines as an antialiasing renderer would.
:func:`new_figure` (matplotlib) remains for the batch charts.
"""

from __future__ import annotations

import functools
import importlib.util
import math
import os
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from .histogram import Histogram
from .io import atomic_path

#: Resolution of the PNG (dots per inch) and the supersampling factor of the drawing.
DPI, _SUPERSAMPLE = 110, 2
#: Size of one panel in inches (as the figure before: 6 x 3.6 per histogram).
PANEL_INCHES = (6.0, 3.6)

_DENSITY, _PEAK, _VALLEY = "#1f4e79", "#c00000", "#7f7f7f"
_THRESHOLD, _MIXTURE, _MUTED = "#2ca02c", "#ed7d31", "#555555"
_XLABEL = "normalized curvature (x mean edge length)"


def new_figure(width: float, height: float):
    """A matplotlib Figure drawn by the Agg backend, without pyplot (no global state, no GUI
    backend search; imported late, matplotlib costs 0.3-0.8 s to import)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(width, height))
    FigureCanvasAgg(figure)
    return figure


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
    """One panel per histogram (two columns), written atomically to a PNG; ``thresholds``
    maps a histogram's name to the segmentation thresholds drawn on it."""
    count = len(histograms)
    columns = 2 if count > 1 else 1
    rows = max((count + columns - 1) // columns, 1)
    canvas = _Canvas(columns * PANEL_INCHES[0], rows * PANEL_INCHES[1])
    boxes = _panel_boxes(canvas, rows, columns)
    for box, (name, histogram) in zip(boxes, histograms.items()):
        _Panel(canvas, box).draw(histogram, f"{name} curvature", (thresholds or {}).get(name, ()))
    if title:
        canvas.text((canvas.width / 2, canvas.points(4)), title, 11, anchor="ma")
    image = canvas.image.reduce(_SUPERSAMPLE)  # box filter: the antialiasing
    with atomic_path(path) as temporary:
        # zlib level 1: a quarter of the encoding time for a slightly bigger file
        image.save(temporary, format="png", compress_level=1)


def _panel_boxes(canvas: _Canvas, rows: int, columns: int) -> list[tuple[float, ...]]:
    """(left, top, right, bottom) in pixels of each panel's axes, row by row: the fixed
    margins of the figure (left 0.16 / columns, right 0.98, 0.5 in below and 0.45 in above,
    0.18 and 0.45 of a panel between panels)."""
    left, right = 0.16 / columns, 0.98
    bottom, top = 0.5 / (PANEL_INCHES[1] * rows), 1 - 0.45 / (PANEL_INCHES[1] * rows)
    wspace, hspace = 0.18, 0.45
    width = (right - left) / (columns + wspace * (columns - 1))
    height = (top - bottom) / (rows + hspace * (rows - 1))
    boxes = []
    for row in range(rows):
        for column in range(columns):
            x0 = left + column * width * (1 + wspace)
            y1 = top - row * height * (1 + hspace)
            boxes.append(
                (
                    x0 * canvas.width,
                    (1 - y1) * canvas.height,
                    (x0 + width) * canvas.width,
                    (1 - y1 + height) * canvas.height,
                )
            )
    return boxes


class _Canvas:
    """A white RGB image of ``width`` x ``height`` inches at :data:`DPI` x supersampling, with
    sizes in points."""

    def __init__(self, width_inches: float, height_inches: float):
        from PIL import Image, ImageDraw

        self.scale = DPI * _SUPERSAMPLE / 72.0  # pixels per point
        self.image = Image.new(
            "RGB",
            (round(width_inches * DPI) * _SUPERSAMPLE, round(height_inches * DPI) * _SUPERSAMPLE),
            "white",
        )
        self.draw = ImageDraw.Draw(self.image)
        self.width, self.height = self.image.size
        self.offset = np.zeros(2)  # of the layer drawn on (see clipped)

    @contextmanager
    def clipped(self, box):
        """Inside, :meth:`line` and :meth:`polygon` draw on a layer the size of ``box``
        (left, top, right, bottom pixels), pasted into the image at the end: what falls
        outside the box is cut off, as plotting libraries clip data to the axes."""
        from PIL import Image, ImageDraw

        left, top, right, bottom = (round(v) for v in box)
        layer = Image.new("RGB", (right - left, bottom - top), "white")
        draw, self.draw, self.offset = self.draw, ImageDraw.Draw(layer), np.array([left, top])
        try:
            yield
        finally:
            self.draw, self.offset = draw, np.zeros(2)
            self.image.paste(layer, (left, top))

    def polygon(self, points, colour: str) -> None:
        self.draw.polygon([tuple(p) for p in np.asarray(points) - self.offset], fill=colour)

    def points(self, value: float) -> float:
        return value * self.scale

    def font(self, size: float):
        return _font(round(self.points(size)))

    def text(self, xy, text: str, size: float, anchor: str = "la", fill: str = "black") -> None:
        self.draw.text(xy, text, fill=fill, font=self.font(size), anchor=anchor)

    def text_width(self, text: str, size: float) -> float:
        return self.draw.textlength(text, font=self.font(size))

    def vertical_text(self, xy, text: str, size: float) -> None:
        """``text`` turned a quarter left, centred on ``xy``."""
        from PIL import Image, ImageDraw

        font = self.font(size)
        left, top, right, bottom = font.getbbox(text)
        label = Image.new("L", (right - left + 2, bottom - top + 2), 0)
        ImageDraw.Draw(label).text((1 - left, 1 - top), text, fill=255, font=font)
        label = label.rotate(90, expand=True)
        corner = (round(xy[0] - label.width / 2), round(xy[1] - label.height / 2))
        self.image.paste((0, 0, 0), corner, label)

    def line(self, points, colour: str, width: float, dashes=None) -> None:
        """A polyline (``points`` (n, 2) pixels, NaN rows break it), ``width`` in points,
        ``dashes`` (on, off) in multiples of the width, or solid."""
        points = np.asarray(points, dtype=np.float64) - self.offset
        pixels = max(round(self.points(width)), 1)
        for run in _finite_runs(points):
            pieces = [run] if dashes is None else _dashed(run, [d * pixels for d in dashes])
            for piece in pieces:
                if len(piece) >= 2:
                    self.draw.line(piece.ravel().tolist(), fill=colour, width=pixels, joint="curve")


def preload_font() -> None:
    """Import Pillow and open the figure's font (done once a process)."""
    _font(round(10 * DPI * _SUPERSAMPLE / 72.0))


@functools.cache
def _font(pixels: int):
    """DejaVu Sans (the font matplotlib ships, found without importing matplotlib) at
    ``pixels``; Pillow's own scalable font when it is not installed."""
    from PIL import ImageFont

    spec = importlib.util.find_spec("matplotlib")
    for folder in (spec.submodule_search_locations or []) if spec else []:
        candidate = Path(folder) / "mpl-data" / "fonts" / "ttf" / "DejaVuSans.ttf"
        if candidate.is_file():
            return ImageFont.truetype(str(candidate), pixels)
    return ImageFont.load_default(pixels)


def _finite_runs(points: np.ndarray) -> list[np.ndarray]:
    """The runs of consecutive rows of ``points`` without NaN."""
    finite = np.isfinite(points).all(axis=1)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], finite.astype(np.int8), [0]])))
    return [points[start:stop] for start, stop in zip(edges[::2], edges[1::2])]


def _dashed(points: np.ndarray, pattern: list[float]) -> list[np.ndarray]:
    """The "on" pieces of a polyline dashed with ``pattern`` (on, off lengths in pixels),
    each drawn straight from its start to its end (dashes are a few pixels long)."""
    along = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    period = sum(pattern)
    if period <= 0 or along[-1] <= 0:
        return [points]
    starts = np.arange(0.0, along[-1], period)
    stops = np.minimum(starts + pattern[0], along[-1])
    ends = [
        np.column_stack([np.interp(s, along, points[:, k]) for k in (0, 1)])
        for s in (starts, stops)
    ]
    return list(np.stack(ends, axis=1))


def nice_ticks(lo: float, hi: float, most: int = 9) -> np.ndarray:
    """Round tick positions in [lo, hi] (steps 1, 2, 2.5 or 5 times a power of ten, the
    smallest giving at most ``most`` ticks), as matplotlib's default locator places them."""
    if not hi > lo:
        return np.array([lo])
    raw = (hi - lo) / most
    power = 10.0 ** math.floor(math.log10(raw))
    for factor in (1.0, 2.0, 2.5, 5.0, 10.0):
        step = factor * power
        if step >= raw:
            break
    first = math.ceil(lo / step - 1e-9) * step
    ticks = np.arange(first, hi + step * 1e-9, step)
    return np.round(ticks / step) * step


def tick_labels(ticks: np.ndarray) -> list[str]:
    """Labels of evenly spaced ticks as matplotlib writes them: one number of decimals for
    all (the fewest that tell them apart, e.g. ``0.00 0.05``), minus sign U+2212."""
    decimals = 0
    while (
        decimals < 10
        and len(ticks)
        and np.abs(np.round(ticks, decimals) - ticks).max() > 1e-9 * max(1.0, np.abs(ticks).max())
    ):
        decimals += 1
    texts = [f"{0.0 if abs(t) < 1e-12 else t:.{decimals}f}" for t in ticks]
    return [text.replace("-", "\u2212") for text in texts]


class _Panel:
    """One histogram's axes: a log density over normalized curvature."""

    def __init__(self, canvas: _Canvas, box: tuple[float, ...]):
        self.canvas, self.box = canvas, box

    def x(self, values) -> np.ndarray:
        left, _, right, _ = self.box
        return left + (np.asarray(values, dtype=np.float64) - self.xlim[0]) / (
            self.xlim[1] - self.xlim[0]
        ) * (right - left)

    def y(self, values) -> np.ndarray:
        _, top, _, bottom = self.box
        with np.errstate(divide="ignore", invalid="ignore"):
            logs = np.log10(np.asarray(values, dtype=np.float64))
        low, high = np.log10(self.ylim[0]), np.log10(self.ylim[1])
        pixels = bottom - (np.where(np.isfinite(logs), logs, low - 1) - low) / (high - low) * (
            bottom - top
        )
        # far below or above the axes: just outside (clipped), so dashes are not wasted there
        return np.clip(pixels, top - 20, bottom + 20)

    def draw(self, histogram: Histogram, title: str, thresholds=()) -> None:
        """Density curve, robust peaks (triangles), valleys (dashed grey lines), segmentation
        thresholds (solid green lines) and the mixture (dotted)."""
        canvas, (left, top, right, bottom) = self.canvas, self.box
        density = histogram.density
        canvas.text(((left + right) / 2, top - canvas.points(6)), title, 10, anchor="md")
        canvas.text(((left + right) / 2, bottom + canvas.points(21)), _XLABEL, 10, anchor="ma")
        if not (density > 0).any():  # no vertex with a defined curvature: no log axis
            self.xlim = (0.0, 1.0)
            self._x_axis(np.linspace(0, 1, 6))
            canvas.text(
                ((left + right) / 2, (top + bottom) / 2),
                "no defined curvature",
                10,
                anchor="mm",
                fill=_MUTED,
            )
            self._frame()
            return
        self.xlim = visible_range(histogram)
        top_density = max(float(density.max(initial=0.0)), 1e-12)
        # Log scale: the dominant peak is tens of times higher than the features beside it.
        self.ylim = (top_density * 1e-4, top_density * 2.0)
        with self.canvas.clipped(self.box):
            legend = self._curves(histogram, thresholds)
        self._x_axis(nice_ticks(*self.xlim))
        self._y_axis()
        self._frame()
        self._legend(legend)

    def _curves(self, histogram: Histogram, thresholds) -> list[tuple]:
        """Draws the data clipped to the axes; returns the legend entries (label, style)."""
        canvas = self.canvas
        centers, density = histogram.centers, histogram.density
        legend = [("KDE density", ("line", _DENSITY, 1.2, None))]
        for x in histogram.valleys:
            self._vertical(x, _VALLEY, 0.7, (3.7, 1.6))
        if len(histogram.valleys):
            legend.append(("valleys", ("line", _VALLEY, 0.7, (3.7, 1.6))))
        for x in thresholds:
            self._vertical(x, _THRESHOLD, 1.0, None)
        if len(thresholds):
            legend.append(("thresholds", ("line", _THRESHOLD, 1.0, None)))
        curve = np.column_stack([self.x(centers), self.y(density)])
        canvas.line(curve, _DENSITY, 1.2)
        mixture = histogram.mixture
        if mixture is not None and len(mixture):
            mixed = np.column_stack([self.x(centers), self.y(mixture.density(centers))])
            canvas.line(mixed, _MIXTURE, 0.9, dashes=(1.0, 1.65))
            legend.append(
                (f"mixture ({len(mixture)} components)", ("line", _MIXTURE, 0.9, (1.0, 1.65)))
            )
        if len(histogram.peak_bins):
            for px, py in zip(self.x(histogram.peaks), self.y(density[histogram.peak_bins])):
                self._triangle(px, py)
            legend.insert(1, ("peaks", ("marker",)))
        return legend

    def _vertical(self, x: float, colour: str, width: float, dashes) -> None:
        _, top, _, bottom = self.box
        px = float(self.x(x))
        self.canvas.line([[px, top], [px, bottom]], colour, width, dashes)

    def _triangle(self, x: float, y: float) -> None:
        half = self.canvas.points(5 + 1) / 2  # marker size and its 1 pt edge
        self.canvas.polygon([(x - half, y - half), (x + half, y - half), (x, y + half)], _PEAK)

    def _frame(self) -> None:
        left, top, right, bottom = self.box
        self.canvas.draw.rectangle(
            [left, top, right, bottom],
            outline="black",
            width=max(round(self.canvas.points(0.8)), 1),
        )

    def _x_axis(self, ticks: np.ndarray) -> None:
        canvas, (left, _, right, bottom) = self.canvas, self.box
        length, width = canvas.points(3.5), max(round(canvas.points(0.8)), 1)
        for tick, text in zip(ticks, tick_labels(ticks)):
            px = float(self.x(tick))
            if left - 1 <= px <= right + 1:
                canvas.draw.line([(px, bottom), (px, bottom + length)], fill="black", width=width)
                canvas.text((px, bottom + length + canvas.points(3.5)), text, 10, anchor="ma")

    def _y_axis(self) -> None:
        """Decades only, labelled as numbers (``0.01``, ``10``), and the axis title."""
        canvas, (left, top, _, bottom) = self.canvas, self.box
        length, width = canvas.points(3.5), max(round(canvas.points(0.8)), 1)
        low, high = math.ceil(math.log10(self.ylim[0])), math.floor(math.log10(self.ylim[1]))
        widest = 0.0
        for power in range(low, high + 1):
            py = float(self.y(10.0**power))
            text = f"{10.0**power:g}"
            canvas.draw.line([(left - length, py), (left, py)], fill="black", width=width)
            canvas.text((left - length - canvas.points(3.5), py), text, 10, anchor="rm")
            widest = max(widest, canvas.text_width(text, 10))
        centre = left - length - canvas.points(3.5) - widest - canvas.points(10)
        canvas.vertical_text((centre, (top + bottom) / 2), "density (log)", 10)

    def _legend(self, entries: list[tuple]) -> None:
        """The legend box in the upper right corner, at legend font size 7 pt."""
        canvas, (_, top, right, _) = self.canvas, self.box
        size, pad = 7, canvas.points(7 * 0.4)
        line_height = canvas.points(7 * 1.5)
        sample = canvas.points(7 * 2.0)
        text_width = max(canvas.text_width(label, size) for label, _ in entries)
        width = pad * 2 + sample + canvas.points(7 * 0.8) + text_width
        height = pad * 2 + line_height * len(entries) - canvas.points(7 * 0.25)
        x1, y0 = right - canvas.points(7 * 0.5), top + canvas.points(7 * 0.5)
        x0, y1 = x1 - width, y0 + height
        canvas.draw.rounded_rectangle(
            [x0, y0, x1, y1],
            radius=canvas.points(2),
            fill="white",
            outline="#cccccc",
            width=max(round(canvas.points(0.8)), 1),
        )
        for row, (label, style) in enumerate(entries):
            cy = y0 + pad + line_height * (row + 0.5) - canvas.points(7 * 0.1)
            sx0, sx1 = x0 + pad, x0 + pad + sample
            if style[0] == "marker":
                self._triangle((sx0 + sx1) / 2, cy)
            else:
                _, colour, line_width, dashes = style
                canvas.line([[sx0, cy], [sx1, cy]], colour, line_width, dashes)
            canvas.text((sx1 + canvas.points(7 * 0.8), cy), label, size, anchor="lm")
