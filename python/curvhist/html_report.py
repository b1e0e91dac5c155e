"""``report.html``: one self-contained page (plotly.js inline, no network) showing the report.

* an interactive 3D view of the mesh (plotly ``mesh3d``, per-face colours) coloured by region,
  by primitive type or by normalized mean curvature, switched with buttons; above
  :data:`MAX_DISPLAY_FACES` the drawn mesh is decimated by vertex clustering on a grid
  (:func:`decimate`), and the page says so - the analysis always used the full mesh;
* the curvature histograms (log density) with peaks, valleys, segmentation thresholds and the
  fitted Gaussian mixture;
* a region table sortable by any column (a few lines of plain JavaScript);
* the quality verdict, mesh statistics, repairs and stage timings.

Large arrays travel as base64 typed arrays (float32 / int32 / int8), decoded in the page, so
a 200K-face view costs about 5 MB on top of plotly.js (4.8 MB).
"""

from __future__ import annotations

import base64
import html
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .io import atomic_path
from .plots import _visible_range
from .report import PRIMITIVE_TYPES, TYPE_COLORS, face_mean_curvature, label_colors, plain

#: Faces drawn at most in the 3D view; bigger meshes are decimated for display only.
MAX_DISPLAY_FACES = 200_000


# ---- display decimation ---------------------------------------------------------------------


def decimate(
    vertices: np.ndarray, faces: np.ndarray, max_faces: int, *, area: float | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float | None]:
    """Vertex clustering on a uniform grid, down to at most ``max_faces`` faces.

    Vertices in one grid cell merge into their mean; faces whose corners fall in fewer than
    three cells disappear (the few faces that collapse onto the same three cells are all
    kept: under 1% measured, harmless to draw). The cell size comes from the surface area
    (a cell of side s leaves about 2.5 area / s^2 faces on a scan) and grows until the result
    fits. Winding is kept, so normals still point outward.

    Returns ``(vertices (n, 3) float32, faces (m, 3) int32, face_index (m,) int64, cell)``:
    ``face_index[i]`` is the input face that drawn face ``i`` comes from, ``cell`` the grid
    size (None when nothing was decimated). Time: about 0.1 s for 1M faces (a dense cell table
    when the grid has at most 2^26 cells, else a sort of the vertices' cell keys).
    """
    vertices = np.asarray(vertices)
    faces = np.asarray(faces)
    if len(faces) <= max_faces:
        return (
            vertices.astype(np.float32),
            faces.astype(np.int32),
            np.arange(len(faces), dtype=np.int64),
            None,
        )
    if max_faces < 1:
        raise ValueError(f"max_faces must be positive, got {max_faces}")
    lo = vertices.min(axis=0)
    span = np.maximum(vertices.max(axis=0) - lo, 0.0)
    if area is None or not area > 0:
        corners = vertices[faces]
        area = (
            0.5
            * np.linalg.norm(
                np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1
            ).sum()
        )
    cell = float(np.sqrt(2.5 * area / (0.9 * max_faces)))
    if not cell > 0:  # zero-area mesh: one cell per bounding box size
        cell = float(span.max()) or 1.0
    for _ in range(12):
        dims = np.floor(span / cell).astype(np.int64) + 1
        grid = np.minimum(np.floor((vertices - lo) / cell).astype(np.int64), dims - 1)
        key = (grid[:, 0] * dims[1] + grid[:, 1]) * dims[2] + grid[:, 2]
        if int(np.prod(dims)) <= 1 << 26:
            occupied = np.zeros(int(np.prod(dims)), dtype=bool)
            occupied[key] = True
            number = np.cumsum(occupied, dtype=np.int32) - 1
            cluster = number[key]
            cell_count = int(number[-1]) + 1
        else:
            _, cluster = np.unique(key, return_inverse=True)
            cluster = cluster.reshape(-1)
            cell_count = int(cluster.max()) + 1
        corner = cluster[faces]
        a, b, c = corner[:, 0], corner[:, 1], corner[:, 2]
        alive = np.flatnonzero((a != b) & (b != c) & (a != c))
        if len(alive) <= max_faces:
            break
        cell *= float(np.sqrt(len(alive) / max_faces)) * 1.03
    kept = corner[alive]
    used = np.zeros(cell_count, dtype=bool)
    used[kept] = True
    compact = np.cumsum(used, dtype=np.int32) - 1
    count = np.bincount(cluster, minlength=cell_count).astype(np.float64)
    centre = (
        np.stack(
            [
                np.bincount(cluster, weights=vertices[:, axis], minlength=cell_count)
                for axis in range(3)
            ],
            axis=1,
        )
        / np.maximum(count, 1.0)[:, None]
    )
    return (
        centre[used].astype(np.float32),
        compact[kept].astype(np.int32),
        alive.astype(np.int64),
        cell,
    )


