"""Writing results: the JSON report, labels, a labelled mesh, figures and the HTML report.

The report renders whatever the :class:`~curvhist.pipeline.Analysis` holds: the curvature
histograms always; regions, primitives and quality when those stages ran (their fields are
read by name from objects or dicts, see :class:`~curvhist.pipeline.Analysis`). The schema is
``report.schema.json`` beside this module, documented in ``docs/report-schema.md``.

Every file goes through a temporary name and is renamed once complete, so a failure never
leaves a half-written file; ``report.json`` is written last, so its presence means the run
finished.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import threading
import time
from pathlib import Path

import numpy as np

from . import __version__
from .io import atomic_path, write_ply
from .pipeline import Analysis, add_driver_histogram
from .plots import save_histogram_figure
from .segment import label_colors

#: Major version changes break readers; minor versions only add fields.
REPORT_SCHEMA_VERSION = "1.0"
SCHEMA_PATH = Path(__file__).with_name("report.schema.json")

#: Primitive types and their codes in ``segments.ply`` (the synthetic set's order); -1 = none.
PRIMITIVE_TYPES = ("plane", "cylinder", "cone", "sphere", "torus", "other")
TYPE_COLORS = {
    "plane": "#4e79a7",
    "cylinder": "#f28e2b",
    "cone": "#59a14f",
    "sphere": "#e15759",
    "torus": "#b07aa1",
    "other": "#9c755f",
    None: "#bab0ac",
}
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


def preload() -> threading.Thread:
    """Import the writers' libraries (matplotlib, plotly: about 0.6 s) in a background thread,
    so that the import overlaps the analysis (whose Rust stages release the GIL) instead of
    adding to the report's time. Returns the started thread; joining it is optional."""

    def work():
        try:
            import io

            from plotly.offline import get_plotlyjs  # noqa: F401

            from .plots import new_figure

            figure = new_figure(1, 1)  # loads the fonts and lays out text once
            figure.subplots().set_title("x")
            figure.savefig(io.BytesIO(), format="png", dpi=20)
        except Exception:  # noqa: BLE001 - the writers import again and report any error
            pass

    thread = threading.Thread(target=work, name="curvhist-preload", daemon=True)
    thread.start()
    return thread


def load_schema() -> dict:
    """The JSON schema (draft 2020-12) of ``report.json``."""
    return json.loads(SCHEMA_PATH.read_text())


# ---- plain data from objects, dataclasses or dicts ------------------------------------------


def plain(value):
    """JSON-ready copy: dataclasses and objects with ``to_dict`` become dicts, numpy arrays
    lists, numpy scalars Python numbers, tuples lists, NaN and infinities ``None``."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return value if math.isfinite(value) else None
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.ndarray):
        return plain(value.tolist())
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if hasattr(value, "to_dict"):
        return plain(value.to_dict())
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return plain({f.name: getattr(value, f.name) for f in dataclasses.fields(value)})
    if hasattr(value, "__dict__"):
        return plain({k: v for k, v in vars(value).items() if not k.startswith("_")})
    return str(value)


def _field(obj, *names, default=None):
    """The first of ``names`` present on an object or in a dict."""
    for name in names:
        if isinstance(obj, dict):
            if name in obj:
                return obj[name]
        elif hasattr(obj, name):
            return getattr(obj, name)
    return default


# ---- report sections ------------------------------------------------------------------------


def mesh_summary(analysis: Analysis) -> dict:
    mesh = analysis.mesh
    lo, hi = mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)
    return {
        "source": mesh.source,
        "vertices": mesh.vertex_count,
        "faces": mesh.face_count,
        "mean_edge_length": mesh.mean_edge_length,
        "bbox": [lo.tolist(), hi.tolist()],
        "area": float(analysis.mesh.face_areas().sum()),
        "topology": {k: v for k, v in mesh.topology.items() if k != "mean_edge_length"},
        "repairs": mesh.repairs.to_dict(),
    }


def segmentation_driver(analysis: Analysis) -> tuple[str | None, list[float]]:
    """The curvature whose histogram the segmentation thresholded, and its root thresholds."""
    seg = analysis.segmentation
    if seg is None:
        return None, []
    options = _field(seg, "options", default={}) or {}
    driver = _field(seg, "curvature", default=None) or options.get("curvature")
    thresholds = _field(seg, "thresholds", default=None)
    tree = _field(seg, "tree", default=None) or []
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


def histogram_summaries(analysis: Analysis) -> dict:
    summaries = {name: h.summary() for name, h in analysis.histograms.items()}
    driver, thresholds = segmentation_driver(analysis)
    if driver in summaries:
        summaries[driver]["thresholds"] = thresholds
    return summaries


def face_mean_curvature(analysis: Analysis, faces: np.ndarray | None = None) -> np.ndarray:
    """Per face, the mean of its vertices' normalized mean curvature (NaN where all are NaN)."""
    values = analysis.curvature.normalized("mean")
    corners = values[analysis.mesh.faces if faces is None else analysis.mesh.faces[faces]]
    finite = np.isfinite(corners)
    count = finite.sum(axis=1)
    total = np.where(finite, corners, 0.0).sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / np.maximum(count, 1), np.nan)


