"""``report.html``: one self-contained page (plotly.js inline, no network) showing the report.

* an interactive 3D view of the mesh (plotly ``mesh3d``, per-face colours) coloured by region,
  by primitive type or by normalized mean curvature, switched with buttons; above
  :data:`~curvhist.report.display.MAX_DISPLAY_FACES` the drawn mesh is decimated by vertex
  clustering on a grid (:mod:`curvhist.report.display`), and the page says so - the analysis
  always used the full mesh;
* the curvature histograms (log density) with peaks, valleys, segmentation thresholds and the
  fitted Gaussian mixture;
* a region table sortable by any column (a few lines of plain JavaScript);
* the quality verdict, mesh statistics, repairs and stage timings.

Large arrays travel as base64 typed arrays (float32 / int32 / int8), decoded in the page, so
a 200K-face view costs about 5 MB on top of plotly.js (4.8 MB). The page itself is
``page_template.html`` beside this module: a :meth:`str.format` template (literal braces
doubled).
"""

from __future__ import annotations

import base64
import functools
import html
import json
import math
import os
from pathlib import Path

import numpy as np

from ..histogram import DEFAULT_BANDWIDTH
from ..io import atomic_path
from ..jsonsafe import json_safe
from ..plots import visible_range
from ..primitive_types import PRIMITIVE_TYPES
from .display import DisplayMesh
from .style import TYPE_COLOURS, hex_colours, label_colours
from .units import Rounding, unit_vector_text

TEMPLATE_PATH = Path(__file__).with_name("page_template.html")


@functools.cache
def plotly_js() -> str:
    """plotly.js, to be inlined in the page (read once a process: 4.8 MB)."""
    from plotly.offline import get_plotlyjs

    return get_plotlyjs()


def _typed(array: np.ndarray, dtype: str) -> dict:
    """A base64 typed array for the page: ``{"dtype": "f4"|"i4"|"i1", "bdata": ...}``."""
    data = np.ascontiguousarray(array, dtype={"f4": "<f4", "i4": "<i4", "i1": "i1"}[dtype])
    return {"dtype": dtype, "bdata": base64.b64encode(data.tobytes()).decode("ascii")}


def _curvature_limit(values: np.ndarray) -> float:
    finite = np.abs(values[np.isfinite(values)])
    if not len(finite):
        return 1.0
    return float(max(np.percentile(finite, 98), 0.02))


def _region_colours(regions: list[dict] | None) -> list[str]:
    if not regions:
        return []
    return hex_colours(label_colours(np.array([r["label"] for r in regions], dtype=np.int64)))


def _histogram_payload(name: str, histogram, summary: dict) -> dict:
    lo, hi = visible_range(histogram)
    density = histogram.density
    top = max(float(density.max(initial=0.0)), 1e-12)
    floor = top * 1e-4
    payload = {
        "name": name,
        "x": np.round(histogram.centers, 6).tolist(),
        "density": np.where(density > floor * 0.5, density, np.nan).round(8).tolist(),
        "peaks": histogram.peaks.tolist(),
        "peak_density": density[histogram.peak_bins].tolist(),
        "valleys": histogram.valleys.tolist(),
        "thresholds": summary.get("thresholds", []),
        "range": [lo, hi],
        "yrange": [float(np.log10(floor)), float(np.log10(top * 2.0))],
        "mixture": None,
    }
    mixture = histogram.mixture
    if mixture is not None and len(mixture):
        total = mixture.density(histogram.centers)
        payload["mixture"] = {
            "density": np.where(total > floor * 0.5, total, np.nan).round(8).tolist(),
            "label": ", ".join(
                f"{w:.2f}\u00d7N({m:+.3f}, {s:.3f})"
                for w, m, s in zip(mixture.weights, mixture.means, mixture.stds)
            ),
            "count": len(mixture),
        }
    return json_safe(payload)


