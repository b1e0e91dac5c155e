"""The report document: the sections of ``report.json`` built from a pipeline result.

Every section reads the :class:`~curvhist.pipeline.PipelineResult` by name, from objects or
dicts (see that class), and nothing here writes a file or changes the result. The schema is
``report.schema.json`` beside this module, documented in ``docs/report-schema.md``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .._core import __version__
from ..jsonsafe import field_of, json_safe, public_fields
from .style import face_mean_curvature
from .units import resolve_units

#: Major version changes break readers; minor versions only add fields.
REPORT_SCHEMA_VERSION = "1.1"
SCHEMA_PATH = Path(__file__).with_name("report.schema.json")

#: Region keys taken from a primitive, in the order of ``primitives.json``.
PRIMITIVE_KEYS = (
    "type",
    "params",
    "rms",
    "inlier_share",
    "tolerances",
    "noise_sigma",
    "quality_coefficient",
    "sigma_min",
    "sigma_max",
    "sigma_mean",
)

#: A primitive's list or array fields longer than this stay out of its region row.
MAX_ROW_ITEMS = 64


def load_schema() -> dict:
    """The JSON schema (draft 2020-12) of ``report.json``."""
    return json.loads(SCHEMA_PATH.read_text())


def mesh_summary(result) -> dict:
    mesh = result.mesh
    lo, hi = mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)
    return {
        "source": mesh.source,
        "vertices": mesh.vertex_count,
        "faces": mesh.face_count,
        "mean_edge_length": mesh.mean_edge_length,
        "bbox": [lo.tolist(), hi.tolist()],
        "area": float(mesh.face_areas().sum()),
        "topology": {k: v for k, v in mesh.topology.items() if k != "mean_edge_length"},
        "repairs": mesh.repairs.to_dict(),
    }


def curvature_summary(result) -> dict:
    curv = result.curvature
    return {
        "estimator": "beniere",
        "rings": curv.rings,
        "normals": "max",
        "undefined_vertices": curv.undefined_count,
        "normalization": "curvature x mean edge length (gauss x mean edge length^2)",
    }


def segmentation_driver(result) -> tuple[str | None, list[float]]:
    """The curvature whose histogram the segmentation thresholded, and its root thresholds."""
    seg = result.segmentation
    if seg is None:
        return None, []
    options = field_of(seg, "options", default={}) or {}
    driver = field_of(seg, "curvature", default=None) or options.get("curvature")
    thresholds = field_of(seg, "thresholds", default=None)
    tree = field_of(seg, "tree", default=None) or []
    if thresholds is None and len(tree) and isinstance(tree[0], dict):
        thresholds = tree[0].get("thresholds")
    return driver, _numbers(thresholds)


def _numbers(value) -> list[float]:
    """Every finite number in a nested list, sorted and distinct (thresholds may come as
    pairs, one per homogeneous interval)."""
    if value is None:
        return []
    flat = np.asarray(
        [float(v) for v in np.ravel(np.asarray(value, dtype=object).tolist()) if v is not None],
        dtype=float,
    )
    return sorted({float(v) for v in flat[np.isfinite(flat)]})


def histogram_summaries(result) -> dict:
    summaries = {name: h.summary() for name, h in result.histograms.items()}
    driver, thresholds = segmentation_driver(result)
    if driver in summaries:
        summaries[driver]["thresholds"] = thresholds
    return summaries


def _region_mean_curvature(result, labels: np.ndarray, size: int) -> tuple:
    """Per label, the area-weighted sum of the faces' normalized mean curvature and the area
    it was taken over (faces with a defined curvature)."""
    inside = labels >= 0
    weights = result.mesh.face_areas()[inside]
    values = face_mean_curvature(result)[inside]
    finite = np.isfinite(values)
    inside_labels = labels[inside][finite]
    curv_sum = np.bincount(inside_labels, weights=(weights * values)[finite], minlength=size)
    curv_area = np.bincount(inside_labels, weights=weights[finite], minlength=size)
    return curv_sum, curv_area


def region_table(result) -> list[dict] | None:
    """One dict per region (``None`` without a segmentation): the segmentation's counts, the
    area-weighted mean of the faces' normalized mean curvature and, matched by label, the
    primitive's fields (``None`` where there is no primitive)."""
    seg = result.segmentation
    if seg is None:
        return None
    labels = np.asarray(field_of(seg, "labels"))
    total_area = float(result.mesh.face_areas().sum())
    size = int(labels.max(initial=-1)) + 1
    curv_sum, curv_area = _region_mean_curvature(result, labels, size)
    primitives = {int(field_of(p, "label")): p for p in result.primitives or []}
    rows = []
    for region in field_of(seg, "regions", default=[]):
        label = int(field_of(region, "label"))
        area = float(field_of(region, "area"))
        row = {
            "label": label,
            "faces": int(field_of(region, "face_count", "faces")),
            "area": area,
            "area_share": area / total_area if total_area > 0 else None,
            "vertex_count": field_of(region, "vertex_count"),
            "neighbours": field_of(region, "neighbours", "neighbors"),
            "mean_curvature": (
                curv_sum[label] / curv_area[label]
                if 0 <= label < size and curv_area[label] > 0
                else None
            ),
        }
        _add_primitive(row, primitives.get(label))
        rows.append(row)
    return json_safe(rows)