@dataclass
class DisplayMesh:
    """What the 3D view draws: the (decimated) mesh and a colour key per drawn face."""

    vertices: np.ndarray  # (n, 3) float32
    faces: np.ndarray  # (m, 3) int32
    face_index: np.ndarray  # (m,) int64, source face
    region: np.ndarray | None  # (m,) int32, index into the report's regions, -1 = none
    type_code: np.ndarray | None  # (m,) int8, index into PRIMITIVE_TYPES, -1 = none
    curvature: np.ndarray  # (m,) float32, normalized mean curvature of the source face
    info: dict


def decimate_for_display(analysis, regions: list[dict] | None, max_faces: int) -> DisplayMesh:
    """The 3D view's mesh: :func:`decimate` of the analysed mesh and per drawn face its
    region, primitive type and normalized mean curvature (taken from the source face)."""
    from .report import _field, type_codes

    mesh = analysis.mesh
    area = float(analysis.mesh.face_areas().sum())
    vertices, faces, face_index, cell = decimate(mesh.vertices, mesh.faces, max_faces, area=area)
    region = type_code = None
    if regions is not None and analysis.segmentation is not None:
        labels = np.asarray(_field(analysis.segmentation, "labels"))[face_index]
        size = int(max(labels.max(initial=-1), max((r["label"] for r in regions), default=-1)))
        index = np.full(size + 2, -1, np.int32)
        for position, row in enumerate(regions):
            index[row["label"]] = position
        region = index[np.where(labels >= 0, labels, size + 1)]
        if any(row.get("type") is not None for row in regions):
            type_code = type_codes(regions, labels)
    curvature = face_mean_curvature(analysis, face_index).astype(np.float32)
    info = {
        "max_faces": int(max_faces),
        "faces_drawn": int(len(faces)),
        "vertices_drawn": int(len(vertices)),
        "decimated": cell is not None,
        "method": "vertex clustering" if cell is not None else "none",
        "cell_size": cell,
    }
    return DisplayMesh(vertices, faces, face_index, region, type_code, curvature, info)


# ---- page -----------------------------------------------------------------------------------


def _typed(array: np.ndarray, dtype: str) -> dict:
    """A base64 typed array for the page: ``{"dtype": "f4"|"i4"|"i1", "bdata": ...}``."""
    data = np.ascontiguousarray(array, dtype={"f4": "<f4", "i4": "<i4", "i1": "i1"}[dtype])
    return {"dtype": dtype, "bdata": base64.b64encode(data.tobytes()).decode("ascii")}


def _hex(rgb: np.ndarray) -> list[str]:
    return [f"#{r:02x}{g:02x}{b:02x}" for r, g, b in np.asarray(rgb, dtype=int)]


def _curvature_limit(values: np.ndarray) -> float:
    finite = np.abs(values[np.isfinite(values)])
    if not len(finite):
        return 1.0
    return float(max(np.percentile(finite, 98), 0.02))


def _histogram_payload(name: str, histogram, summary: dict) -> dict:
    lo, hi = _visible_range(histogram)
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
    return plain(payload)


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
    colours = _hex(label_colors(np.array([r["label"] for r in regions], dtype=np.int64)))
    rows = []
    for row, colour in zip(regions, colours):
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