def _mesh_payload(view: DisplayMesh, regions: list[dict] | None) -> dict:
    """The 3D view's data: geometry, the colour keys per drawn face and their palettes."""
    curvature = view.curvature
    return {
        "x": _typed(view.vertices[:, 0], "f4"),
        "y": _typed(view.vertices[:, 1], "f4"),
        "z": _typed(view.vertices[:, 2], "f4"),
        "i": _typed(view.faces[:, 0], "i4"),
        "j": _typed(view.faces[:, 1], "i4"),
        "k": _typed(view.faces[:, 2], "i4"),
        "curvature": _typed(np.nan_to_num(curvature, nan=0.0), "f4"),
        "curvature_limit": _curvature_limit(curvature),
        "region": None if view.region is None else _typed(view.region, "i4"),
        "region_colours": _region_colours(regions),
        "type": None if view.type_code is None else _typed(view.type_code, "i1"),
        "type_names": list(PRIMITIVE_TYPES),
        "type_colours": [TYPE_COLOURS[t] for t in PRIMITIVE_TYPES],
        "none_colour": TYPE_COLOURS[None],
    }


def _fmt(value, digits: int = 4) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, int):
        return f"{value:,}"
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    if isinstance(value, (list, tuple)):
        return "(" + ", ".join(_fmt(v, 3) for v in value) + ")"
    if isinstance(value, dict):
        return ", ".join(f"{k}={_fmt(v, digits)}" for k, v in value.items())
    return str(value)


def _sort_key(value) -> str:
    if isinstance(value, bool) or value is None:
        return ""
    if isinstance(value, (int, float)):
        return repr(float(value))
    return str(value)


class _Cells:
    """The text of a region row's cells, lengths in the report's unit rounded to the part's
    resolution (:class:`~curvhist.report.units.Rounding`)."""

    def __init__(self, unit: str, rounding: Rounding, total_area: float = 1.0):
        self.unit, self.round = unit, rounding
        self.area_round = Rounding(total_area)  # areas to the same share of the whole

    def size(self, row: dict) -> tuple[float | None, str]:
        """Diameter of cylinders and spheres, half-angle of cones, radii of tori."""
        kind, params = row.get("type"), row.get("params") or {}
        u = self.unit
        if kind in ("cylinder", "sphere") and params.get("radius") is not None:
            diameter = 2.0 * params["radius"]
            return diameter, f"\u2300 {self.round.text(diameter)} {u}"
        if kind == "cone" and params.get("half_angle") is not None:
            degrees = math.degrees(params["half_angle"])
            return degrees, f"half-angle {degrees:.2f}\u00b0"
        if kind == "torus" and params.get("major_radius") is not None:
            major, minor = params["major_radius"], params.get("minor_radius")
            tube = "" if minor is None else f", tube \u2300 {self.round.text(2 * minor)} {u}"
            return major, f"R {self.round.text(major)} {u}{tube}"
        return None, ""

    def direction(self, row: dict) -> str:
        params = row.get("params") or {}
        for key in ("normal", "axis"):
            if params.get(key) is not None:
                return f"{key} {unit_vector_text(params[key])}"
        return ""

    def position(self, row: dict) -> str:
        params = row.get("params") or {}
        if row.get("type") == "plane" and params.get("offset") is not None:
            return f"offset {self.round.text(params['offset'])} {self.unit}"
        for key, name in (("center", "centre"), ("apex", "apex"), ("point", "through")):
            if params.get(key) is not None:
                return f"{name} {self.round.point(params[key])}"
        return ""

    def length(self, value) -> str:
        return "" if value is None else f"{small_length(self.round, value)} {self.unit}"


def _percent(value) -> str:
    return "" if value is None else f"{100.0 * value:.1f}"