def region_table(analysis: Analysis) -> list[dict] | None:
    """One dict per region (``None`` without a segmentation): the segmentation's counts, the
    area-weighted mean of the faces' normalized mean curvature and, matched by label, the
    primitive's fields (``None`` where there is no primitive)."""
    seg = analysis.segmentation
    if seg is None:
        return None
    labels = np.asarray(_field(seg, "labels"))
    areas = analysis.mesh.face_areas()
    total_area = float(areas.sum())
    inside = labels >= 0
    size = int(labels.max(initial=-1)) + 1
    weights = areas[inside]
    values = face_mean_curvature(analysis)[inside]
    finite = np.isfinite(values)
    curv_sum = np.bincount(
        labels[inside][finite], weights=(weights * values)[finite], minlength=size
    )
    curv_area = np.bincount(labels[inside][finite], weights=weights[finite], minlength=size)
    primitives = {}
    for primitive in analysis.primitives or []:
        primitives[int(_field(primitive, "label"))] = primitive
    rows = []
    for region in _field(seg, "regions", default=[]):
        label = int(_field(region, "label"))
        area = float(_field(region, "area"))
        row = {
            "label": label,
            "faces": int(_field(region, "face_count", "faces")),
            "area": area,
            "area_share": area / total_area if total_area > 0 else None,
            "vertex_count": _field(region, "vertex_count"),
            "neighbours": _field(region, "neighbours", "neighbors"),
            "mean_curvature": (
                curv_sum[label] / curv_area[label]
                if 0 <= label < size and curv_area[label] > 0
                else None
            ),
        }
        primitive = primitives.get(label)
        for key in PRIMITIVE_KEYS:
            row[key] = None if primitive is None else _field(primitive, key)
        if primitive is not None:
            if row["quality_coefficient"] is None:
                row["quality_coefficient"] = _field(primitive, "quality")
            for key, value in _extra_fields(primitive).items():
                row.setdefault(key, value)
        rows.append(row)
    return plain(rows)


def _extra_fields(primitive) -> dict:
    """The primitive's other fields for its region row (e.g. ``reason``), leaving out big
    per-face or per-vertex arrays (more than 64 items), which belong in files, not here."""
    if isinstance(primitive, dict):
        fields = primitive
    elif hasattr(primitive, "to_dict"):
        fields = primitive.to_dict()
    elif dataclasses.is_dataclass(primitive):
        fields = {f.name: getattr(primitive, f.name) for f in dataclasses.fields(primitive)}
    else:
        fields = {k: v for k, v in vars(primitive).items() if not k.startswith("_")}
    return {
        str(key): plain(value)
        for key, value in fields.items()
        if not (isinstance(value, np.ndarray) and value.size > 64)
        and not (isinstance(value, (list, tuple)) and len(value) > 64)
    }


