"""``inspect.html``: one self-contained page (plotly.js inline, no network) of an inspection.

* the verdict, the alignment residuals (best fit, datums);
* the 3D deviation colour map (plotly ``mesh3d``, per drawn face the mean signed deviation of
  its corners, a diverging blue-white-red scale saturated at twice the surface band, the band
  marked on the colour bar), decimated for display like ``report.html``
  (:func:`curvhist.report.display.decimate`, at most :data:`MAX_DISPLAY_FACES` faces);
* the deviation distribution (a histogram of the per-vertex deviations, the band marked);
* the feature table: nominal, measured, deviation, U, tolerance, decision, rows coloured by
  decision, sortable by a click on a heading; a click on a row shows its regions in 3D.

Without a nominal the 3D view shows the regions of the features (grey) and no distribution.
"""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path

import numpy as np

from ..report.display import MAX_DISPLAY_FACES, decimate

TEMPLATE_PATH = Path(__file__).with_name("page_template.html")

COLUMNS = ("id", "kind", "nominal", "measured", "deviation", "U", "tolerance", "decision")


def _typed(array, dtype: str) -> str:
    data = np.ascontiguousarray(array, dtype={"f4": "<f4", "i4": "<i4"}[dtype])
    return base64.b64encode(data.tobytes()).decode("ascii")


def _cell(row: dict, key: str) -> str:
    value = row.get(key)
    if isinstance(value, float):
        text, sort = f"{value:.4f}", f"{value:.9g}"
    elif value is None:
        text, sort = "-", ""
    else:
        text = sort = str(value)
    numeric = ' class="n"' if isinstance(value, float) else ""
    return f'<td{numeric} data-key="{html.escape(sort)}">{html.escape(text)}</td>'


def _rows(features: list[dict]) -> str:
    lines = []
    for row in features:
        decision = row.get("decision", "")
        css = decision if decision in ("pass", "fail", "undecided") else ""
        cells = "".join(_cell(row, key) for key in COLUMNS)
        regions = html.escape(json.dumps([int(r) for r in row.get("regions", [])]))
        lines.append(
            f'<tr class="{css}" data-id="{html.escape(row["id"])}" data-regions="{regions}">'
            f"{cells}</tr>"
        )
    return "\n".join(lines)


def _mesh_payload(vertices, faces, labels, deviation, max_faces: int) -> tuple[dict, str]:
    drawn, drawn_faces, source, cell = decimate(vertices, faces, max_faces)
    payload = {axis: _typed(drawn[:, i], "f4") for i, axis in enumerate("xyz")} | {
        axis: _typed(drawn_faces[:, i], "i4") for i, axis in enumerate("ijk")
    }
    payload["region"] = _typed(np.asarray(labels)[source], "i4")
    payload["deviation"] = None
    if deviation is not None:
        face_deviation = np.asarray(deviation)[np.asarray(faces)[source]].mean(axis=1)
        payload["deviation"] = _typed(face_deviation, "f4")
    note = (
        f"3D view: all {len(faces):,} faces"
        if cell is None
        else f"3D view decimated for display: {len(drawn_faces):,} of {len(faces):,} faces "
        f"(grid cell {cell:.3g} mm); the inspection used every face"
    )
    return payload, note


def _histogram(deviation, band: float) -> dict:
    limit = 3 * band
    counts, edges = np.histogram(np.clip(deviation, -limit, limit), bins=80, range=(-limit, limit))
    return {"centres": (0.5 * (edges[1:] + edges[:-1])).tolist(), "counts": counts.tolist()}


def _alignment_text(document: dict) -> str:
    best, datum = document.get("alignment"), document.get("datum_alignment")
    if not best:
        return "No nominal: sizes reported, form and orientation judged against zero."
    text = f"Best-fit alignment RMS {best['rms']:.4f} mm (inliers {best['inlier_share']:.1%})."
    if datum:
        names = ", ".join(f"{d['name']} = N{d['nominal_region']}" for d in datum["datums"])
        text += f" Datum alignment ({names}, {datum['source']}): RMS {datum['rms']:.4f} mm."
    return html.escape(text)


def render_inspection(
    document,
    vertices,
    faces,
    labels,
    deviation=None,
    title="scan",
    max_faces: int = MAX_DISPLAY_FACES,
) -> str:
    """The page as one string; ``deviation``: per scan vertex (None without a nominal)."""
    from plotly.offline import get_plotlyjs

    mesh, note = _mesh_payload(vertices, faces, labels, deviation, max_faces)
    band = float((document.get("surface") or {}).get("band") or 1.0)
    data = {"mesh": mesh, "band": band, "histogram": None}
    if deviation is not None:
        data["histogram"] = _histogram(np.asarray(deviation), band)
    features = document["features"]
    counts = {}
    for row in features:
        counts[row["decision"]] = counts.get(row["decision"], 0) + 1
    return TEMPLATE_PATH.read_text(encoding="utf-8").format(
        title=html.escape(title),
        verdict=html.escape(document["verdict"]),
        summary=html.escape(", ".join(f"{v} {k}" for k, v in sorted(counts.items()))),
        alignment=_alignment_text(document),
        view_note=html.escape(note),
        head="".join(f"<th>{html.escape(c)}</th>" for c in COLUMNS),
        rows=_rows(features),
        plotly=get_plotlyjs(),
        data=json.dumps(data, separators=(",", ":")).replace("</", "<\\/"),
    )


def write_inspection_html(path, document, vertices, faces, labels, deviation=None, title="scan"):
    page = render_inspection(document, vertices, faces, labels, deviation, title)
    with open(path, "w", encoding="utf-8") as handle:
        handle.write(page)