def _columns(cells: _Cells) -> tuple:
    """The main table: (heading, sort value of a row, text of a row). Column 2 is faces."""
    u = cells.unit
    return (
        ("label", lambda r: r["label"], lambda r: str(r["label"])),
        ("type", lambda r: r.get("type"), lambda r: r.get("type") or ""),
        ("faces", lambda r: r.get("faces"), lambda r: _fmt(r.get("faces"))),
        (f"area ({u}\u00b2)", lambda r: r.get("area"), lambda r: _area(cells, r.get("area"))),
        ("area %", lambda r: r.get("area_share"), lambda r: _percent(r.get("area_share"))),
        ("size", lambda r: cells.size(r)[0], lambda r: cells.size(r)[1]),
        ("direction", lambda r: None, cells.direction),
        ("position", lambda r: None, cells.position),
        (
            f"noise \u03c3 ({u})",
            lambda r: r.get("noise_sigma"),
            lambda r: _len(cells, r, "noise_sigma"),
        ),
        (f"rms ({u})", lambda r: r.get("rms"), lambda r: _len(cells, r, "rms")),
        ("inliers %", lambda r: r.get("inlier_share"), lambda r: _percent(r.get("inlier_share"))),
        (
            "Q",
            lambda r: r.get("quality_coefficient"),
            lambda r: _fmt(r.get("quality_coefficient"), 3),
        ),
    )


def _len(cells: _Cells, row: dict, key: str) -> str:
    value = row.get(key)
    return "" if value is None else small_length(cells.round, value)


def small_length(rounding: Rounding, value: float) -> str:
    """A deviation (noise, rms): rounded like every length, but one below the part's resolution
    says so (``< 0.001``) instead of showing a bare zero."""
    text = rounding.text(value)
    if 0 < abs(value) and rounding.length(value) == 0:
        return f"< {rounding.text(rounding.step_shown)}"
    return text


def _area(cells: _Cells, value) -> str:
    return "" if value is None else cells.area_round.text(value)


def _region_rows(regions: list[dict], cells: _Cells) -> str:
    rows, columns = [], _columns(cells)
    for row, colour in zip(regions, _region_colours(regions)):
        out = []
        for index, (_, sort_value, text) in enumerate(columns):
            shown = html.escape(text(row))
            if index == 0:
                shown = f'<span class="chip" style="background:{colour}"></span>{shown}'
            out.append(f'<td data-v="{html.escape(_sort_key(sort_value(row)))}">{shown}</td>')
        rows.append(
            f'<tr data-label="{row["label"]}" data-position="{len(rows)}">{"".join(out)}</tr>'
        )
    return "\n".join(rows)