def segmentation_summary(analysis: Analysis) -> dict | None:
    seg = analysis.segmentation
    if seg is None:
        return None
    labels = np.asarray(_field(seg, "labels"))
    driver, thresholds = segmentation_driver(analysis)
    tree = _field(seg, "tree", default=None) or []
    depths = [node.get("depth", 0) for node in tree if isinstance(node, dict)]
    return plain(
        {
            "source": _field(seg, "source", default="curvhist.segment"),
            "curvature": driver,
            "thresholds": thresholds,
            "rings": _field(seg, "rings"),
            "region_count": len(_field(seg, "regions", default=[])),
            "edge_faces": int(np.count_nonzero(labels < 0)),
            "tree_nodes": len(tree),
            "tree_depth": max(depths) if depths else None,
            "options": _field(seg, "options", default={}) or {},
        }
    )


def quality_summary(analysis: Analysis) -> dict | None:
    if analysis.quality is None:
        return None
    quality = plain(analysis.quality)
    if not isinstance(quality, dict):
        quality = {"verdict": str(quality)}
    quality.setdefault("verdict", None)
    if analysis.segmentation is not None:
        quality.pop("region_table", None)  # the same per-region numbers are in "regions"
    return quality


def build_report(
    analysis: Analysis,
    *,
    regions: list[dict] | None = None,
    display: dict | None = None,
    files=None,
) -> dict:
    """The JSON-ready report of an analysis (NaN already turned into ``None``); ``regions``,
    when given, is :func:`region_table`'s result, computed once by the caller."""
    curv = analysis.curvature
    return plain(
        {
            "schema_version": REPORT_SCHEMA_VERSION,
            "curvhist_version": __version__,
            "mesh": mesh_summary(analysis),
            "curvature": {
                "estimator": "beniere",
                "rings": curv.rings,
                "normals": "max",
                "undefined_vertices": curv.undefined_count,
                "normalization": "curvature x mean edge length (gauss x mean edge length^2)",
            },
            "histograms": histogram_summaries(analysis),
            "segmentation": segmentation_summary(analysis),
            "regions": region_table(analysis) if regions is None else regions,
            "quality": quality_summary(analysis),
            "display": display,
            "files": files or {},
            "timings": dict(analysis.timings),
        }
    )


# ---- writers --------------------------------------------------------------------------------


def write_json(path: str | os.PathLike, document: dict) -> None:
    with atomic_path(path) as temporary:
        temporary.write_text(dumps(document) + "\n")


def dumps(document: dict) -> str:
    return json.dumps(plain(document), indent=2)


def curvature_arrays(analysis: Analysis) -> dict[str, np.ndarray]:
    curv = analysis.curvature
    return {
        "kmin": curv.kmin,
        "kmax": curv.kmax,
        "mean": curv.mean,
        "gauss": curv.gauss,
        "dmin": curv.dmin,
        "dmax": curv.dmax,
        "normals": curv.normals,
    }


def write_curvature(path: str | os.PathLike, analysis: Analysis) -> None:
    """Per-vertex curvature to ``.npz`` (all fields) or ``.ply`` (scalars as vertex properties).

    The ``.npz`` is not compressed: curvature of a scan is noise to zlib (4% smaller at 1M
    triangles, for 1.8 s instead of 0.1 s)."""
    path = Path(path)
    arrays = curvature_arrays(analysis)
    if path.suffix.lower() == ".npz":
        with atomic_path(path) as temporary:
            with open(temporary, "wb") as stream:
                np.savez(stream, mean_edge_length=analysis.curvature.mean_edge_length, **arrays)
    elif path.suffix.lower() == ".ply":
        scalars = {name: arrays[name] for name in ("kmin", "kmax", "mean", "gauss")}
        write_ply(path, analysis.mesh.vertices, analysis.mesh.faces, vertex_properties=scalars)
    else:
        raise ValueError(f"curvature output must end in .npz or .ply, got {path.name}")


def type_codes(regions: list[dict], labels: np.ndarray) -> np.ndarray:
    """(F,) int8: per face the code of its region's primitive type in :data:`PRIMITIVE_TYPES`
    (unknown types count as ``other``), -1 where the face has no region or no primitive."""
    size = int(labels.max(initial=-1)) + 1
    table = np.full(size + 1, -1, np.int8)  # last entry: faces labelled -1
    for row in regions:
        kind = row.get("type")
        if kind is not None and 0 <= row["label"] < size:
            kind = str(kind).lower()
            table[row["label"]] = PRIMITIVE_TYPES.index(
                kind if kind in PRIMITIVE_TYPES else "other"
            )
    return table[np.where(labels >= 0, labels, size)]