def render_html(report: dict, analysis, view: DisplayMesh) -> str:
    """The page as one string (plotly.js included)."""
    from plotly.offline import get_plotlyjs

    mesh = report["mesh"]
    regions = report.get("regions")
    title = Path(mesh.get("source") or "mesh").name
    region_colours = (
        _hex(label_colors(np.array([r["label"] for r in regions], dtype=np.int64)))
        if regions
        else []
    )
    curvature = view.curvature
    payload = {
        "x": _typed(view.vertices[:, 0], "f4"),
        "y": _typed(view.vertices[:, 1], "f4"),
        "z": _typed(view.vertices[:, 2], "f4"),
        "i": _typed(view.faces[:, 0], "i4"),
        "j": _typed(view.faces[:, 1], "i4"),
        "k": _typed(view.faces[:, 2], "i4"),
        "curvature": _typed(np.nan_to_num(curvature, nan=0.0), "f4"),
        "curvature_limit": _curvature_limit(curvature),
        "region": None if view.region is None else _typed(view.region, "i4"),
        "region_colours": region_colours,
        "type": None if view.type_code is None else _typed(view.type_code, "i1"),
        "type_names": list(PRIMITIVE_TYPES),
        "type_colours": [TYPE_COLORS[t] for t in PRIMITIVE_TYPES],
        "none_colour": TYPE_COLORS[None],
    }
    histograms = [
        _histogram_payload(name, h, report["histograms"][name])
        for name, h in analysis.histograms.items()
    ]
    display = report.get("display") or view.info
    if display["decimated"]:
        view_note = (
            f"Display decimated: {display['faces_drawn']:,} of {mesh['faces']:,} faces drawn "
            f"(vertex clustering on a grid of {display['cell_size']:.3g} mesh units, limit "
            f"{display['max_faces']:,}); the analysis used every face."
        )
    else:
        view_note = f"All {mesh['faces']:,} faces drawn."
    type_counts = {}
    for row in regions or []:
        kind = row.get("type") or "none"
        type_counts[kind] = type_counts.get(kind, 0) + 1
    legend = " ".join(
        f'<span class="chip" style="background:{TYPE_COLORS.get(t, TYPE_COLORS["other"])}">'
        f"</span>{html.escape(t)} {n}"
        for t, n in sorted(type_counts.items())
        if t != "none"
    )
    repairs = mesh["repairs"]
    stats = _key_values(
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
    repair_rows = _key_values((k, v) for k, v in repairs.items())
    timing_rows = _key_values((k, f"{v:.3f} s") for k, v in report["timings"].items())
    seg = report.get("segmentation")
    if regions is None:
        region_section = (
            "<p class=note>No segmentation in this run: no regions to list. The 3D view can "
            "only be coloured by curvature.</p>"
        )
    else:
        head = "".join(
            f'<th data-col="{i}" title="click to sort">{html.escape(name)}</th>'
            for i, (_, name) in enumerate(_COLUMNS)
        )
        driver = seg.get("curvature")
        on = f", thresholds on {html.escape(str(driver))}" if driver else ""
        region_section = (
            f"<p class=note>{len(regions)} regions ({html.escape(str(seg.get('source')))}{on}"
            f"); click a column to sort, a row to show that region alone in the 3D view "
            f"(click it again to go back).</p>"
            f'<table id="regions" class="sortable"><thead><tr>{head}</tr></thead>'
            f"<tbody>{_region_rows(regions)}</tbody></table>"
        )
    data = json.dumps({"mesh": payload, "histograms": histograms}, separators=(",", ":"))
    return _TEMPLATE.format(
        title=html.escape(title),
        plotly=get_plotlyjs(),
        data=data.replace("</", "<\\/"),
        verdict=_quality_block(report.get("quality")),
        view_note=html.escape(view_note),
        legend=legend,
        stats=stats,
        repairs=repair_rows,
        timings=timing_rows,
        regions=region_section,
        version=html.escape(
            f"curvhist {report['curvhist_version']}, report schema {report['schema_version']}"
        ),
        summary=html.escape(
            f"{mesh['vertices']:,} vertices, {mesh['faces']:,} faces"
            + (f", {len(regions)} regions" if regions is not None else "")
        ),
    )


def write_html(path: str | os.PathLike, report: dict, analysis, view: DisplayMesh) -> None:
    page = render_html(report, analysis, view)
    with atomic_path(path) as temporary:
        temporary.write_text(page, encoding="utf-8")


_TEMPLATE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>curvhist report: {title}</title>
<style>
body {{ font-family: system-ui, sans-serif; margin: 1em 2em; color: #222; }}
h1 {{ font-size: 1.4em; margin-bottom: 0.2em; }} h2 {{ font-size: 1.15em; margin-top: 1.4em; }}
.sub {{ color: #555; }} .note {{ color: #555; font-size: 0.9em; }}
.verdict {{ display: inline-block; padding: 0.4em 0.8em; border-radius: 4px; margin: 0.5em 0;
  background: #eee; }}
.verdict.good {{ background: #d8f0d2; }} .verdict.middle {{ background: #fbe7c0; }}
.verdict.bad {{ background: #f6d0cd; }} .detail {{ color: #555; font-size: 0.9em; }}
#view {{ width: 100%; height: 640px; border: 1px solid #ddd; }}
.buttons button {{ margin-right: 0.4em; padding: 0.3em 0.8em; }}
.buttons button.active {{ font-weight: bold; background: #dde6f0; }}
.hist {{ display: grid; grid-template-columns: 1fr 1fr; gap: 0.5em; }}
.hist div {{ height: 320px; }}
table {{ border-collapse: collapse; font-size: 0.85em; }}
th, td {{ border: 1px solid #ddd; padding: 2px 6px; text-align: left; vertical-align: top; }}
table.sortable th {{ cursor: pointer; background: #f4f4f4; }}
table.sortable tbody tr {{ cursor: pointer; }} tr.selected {{ background: #fff3c4; }}
.chip {{ display: inline-block; width: 0.9em; height: 0.9em; margin-right: 0.3em;
  vertical-align: -0.1em; border: 1px solid #999; }}
.cols {{ display: flex; gap: 2em; flex-wrap: wrap; }}
#js-errors {{ color: #b00; }}
</style>
<script>
// Every script error, rejected promise and console.error lands in #js-errors (tests read it).
window.CURVHIST_ERRORS = [];
function curvhistError(text) {{
  window.CURVHIST_ERRORS.push(text);
  var box = document.getElementById('js-errors'); if (box) box.textContent += text + '\\n';
}}
window.addEventListener('error', function (e) {{ curvhistError('error: ' + e.message); }});
window.addEventListener('unhandledrejection', function (e) {{
  curvhistError('unhandled rejection: ' + e.reason); }});
(function () {{ var original = console.error;
  console.error = function () {{
    curvhistError('console.error: ' + Array.prototype.join.call(arguments, ' '));
    return original.apply(console, arguments); }}; }})();
</script>
<script>{plotly}</script>
</head><body>
<h1>curvhist report: {title}</h1>
<div class="sub">{summary}</div>
{verdict}
<h2>3D view</h2>
<div class="buttons" id="modes">colour by:
<button data-mode="region">region</button>
<button data-mode="type">primitive type</button>
<button data-mode="curvature">mean curvature</button>
<span class="note" id="legend">{legend}</span></div>
<div id="view"></div>
<p class="note" id="view-note">{view_note}</p>
<h2>Curvature histograms</h2>
<p class="note">Normalized curvature (x mean edge length), kernel density on a log scale:
red triangles = peaks, dashed grey = valleys, solid green = segmentation thresholds,
dotted orange = fitted Gaussian mixture.</p>
<div class="hist" id="histograms"></div>
<h2>Regions</h2>
{regions}
<h2>Mesh</h2>
<div class="cols"><table>{stats}</table><table><tr><th colspan=2>repairs</th></tr>{repairs}</table>
<table><tr><th colspan=2>stage timings</th></tr>{timings}</table></div>
<p class="note">{version}</p>
<pre id="js-errors"></pre>
<script type="application/json" id="curvhist-data">{data}</script>
<script>
(function () {{
'use strict';
var DATA = JSON.parse(document.getElementById('curvhist-data').textContent);
var M = DATA.mesh;
function typed(a) {{
  var bin = atob(a.bdata), bytes = new Uint8Array(bin.length);
  for (var n = 0; n < bin.length; n++) bytes[n] = bin.charCodeAt(n);
  return a.dtype === 'f4' ? new Float32Array(bytes.buffer)
       : a.dtype === 'i4' ? new Int32Array(bytes.buffer) : new Int8Array(bytes.buffer);
}}
var geom = {{ x: typed(M.x), y: typed(M.y), z: typed(M.z), i: typed(M.i), j: typed(M.j),
  k: typed(M.k) }};
var curv = typed(M.curvature);
var keys = {{ region: M.region && typed(M.region), type: M.type && typed(M.type) }};
var cache = {{}};
function colours(mode) {{
  if (cache[mode]) return cache[mode];
  var key = keys[mode], palette = mode === 'region' ? M.region_colours : M.type_colours;
  var out = new Array(key.length);
  for (var n = 0; n < key.length; n++) out[n] = key[n] >= 0 ? palette[key[n]] : M.none_colour;
  return (cache[mode] = out);
}}
function trace(mode) {{
  var t = {{ type: 'mesh3d', x: geom.x, y: geom.y, z: geom.z, i: geom.i, j: geom.j, k: geom.k,
    flatshading: true, hoverinfo: 'skip',
    lighting: {{ ambient: 0.72, diffuse: 0.45, specular: 0.04, roughness: 0.9 }},
    lightposition: {{ x: 100000, y: -100000, z: 200000 }} }};
  if (mode === 'curvature') {{
    var c = M.curvature_limit;
    t.intensity = curv; t.intensitymode = 'cell'; t.cmin = -c; t.cmax = c;
    // Diverging, grey at zero so that flat areas stay visible: blue concave, red convex.
    t.colorscale = [[0, '#2166ac'], [0.25, '#67a9cf'], [0.5, '#d0d0d0'], [0.75, '#ef8a62'],
      [1, '#b2182b']];
    t.colorbar = {{ title: {{ text: 'mean H<br>(norm.)' }}, len: 0.6 }};
  }} else {{
    t.facecolor = colours(mode);
  }}
  return t;
}}
var layout = {{ margin: {{ l: 0, r: 0, t: 0, b: 0 }}, uirevision: 'keep',
  modebar: {{ bgcolor: 'rgba(255,255,255,0)' }},
  scene: {{ aspectmode: 'data', camera: {{ eye: {{ x: 1.1, y: -1.5, z: 1.2 }},
    projection: {{ type: 'orthographic' }} }},
    xaxis: {{ title: {{ text: 'x' }} }},
    yaxis: {{ title: {{ text: 'y' }} }}, zaxis: {{ title: {{ text: 'z' }} }} }} }};
var config = {{ displaylogo: false, responsive: true }};
var view = document.getElementById('view');
var buttons = document.querySelectorAll('#modes button');
function show(mode) {{
  buttons.forEach(function (b) {{ b.classList.toggle('active', b.dataset.mode === mode); }});
  document.getElementById('legend').style.visibility = mode === 'type' ? 'visible' : 'hidden';
  view.dataset.mode = mode;
  return Plotly.react(view, [trace(mode)], layout, config);
}}
buttons.forEach(function (b) {{
  if (!keys[b.dataset.mode] && b.dataset.mode !== 'curvature') {{
    b.disabled = true; b.title = 'not available: the stage did not run';
  }}
  b.addEventListener('click', function () {{ show(b.dataset.mode); }});
}});
var asked = (location.hash.match(/mode=(\\w+)/) || [])[1];
var first = keys[asked] || asked === 'curvature' ? asked : keys.region ? 'region' : 'curvature';
var pending = [show(first)];

var box = document.getElementById('histograms');
DATA.histograms.forEach(function (h) {{
  var div = document.createElement('div'); div.className = 'histogram';
  div.dataset.name = h.name; box.appendChild(div);
  var traces = [{{ x: h.x, y: h.density, mode: 'lines', name: 'KDE density',
    line: {{ color: '#1f4e79', width: 1.3 }} }}];
  if (h.peaks.length) traces.push({{ x: h.peaks, y: h.peak_density, mode: 'markers',
    name: 'peaks', marker: {{ symbol: 'triangle-down', color: '#c00000', size: 8 }} }});
  if (h.mixture) traces.push({{ x: h.x, y: h.mixture.density, mode: 'lines',
    name: 'mixture (' + h.mixture.count + ')', hovertext: h.mixture.label,
    line: {{ color: '#ed7d31', width: 1.2, dash: 'dot' }} }});
  var shapes = [];
  h.valleys.forEach(function (v) {{ shapes.push({{ type: 'line', x0: v, x1: v, yref: 'paper',
    y0: 0, y1: 1, line: {{ color: '#7f7f7f', width: 1, dash: 'dash' }} }}); }});
  h.thresholds.forEach(function (v) {{ shapes.push({{ type: 'line', x0: v, x1: v, yref: 'paper',
    y0: 0, y1: 1, line: {{ color: '#2ca02c', width: 1.6 }} }}); }});
  pending.push(Plotly.newPlot(div, traces, {{
    title: {{ text: h.name + ' curvature', font: {{ size: 13 }} }},
    margin: {{ l: 55, r: 10, t: 35, b: 40 }}, shapes: shapes, showlegend: true,
    modebar: {{ bgcolor: 'rgba(255,255,255,0)' }},
    legend: {{ x: 1, xanchor: 'right', y: 1, font: {{ size: 10 }} }},
    xaxis: {{ range: h.range, title: {{ text: 'normalized curvature' }} }},
    yaxis: {{ type: 'log', range: h.yrange, dtick: 1, exponentformat: 'power',
      title: {{ text: 'density' }} }} }}, config));
}});

// Region table: a click on a header sorts by that column (again: the other way round);
// empty cells go last. #sort=N in the address sorts by column N on opening.
var table = document.getElementById('regions');
function sortBy(th) {{
  var col = +th.dataset.col, body = table.tBodies[0];
  var up = th.dataset.dir !== 'up'; th.dataset.dir = up ? 'up' : 'down';
  var rows = Array.prototype.slice.call(body.rows);
  rows.sort(function (a, b) {{
    var x = a.cells[col].dataset.v, y = b.cells[col].dataset.v;
    var nx = parseFloat(x), ny = parseFloat(y), d;
    if (x === '' || y === '') return (x === '') - (y === '');
    if (!isNaN(nx) && !isNaN(ny)) d = nx - ny; else d = x < y ? -1 : x > y ? 1 : 0;
    return up ? d : -d;
  }});
  rows.forEach(function (r) {{ body.appendChild(r); }});
}}
// A click on a row shows that region alone (others light grey); again: back to the mode.
var selected = null;
function highlight(position) {{
  selected = selected === position ? null : position;
  Array.prototype.forEach.call(table.tBodies[0].rows, function (r) {{
    r.classList.toggle('selected', +r.dataset.position === selected); }});
  if (selected === null || !keys.region) return show(view.dataset.mode);
  var key = keys.region, out = new Array(key.length), colour = M.region_colours[selected];
  for (var n = 0; n < key.length; n++) out[n] = key[n] === selected ? colour : '#e6e6e6';
  var t = trace('region'); t.facecolor = out;
  view.dataset.selected = String(selected);
  return Plotly.react(view, [t], layout, config);
}}
if (table) {{
  table.tBodies[0].addEventListener('click', function (e) {{
    var row = e.target.closest('tr'); if (row) highlight(+row.dataset.position); }});
  var headers = table.querySelectorAll('th');
  headers.forEach(function (th) {{ th.addEventListener('click', function () {{ sortBy(th); }}); }});
  var sortAsked = (location.hash.match(/sort=(\\d+)/) || [])[1];
  if (sortAsked !== undefined && headers[+sortAsked]) sortBy(headers[+sortAsked]);
  var selectAsked = (location.hash.match(/select=(\\d+)/) || [])[1];
  if (selectAsked !== undefined) {{
    pending[0] = pending[0].then(function () {{ return highlight(+selectAsked); }});
  }}
}}
function rect(element) {{
  var r = element.getBoundingClientRect();
  return [Math.round(r.left + window.scrollX), Math.round(r.top + window.scrollY),
    Math.round(r.width), Math.round(r.height)];
}}
Promise.all(pending).then(function () {{
  // Page coordinates of the plots, for tests that look at a screenshot.
  document.body.dataset.layout = JSON.stringify({{ view: rect(view), histograms:
    Array.prototype.map.call(box.children, rect) }});
  document.body.dataset.rendered = 'yes';
}}, function (e) {{ curvhistError('render: ' + e); }});
}})();
</script>
</body></html>
"""