def _add_primitive(row: dict, primitive) -> None:
    """The primitive's fields into its region row (``None`` values without a primitive)."""
    for key in PRIMITIVE_KEYS:
        row[key] = None if primitive is None else field_of(primitive, key)
    if primitive is None:
        return
    if row["quality_coefficient"] is None:
        row["quality_coefficient"] = field_of(primitive, "quality")
    for key, value in _extra_fields(primitive).items():
        row.setdefault(key, value)


def _extra_fields(primitive) -> dict:
    """The primitive's other fields for its region row (e.g. ``reason``), leaving out big
    per-face or per-vertex arrays, which belong in files, not here."""
    return {
        str(key): json_safe(value)
        for key, value in public_fields(primitive).items()
        if not (isinstance(value, np.ndarray) and value.size > MAX_ROW_ITEMS)
        and not (isinstance(value, (list, tuple)) and len(value) > MAX_ROW_ITEMS)
    }


def segmentation_summary(result) -> dict | None:
    seg = result.segmentation
    if seg is None:
        return None
    labels = np.asarray(field_of(seg, "labels"))
    driver, thresholds = segmentation_driver(result)
    tree = field_of(seg, "tree", default=None) or []
    depths = [node.get("depth", 0) for node in tree if isinstance(node, dict)]
    return json_safe(
        {
            "source": field_of(seg, "source", default="curvhist.segment"),
            "curvature": driver,
            "thresholds": thresholds,
            "rings": field_of(seg, "rings"),
            "region_count": len(field_of(seg, "regions", default=[])),
            "edge_faces": int(np.count_nonzero(labels < 0)),
            "tree_nodes": len(tree),
            "tree_depth": max(depths) if depths else None,
            "options": field_of(seg, "options", default={}) or {},
        }
    )


def quality_summary(result) -> dict | None:
    if result.quality is None:
        return None
    quality = json_safe(result.quality)
    if not isinstance(quality, dict):
        quality = {"verdict": str(quality)}
    quality.setdefault("verdict", None)
    quality["surface"] = surface_assessment(quality)
    if result.segmentation is not None:
        quality.pop("region_table", None)  # the same per-region numbers are in "regions"
    return quality


def surface_assessment(quality: dict) -> dict:
    """Tessellation or scan noise: what the curvature spread of the regions comes from.

    Noise of std ``sigma`` along the normal changes the normalized curvature (curvature x
    mean edge e) by about ``2 sigma / e`` (a second difference over one edge). Below a tenth
    of the kernel width h it cannot widen the histograms: the spread then comes from the
    facets of an exact tessellation, whose vertices lie on the surfaces, and the eq. 10
    verdict does not rate the mesh's accuracy. Returns ``kind`` (``tessellation``, ``noise``
    or ``unknown``), ``noise_curvature`` (``2 sigma / e``), ``limit`` (h / 10) and a
    one-sentence ``explanation``."""
    ratio, h = quality.get("noise_sigma_over_mean_edge"), quality.get("bandwidth")
    verdict = quality.get("verdict")
    if ratio is None or not h:
        return {
            "kind": "unknown",
            "noise_curvature": None,
            "limit": None,
            "explanation": "No region could be fitted, so the noise is not measured; the "
            f"verdict '{verdict}' rates the curvature spread alone.",
        }
    noise_curvature, limit = 2.0 * ratio, 0.1 * h
    if noise_curvature < limit:
        kind = "tessellation"
        explanation = (
            f"The vertices lie on the fitted surfaces (noise {ratio:.2g} x mean edge): an "
            f"exact tessellation, e.g. exported from CAD. Its curvature spread comes from the "
            f"flat facets, not from noise, so the spread verdict '{verdict}' does not mean "
            f"a bad mesh; fitted sizes are as exact as the tessellation."
        )
    else:
        kind = "noise"
        explanation = (
            f"The vertices scatter {ratio:.2g} x mean edge about the fitted surfaces: scan "
            f"noise, which the spread verdict '{verdict}' rates."
        )
    return {
        "kind": kind,
        "noise_curvature": noise_curvature,
        "limit": limit,
        "explanation": explanation,
    }


def build_report(
    result,
    *,
    regions: list[dict] | None = None,
    display: dict | None = None,
    files=None,
    units: str | None = None,
) -> dict:
    """The JSON-ready report of a pipeline result (NaN already turned into ``None``);
    ``regions``, when given, is :func:`region_table`'s result, computed once by the caller;
    ``units`` the length unit asked for (the file's declaration wins, see
    :func:`~curvhist.report.units.resolve_units`)."""
    return json_safe(
        {
            "schema_version": REPORT_SCHEMA_VERSION,
            "curvhist_version": __version__,
            "units": resolve_units(getattr(result.mesh, "source", None), units),
            "mesh": mesh_summary(result),
            "curvature": curvature_summary(result),
            "histograms": histogram_summaries(result),
            "segmentation": segmentation_summary(result),
            "regions": region_table(result) if regions is None else regions,
            "quality": quality_summary(result),
            "display": display,
            "files": files or {},
            "timings": dict(result.timings),
        }
    )
