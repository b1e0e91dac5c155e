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
import html
import json
import os
from pathlib import Path

import numpy as np

from ..io import atomic_path
from ..jsonsafe import json_safe
from ..plots import visible_range
from ..primitive_types import PRIMITIVE_TYPES
from .display import DisplayMesh
from .style import TYPE_COLOURS, hex_colours, label_colours

TEMPLATE_PATH = Path(__file__).with_name("page_template.html")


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


_COLUMNS = (
    ("label", "label"),
    ("type", "type"),
    ("faces", "faces"),
    ("area", "area"),
    ("area_share", "area %"),
    ("mean_curvature", "mean H (norm.)"),
    ("rms", "rms"),
    ("inlier_share", "inliers %"),
    ("noise_sigma", "noise \u03c3"),
    ("quality_coefficient", "Q"),
    ("params", "parameters"),
    ("tolerances", "tolerances"),
)


def _region_rows(regions: list[dict]) -> str:
    rows = []
    for row, colour in zip(regions, _region_colours(regions)):
        cells = []
        for key, _ in _COLUMNS:
            value = row.get(key)
            shown = value
            if key in ("area_share", "inlier_share") and isinstance(value, float):
                shown = 100.0 * value
            text = html.escape(_fmt(shown))
            if key == "label":
                text = f'<span class="chip" style="background:{colour}"></span>{text}'
            cells.append(f'<td data-v="{html.escape(_sort_key(value))}">{text}</td>')
        rows.append(
            f'<tr data-label="{row["label"]}" data-position="{len(rows)}">{"".join(cells)}</tr>'
        )
    return "\n".join(rows)


def _region_section(regions: list[dict] | None, seg: dict | None) -> str:
    if regions is None:
        return (
            "<p class=note>No segmentation in this run: no regions to list. The 3D view can "
            "only be coloured by curvature.</p>"
        )
    head = "".join(
        f'<th data-col="{i}" title="click to sort">{html.escape(name)}</th>'
        for i, (_, name) in enumerate(_COLUMNS)
    )
    driver = seg.get("curvature")
    on = f", thresholds on {html.escape(str(driver))}" if driver else ""
    return (
        f"<p class=note>{len(regions)} regions ({html.escape(str(seg.get('source')))}{on}"
        f"); click a column to sort, a row to show that region alone in the 3D view "
        f"(click it again to go back).</p>"
        f'<table id="regions" class="sortable"><thead><tr>{head}</tr></thead>'
        f"<tbody>{_region_rows(regions)}</tbody></table>"
    )


def _quality_block(quality: dict | None) -> str:
    if quality is None:
        return (
            '<div class="verdict none" id="verdict" data-verdict="">Quality: not measured in '
            "this run (the quality stage did not run).</div>"
        )
    verdict = quality.get("verdict")
    details = ", ".join(
        f"{html.escape(str(k))} {html.escape(_fmt(v))}"
        for k, v in quality.items()
        if k != "verdict" and isinstance(v, (int, float)) and not isinstance(v, bool)
    )
    name = html.escape(str(verdict)) if verdict is not None else "unknown"
    return (
        f'<div class="verdict {name}" id="verdict" data-verdict="{name}">'
        f"Quality: <b>{name}</b>"
        f"{f' <span class=detail>({details})</span>' if details else ''}</div>"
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


def _mesh_stats(report: dict) -> str:
    mesh, repairs = report["mesh"], report["mesh"]["repairs"]
    return _key_values(
        [
            ("file", mesh.get("source")),
            ("vertices", mesh["vertices"]),
            ("faces", mesh["faces"]),
            ("mean edge length", mesh["mean_edge_length"]),
            ("area", mesh["area"]),
            ("bbox min", mesh["bbox"][0]),
            ("bbox max", mesh["bbox"][1]),
            ("components", repairs.get("components")),
            ("boundary edges", repairs.get("boundary_edges")),
            ("non-manifold edges", repairs.get("non_manifold_edges")),
            ("curvature", f"{report['curvature']['rings']}-ring Beniere estimator"),
            ("undefined curvature", report["curvature"]["undefined_vertices"]),
        ]
    )


def render_html(report: dict, result, view: DisplayMesh) -> str:
    """The page as one string (plotly.js included); ``result`` gives the histograms."""
    from plotly.offline import get_plotlyjs

    mesh = report["mesh"]
    regions = report.get("regions")
    histograms = [
        _histogram_payload(name, h, report["histograms"][name])
        for name, h in result.histograms.items()
    ]
    data = json.dumps(
        {"mesh": _mesh_payload(view, regions), "histograms": histograms}, separators=(",", ":")
    )
    return TEMPLATE_PATH.read_text(encoding="utf-8").format(
        title=html.escape(Path(mesh.get("source") or "mesh").name),
        plotly=get_plotlyjs(),
        data=data.replace("</", "<\\/"),
        verdict=_quality_block(report.get("quality")),
        view_note=html.escape(_view_note(report.get("display") or view.info, mesh["faces"])),
        legend=_type_legend(regions),
        stats=_mesh_stats(report),
        repairs=_key_values((k, v) for k, v in mesh["repairs"].items()),
        timings=_key_values((k, f"{v:.3f} s") for k, v in report["timings"].items()),
        regions=_region_section(regions, report.get("segmentation")),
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