def write_labels(analysis: Analysis, regions: list[dict], out_dir: Path) -> dict[str, Path]:
    """``labels.npy`` (per face int32) and ``segments.ply`` (per-face ``red green blue`` of the
    region, ``label`` int and ``type`` char code of :data:`PRIMITIVE_TYPES`)."""
    labels = np.asarray(_field(analysis.segmentation, "labels")).astype(np.int32)
    paths = {"labels": out_dir / "labels.npy", "segments": out_dir / "segments.ply"}
    with atomic_path(paths["labels"]) as temporary, open(temporary, "wb") as stream:
        np.save(stream, labels)
    size = int(labels.max(initial=-1)) + 1
    palette = label_colors(np.arange(-1, size))  # row 0: the grey of label -1
    colors = palette[np.maximum(labels, -1) + 1]
    write_ply(
        paths["segments"],
        analysis.mesh.vertices,
        analysis.mesh.faces,
        face_properties={
            "red": colors[:, 0],
            "green": colors[:, 1],
            "blue": colors[:, 2],
            "label": labels,
            "type": type_codes(regions, labels),
        },
    )
    return paths


def write_analysis(
    analysis: Analysis,
    out_dir: str | os.PathLike,
    *,
    html: bool = True,
    png: bool = True,
    curvature_file: bool = True,
    max_display_faces: int | None = None,
    progress=None,
) -> dict[str, Path]:
    """Write the results into ``out_dir`` and return their paths by kind.

    Always ``report.json`` (last); ``curvature.npz`` unless ``curvature_file`` is False;
    ``histograms.png`` unless ``png`` is False; ``report.html`` unless ``html`` is False
    (display decimated to ``max_display_faces``, default
    :data:`curvhist.html_report.MAX_DISPLAY_FACES`); ``labels.npy`` and ``segments.ply`` when
    the analysis has a segmentation. The time of each write goes into the report's timings
    as ``write_<kind>`` (``report.json``'s own excepted).
    """
    began = time.perf_counter()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    timings: dict[str, float] = {}
    written: dict[str, Path] = {}

    def timed(kind: str, function):
        if progress is not None:
            progress.start(f"write {kind}")
        start = time.perf_counter()
        result = function()
        timings[f"write_{kind}"] = time.perf_counter() - start
        if progress is not None:
            progress.finish(f"write {kind}", timings[f"write_{kind}"])
        return result

    add_driver_histogram(analysis)
    regions = region_table(analysis)
    if regions is not None:
        written.update(timed("labels", lambda: write_labels(analysis, regions, out_dir)))
    if curvature_file:
        written["curvature"] = out_dir / "curvature.npz"
        timed("curvature", lambda: write_curvature(written["curvature"], analysis))
    if png:
        written["histograms"] = out_dir / "histograms.png"
        driver, thresholds = segmentation_driver(analysis)
        timed(
            "png",
            lambda: save_histogram_figure(
                analysis.histograms,
                written["histograms"],
                title=Path(analysis.mesh.source or "mesh").name,
                thresholds={driver: thresholds} if driver else None,
            ),
        )
    display = None
    written["report"] = out_dir / "report.json"
    files = {}
    if html:
        from .html_report import MAX_DISPLAY_FACES, decimate_for_display, write_html

        written["html"] = out_dir / "report.html"
        limit = MAX_DISPLAY_FACES if max_display_faces is None else max_display_faces
        view = timed("decimate", lambda: decimate_for_display(analysis, regions, limit))
        display = view.info
    files = {kind: path.name for kind, path in written.items()}
    analysis.timings.update(timings)
    report = build_report(analysis, regions=regions, display=display, files=files)
    if html:
        timed("html", lambda: write_html(written["html"], report, analysis, view))
    # the whole report but its own JSON encoding and write (a few ms)
    timings["report"] = time.perf_counter() - began
    report["timings"].update(timings)
    analysis.timings.update(timings)
    write_json(written["report"], report)
    return written
