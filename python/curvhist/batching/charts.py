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


def chart_svg(values, title: str, *, out_of_tolerance=(), specification=()) -> str | None:
    """An individuals chart of ``values`` as an SVG string (None with fewer than two finite
    values): the values in order, the mean, the 3-sigma limits, out-of-control points red;
    ``out_of_tolerance``: indices of points marked with an orange cross (the part failed that
    feature); ``specification``: tolerance limits drawn as dotted green lines."""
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
    for bound in specification:
        axes.axhline(bound, color="#2ca02c", linestyle=":", linewidth=1.2)
    out = limits["out_of_control"]
    axes.plot(out, [values[i] for i in out], "o", color="#d62728", markersize=6)
    failed = [i for i in out_of_tolerance if _finite(values[i])]
    axes.plot(failed, [values[i] for i in failed], "x", color="#ff7f0e", markersize=9, mew=2)
    tolerance_text = f", {len(failed)} out of tolerance" if specification else ""
    axes.set_title(
        f"{title}: mean {limits['mean']:.4g}, 3-sigma limits "
        f"[{limits['lcl']:.4g}, {limits['ucl']:.4g}], {len(out)} out of control{tolerance_text}",
        fontsize=9,
    )
    axes.set_xlabel("part (scan order)", fontsize=8)
    axes.tick_params(labelsize=7)
    figure.tight_layout()
    buffer = io.StringIO()
    figure.savefig(buffer, format="svg")
    text = buffer.getvalue()
    return text[text.index("<svg") :]


# ---- key features of an inspection batch ------------------------------------------------------

#: At most this many feature charts in summary.html (the rest are in features.parquet).
MAX_FEATURE_CHARTS = 12


def key_features(rows: list[dict], named=()) -> list[str]:
    """The features to chart: those found in at least half of the inspected parts, the ones
    the tolerance file names first (``named``), then the most often out of tolerance, then
    the closest to their tolerance (largest |deviation| / tolerance); at most
    :data:`MAX_FEATURE_CHARTS`."""
    inspected = [row["features"] for row in rows if row.get("features") is not None]
    present: dict[str, int] = {}
    failures: dict[str, int] = {}
    worst: dict[str, float] = {}
    for points in inspected:
        for point in points:
            fid = point["id"]
            present[fid] = present.get(fid, 0) + 1
            failures[fid] = failures.get(fid, 0) + bool(point["out_of_tolerance"])
            worst[fid] = max(worst.get(fid, 0.0), _tolerance_use(point))
    common = [fid for fid, count in present.items() if 2 * count >= len(inspected)]
    common.sort(key=lambda fid: (fid not in named, -failures[fid], -worst[fid], fid))
    return common[:MAX_FEATURE_CHARTS]


def _tolerance_use(point: dict) -> float:
    deviation, tolerance = point.get("deviation"), point.get("tolerance")
    if not (_finite(deviation) and _finite(tolerance)) or tolerance <= 0:
        return 0.0
    return abs(deviation) / tolerance


def feature_series(rows: list[dict], fid: str) -> dict:
    """One feature across the parts in scan order: measured values (None where the part has
    no such feature), the indices out of tolerance, the tolerance limits and the unit."""
    values, failed, point_of = [], [], {}
    for index, row in enumerate(rows):
        point = next((p for p in row.get("features") or () if p["id"] == fid), None)
        values.append(None if point is None else point["measured"])
        if point is not None:
            point_of = point
            if point["out_of_tolerance"]:
                failed.append(index)
    return {
        "values": values,
        "out_of_tolerance": failed,
        "specification": specification_limits(point_of),
        "unit": point_of.get("unit") or "",
    }


def specification_limits(point: dict) -> tuple[float, ...]:
    """The tolerance limits of a feature: nominal +- tolerance for a size; the zone width for
    form and orientation, which inspect judges against a nominal of zero (no size is zero)."""
    nominal, tolerance = point.get("nominal"), point.get("tolerance")
    if not (_finite(nominal) and _finite(tolerance)):
        return ()
    if nominal == 0:
        return (tolerance,)
    return (nominal - tolerance, nominal + tolerance)