def _details_rows(regions: list[dict], cells: _Cells) -> str:
    """The internals per region: tolerances, curvature spreads, the type's reason."""
    lines = []
    for row in regions:
        spread = ", ".join(
            f"{name} {_fmt(row.get(key), 3)}"
            for name, key in (("min", "sigma_min"), ("max", "sigma_max"), ("mean", "sigma_mean"))
            if row.get(key) is not None
        )
        cells_ = (
            str(row["label"]),
            _fmt(row.get("mean_curvature"), 3),
            spread,
            _fmt(row.get("tolerances")),
            str(row.get("type_reason") or row.get("reason") or ""),
        )
        lines.append("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in cells_) + "</tr>")
    return "\n".join(lines)


def _glossary(bandwidth: float) -> str:
    return _GLOSSARY.format(good=f"{2 * bandwidth:g}", middle=f"{3 * bandwidth:g}")


def _region_section(
    regions: list[dict] | None, seg: dict | None, cells: _Cells, bandwidth: float
) -> str:
    if regions is None:
        return (
            "<p class=note>No segmentation in this run: no regions to list. The 3D view can "
            "only be coloured by curvature.</p>"
        )
    head = "".join(
        f'<th data-col="{i}" title="click to sort">{html.escape(name)}</th>'
        for i, (name, _, _) in enumerate(_columns(cells))
    )
    driver = seg.get("curvature")
    on = f", thresholds on {html.escape(str(driver))}" if driver else ""
    details_head = "".join(
        f"<th>{name}</th>"
        for name in (
            "label",
            "mean H (norm.)",
            "curvature spread \u03c3 (norm.)",
            "tolerances",
            "type decided by",
        )
    )
    return (
        f"<p class=note>{len(regions)} regions ({html.escape(str(seg.get('source')))}{on}"
        f"); click a column to sort, a row to show that region alone in the 3D view "
        f"(click it again to go back).</p>"
        f"<ul class=note id=glossary>{_glossary(bandwidth)}</ul>"
        f'<table id="regions" class="sortable"><thead><tr>{head}</tr></thead>'
        f"<tbody>{_region_rows(regions, cells)}</tbody></table>"
        f'<details id="region-details"><summary>details: tolerances, curvature spreads, '
        f"how each type was chosen</summary><table><thead><tr>{details_head}</tr></thead>"
        f"<tbody>{_details_rows(regions, cells)}</tbody></table></details>"
    )


_GLOSSARY = (
    "<li><b>noise \u03c3</b>: how far the vertices scatter about the fitted surface "
    "(standard deviation along the normal, in the report's unit).</li>"
    "<li><b>Q</b>: the region's quality coefficient (paper eq. 11), the spread of its "
    "normalized mean curvature; lower is better, below 2h = {good} good, below 3h = {middle} "
    "middle (h: the histograms' kernel width).</li>"
    "<li><b>size</b>: diameter \u2300 of cylinders and spheres, half-angle of cones, "
    "radii of tori; <b>direction</b>: plane normal or axis, a unit vector.</li>"
)


def _quality_block(quality: dict | None, unit: str, rounding: Rounding) -> str:
    if quality is None:
        return (
            '<div class="verdict none" id="verdict" data-verdict="">Quality: not measured in '
            "this run (the quality stage did not run).</div>"
        )
    verdict = quality.get("verdict")
    name = html.escape(str(verdict)) if verdict is not None else "unknown"
    surface = quality.get("surface") or {}
    kind = surface.get("kind")
    shown = "tessellation" if kind == "tessellation" else name
    sigma = quality.get("noise_sigma")
    noise = (
        f"noise \u03c3 {small_length(rounding, sigma)} {unit}"
        f" = {_fmt(quality.get('noise_sigma_over_mean_edge'), 2)} \u00d7 mean edge"
        if sigma is not None
        else "noise \u03c3 not measured (no fitted region)"
    )
    spread = quality.get("regions") or {}
    spread_value = spread.get("weighted_sigma_mean")
    h = quality.get("bandwidth")
    spread_text = (
        f"curvature spread {_fmt(spread_value, 3)} = {_fmt(spread_value / h, 2)} h"
        if spread_value is not None and h
        else ""
    )
    headline = {
        "tessellation": "exact tessellation (no scan noise)",
        "good": "good",
        "middle": "middle",
        "bad": "bad",
    }.get(shown, shown)
    explanation = html.escape(surface.get("explanation") or "")
    facts = "; ".join(t for t in (noise, spread_text) if t)
    return (
        f'<div class="verdict {shown}" id="verdict" data-verdict="{name}" '
        f'data-surface="{html.escape(str(kind))}">'
        f"Quality: <b>{html.escape(headline)}</b> <span class=detail>\u2014 {html.escape(facts)}"
        f"</span><br><span class=detail>{explanation}</span></div>"
        f"<p class=note>The <b>verdict</b> rates the curvature spread inside the regions (paper "
        f"eq. 10): good below 2 kernel widths h, middle below 3, bad above. Spread from noise "
        f"makes a scan hard to measure; spread from the facets of an exact tessellation does "
        f"not.</p>"
    )


def _key_values(pairs) -> str:
    return "\n".join(
        f"<tr><th>{html.escape(str(k))}</th><td>{html.escape(_fmt(v))}</td></tr>" for k, v in pairs
    )


def _view_note(display: dict, faces: int) -> str:
    if display["decimated"]:
        return (
            f"Display decimated: {display['faces_drawn']:,} of {faces:,} faces drawn "
            f"(vertex clustering on a grid of {display['cell_size']:.3g} mesh units, limit "
            f"{display['max_faces']:,}); the analysis used every face."
        )
    return f"All {faces:,} faces drawn."


def _type_legend(regions: list[dict] | None) -> str:
    type_counts = {}
    for row in regions or []:
        kind = row.get("type") or "none"
        type_counts[kind] = type_counts.get(kind, 0) + 1
    return " ".join(
        f'<span class="chip" style="background:{TYPE_COLOURS.get(t, TYPE_COLOURS["other"])}">'
        f"</span>{html.escape(t)} {n}"
        for t, n in sorted(type_counts.items())
        if t != "none"
    )


def _words(key: str) -> str:
    """A JSON key as words for the page (``welded_vertices`` -> ``welded vertices``)."""
    return str(key).replace("_", " ")


def _bandwidth(report: dict) -> float:
    quality = report.get("quality") or {}
    return quality.get("bandwidth") or DEFAULT_BANDWIDTH


def _rounding(report: dict) -> Rounding:
    lo, hi = np.asarray(report["mesh"]["bbox"], dtype=float)
    return Rounding(float(np.linalg.norm(hi - lo)))


def _mesh_stats(report: dict, unit: str, rounding: Rounding) -> str:
    mesh, repairs = report["mesh"], report["mesh"]["repairs"]
    lo, hi = mesh["bbox"]
    size = [b - a for a, b in zip(lo, hi)]
    return _key_values(
        [
            ("file", mesh.get("source")),
            ("vertices", mesh["vertices"]),
            ("faces", mesh["faces"]),
            ("size (x, y, z)", f"{rounding.point(size)} {unit}"),
            ("bounding box from", f"{rounding.point(lo)} {unit}"),
            ("bounding box to", f"{rounding.point(hi)} {unit}"),
            ("mean edge length", f"{rounding.text(mesh['mean_edge_length'])} {unit}"),
            ("area", f"{_area(_Cells(unit, rounding, mesh['area']), mesh['area'])} {unit}\u00b2"),
            ("components", repairs.get("components")),
            ("boundary edges", repairs.get("boundary_edges")),
            ("non-manifold edges", repairs.get("non_manifold_edges")),
            ("curvature", f"{report['curvature']['rings']}-ring Beniere estimator"),
            ("undefined curvature", report["curvature"]["undefined_vertices"]),
        ]
    )


def render_html(report: dict, result, view: DisplayMesh) -> str:
    """The page as one string (plotly.js included); ``result`` gives the histograms."""
    mesh = report["mesh"]
    regions = report.get("regions")
    histograms = [
        _histogram_payload(name, h, report["histograms"][name])
        for name, h in result.histograms.items()
    ]
    data = json.dumps(
        {"mesh": _mesh_payload(view, regions), "histograms": histograms}, separators=(",", ":")
    )
    units = report.get("units") or {"length": "mm", "note": "lengths in mm (assumed)"}
    unit, rounding = units["length"], _rounding(report)
    return TEMPLATE_PATH.read_text(encoding="utf-8").format(
        title=html.escape(Path(mesh.get("source") or "mesh").name),
        plotly=plotly_js(),
        data=data.replace("</", "<\\/"),
        verdict=_quality_block(report.get("quality"), unit, rounding),
        units=html.escape(units["note"]),
        view_note=html.escape(_view_note(report.get("display") or view.info, mesh["faces"])),
        legend=_type_legend(regions),
        stats=_mesh_stats(report, unit, rounding),
        repairs=_key_values((_words(k), v) for k, v in mesh["repairs"].items()),
        timings=_key_values((_words(k), f"{v:.3f} s") for k, v in report["timings"].items()),
        regions=_region_section(
            regions,
            report.get("segmentation"),
            _Cells(unit, rounding, mesh["area"]),
            _bandwidth(report),
        ),
        version=html.escape(
            f"curvhist {report['curvhist_version']}, report schema {report['schema_version']}"
        ),
        summary=html.escape(
            f"{mesh['vertices']:,} vertices, {mesh['faces']:,} faces"
            + (f", {len(regions)} regions" if regions is not None else "")
        ),
    )


def write_html(path: str | os.PathLike, report: dict, result, view: DisplayMesh) -> None:
    page = render_html(report, result, view)
    with atomic_path(path) as temporary:
        temporary.write_text(page, encoding="utf-8")
