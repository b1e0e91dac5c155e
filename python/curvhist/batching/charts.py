"""Shewhart individuals charts (the "X" of an X-mR chart) of one quantity across the parts of a
batch, in scan order.

The centre line is the mean of the values; the process sigma is estimated from the average
moving range between consecutive parts, sigma = mean(|x_i - x_(i-1)|) / d2 with d2 = 1.128
(the moving range of two values), which follows the short-term spread and is not inflated by a
drift the way the overall standard deviation is. Limits: mean +- 3 sigma; a point outside them
is out of control.
"""

from __future__ import annotations

import io
import math

#: Bias-correction constant d2 for moving ranges of two consecutive values.
D2_PAIRS = 1.128


def individuals_limits(values) -> dict | None:
    """Centre, sigma, lower and upper control limits of the finite ``values``, and the
    indices (into ``values``) out of control; None with fewer than two finite values."""
    points = [(i, float(v)) for i, v in enumerate(values) if _finite(v)]
    if len(points) < 2:
        return None
    numbers = [v for _, v in points]
    mean = sum(numbers) / len(numbers)
    ranges = [abs(b - a) for a, b in zip(numbers, numbers[1:])]
    sigma = sum(ranges) / len(ranges) / D2_PAIRS
    lower, upper = mean - 3 * sigma, mean + 3 * sigma
    out = [i for i, v in points if v < lower or v > upper]
    return {"mean": mean, "sigma": sigma, "lcl": lower, "ucl": upper, "out_of_control": out}


def _finite(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def chart_svg(values, title: str, labels=None) -> str | None:
    """An individuals chart of ``values`` as an SVG string (None with fewer than two finite
    values): the values in order, the mean, the 3-sigma limits, out-of-control points red."""
    from ..plots import new_figure

    limits = individuals_limits(values)
    if limits is None:
        return None
    figure = new_figure(7.5, 2.6)
    axes = figure.subplots()
    xs = [i for i, v in enumerate(values) if _finite(v)]
    axes.plot(xs, [values[i] for i in xs], "o-", color="#1f77b4", markersize=3, linewidth=1)
    for level, style in (("mean", "-"), ("lcl", "--"), ("ucl", "--")):
        axes.axhline(limits[level], color="#555555", linestyle=style, linewidth=0.8)
    out = limits["out_of_control"]
    axes.plot(out, [values[i] for i in out], "o", color="#d62728", markersize=6)
    axes.set_title(
        f"{title}: mean {limits['mean']:.4g}, 3-sigma limits "
        f"[{limits['lcl']:.4g}, {limits['ucl']:.4g}], {len(out)} out of control",
        fontsize=9,
    )
    axes.set_xlabel("part (scan order)", fontsize=8)
    axes.tick_params(labelsize=7)
    figure.tight_layout()
    buffer = io.StringIO()
    figure.savefig(buffer, format="svg")
    text = buffer.getvalue()
    return text[text.index("<svg") :]
