"""Quality control of a scanned part (paper Section 5.5, issue 11): a measurement sheet of its
primitives and their relations, optionally against a nominal (a mesh, aligned without an
initial pose), with tolerances and ISO 14253-1 decisions. See docs/inspect.md.

Modules: :mod:`.fit` (least-squares fits and their covariance), :mod:`.measure` (per region
and per pair features), :mod:`.sheet` (one measured part), :mod:`.tolerances` (ISO 2768 tables,
the TOML file, decisions), :mod:`.align` (registration, deviations), :mod:`.compare` (features
against the nominal), :mod:`.report` (``inspect.json`` and the files beside it).
"""

from __future__ import annotations

import numpy as np

from .report import INSPECT_SCHEMA_VERSION, build_document, judge, sheet_rows, write_outputs
from .sheet import Sheet, measure_part
from .tolerances import Tolerances, read_tolerances

__all__ = [
    "INSPECT_SCHEMA_VERSION",
    "Sheet",
    "Tolerances",
    "inspect_part",
    "inspect_sheets",
    "load_nominal",
    "measure_part",
    "read_tolerances",
    "summary_fields",
]


def _surface_band(tolerances: Tolerances, nominal: Sheet) -> float:
    """+- band of the deviation map: the TOML's ``surface_band``, else the ISO 2768-1
    linear tolerance of the nominal's bounding-box diagonal."""
    from .tolerances import linear_tolerance

    if tolerances.surface_band is not None:
        return float(tolerances.surface_band)
    size = float(np.linalg.norm(np.ptp(nominal.mesh.vertices, axis=0)))
    return linear_tolerance(min(size, 3999.0), tolerances.linear_class)


def load_nominal(path):
    """The nominal of ``--nominal PATH``: a golden part's measured :class:`Sheet` for an
    ``inspect.json`` (with its ``surface_sample.npz``), the exact primitives of a STEP file
    (``.step``, ``.stp``; the optional extra ``curvhist[step]``), else the mesh the file
    holds."""
    from pathlib import Path

    from .step import is_step, read_step

    if Path(path).suffix.lower() == ".json":
        from .golden import read_golden

        return read_golden(path)
    if is_step(path):
        if not Path(path).is_file():
            from ..errors import MeshError

            raise MeshError(f"nominal not found: {path}")
        return read_step(path)
    from ..mesh import load

    return load(path)


def summary_fields(document: dict) -> dict:
    """The stable per-part fields of an inspection (for batch tables): ``verdict``,
    ``features`` (judged), ``failed``, ``undecided``, ``alignment_rms`` (None without a
    nominal), ``max_surface_deviation`` (largest |p1|, |p99| of the per-vertex deviations,
    None without a nominal) and ``missing`` (nominal features not found)."""
    rows = document["features"]
    surface = document.get("surface") or {}
    quantiles = surface.get("quantiles") or {}
    return {
        "verdict": document["verdict"],
        "features": sum(row["decision"] in ("pass", "fail", "undecided") for row in rows),
        "failed": sum(row["decision"] == "fail" for row in rows),
        "undecided": sum(row["decision"] == "undecided" for row in rows),
        "alignment_rms": (document.get("alignment") or {}).get("rms"),
        "max_surface_deviation": max(abs(v) for v in quantiles.values()) if quantiles else None,
        "missing": len(document.get("missing") or []),
    }


def _scan_files(scan: Sheet, document: dict, title, vertices=None, deviation=None) -> dict:
    """The files written beside ``inspect.json``: ``inspect.html``, the surface sample that
    lets this output serve as a golden nominal and, with a nominal, ``deviations.ply``
    (``vertices`` in the nominal's frame, their ``deviation``)."""
    from .golden import SAMPLE_FILE, surface_sample, write_sample
    from .html import write_inspection_html

    sample = surface_sample(scan)
    faces = np.asarray(scan.mesh.faces)
    shown = np.asarray(scan.mesh.vertices) if vertices is None else vertices
    files = {
        "inspect.html": lambda path: write_inspection_html(
            path, document, shown, faces, scan.labels, deviation, title or "scan"
        ),
        SAMPLE_FILE: lambda path: write_sample(path, sample),
    }
    if deviation is not None:
        files["deviations.ply"] = lambda path: _write_deviations(
            path, shown, faces, deviation, document
        )
    return files


def _write_deviations(path, vertices, faces, deviation, document) -> None:
    """``deviations.ply``: per-vertex ``deviation`` and a diverging colour (2 x band)."""
    from ..io import write_ply
    from .compare import diverging_colours

    colours = diverging_colours(deviation, document["surface"]["band"])
    props = {"deviation": deviation.astype(np.float32)}
    props |= {name: colours[:, i] for i, name in enumerate(("red", "green", "blue"))}
    write_ply(path, vertices, faces, vertex_properties=props)


def inspect_part(
    scan_mesh,
    nominal_mesh=None,
    tolerances: Tolerances | None = None,
    out_dir=None,
    *,
    scan_labels=None,
    nominal_labels=None,
    title=None,
    scan_analysis=None,
    nominal_cache=None,
):
    """Measure ``scan_mesh``; against ``nominal_mesh`` when given (a mesh, or a measured
    :class:`Sheet` such as a golden part's from :func:`load_nominal`). Returns the
    ``inspect.json`` document (and writes it with its files into ``out_dir`` when given).
    ``scan_labels``, ``nominal_labels``: per-face regions instead of the segmentation;
    ``title``: the scan's name in ``inspect.html``; ``scan_analysis``: the
    :func:`curvhist.analyze` result of ``scan_mesh``, whose regions and primitives are then
    used instead of segmenting again; ``nominal_cache``: a folder where the measured nominal
    mesh is kept and read back by later runs (:mod:`.cache`)."""
    tolerances = tolerances or Tolerances()
    scan = measure_part(
        scan_mesh, scan_labels, analysis=scan_analysis, features=nominal_mesh is None
    )
    if nominal_mesh is None:
        rows = sheet_rows(scan, tolerances)
        document = build_document(scan, rows, tolerances)
        if out_dir is not None:
            write_outputs(out_dir, document, scan.labels, _scan_files(scan, document, title))
        return document
    if isinstance(nominal_mesh, Sheet):
        return inspect_sheets(scan, nominal_mesh, tolerances, out_dir, title=title)
    if nominal_cache is not None:
        from .cache import cached_nominal

        nominal = cached_nominal(nominal_mesh, nominal_labels, nominal_cache)
    else:
        nominal = measure_part(nominal_mesh, nominal_labels, nominal=True)
    return inspect_sheets(scan, nominal, tolerances, out_dir, title=title)


def inspect_sheets(
    scan: Sheet, nominal: Sheet, tolerances: Tolerances, out_dir=None, *, title=None
):
    """A measured scan against a measured nominal (the second half of :func:`inspect_part`;
    a nominal measured once serves many scans)."""
    from .align import Surface, align
    from .compare import (
        extra_regions,
        feature_rows,
        match_regions,
        region_deviation_stats,
    )
    from .datum import datum_alignment
    from .sheet import _timed

    nominal_mesh, timings = nominal.mesh, scan.timings
    if nominal.surface is None:  # built once per nominal: a batch inspects many scans on it
        nominal.surface = _timed(timings, "nominal_surface", Surface, nominal_mesh)
    surface = nominal.surface
    alignment = _timed(timings, "align", align, scan, nominal, surface)
    aligned = alignment.apply(np.asarray(scan.mesh.vertices, float))
    deviation, nearest_face = _timed(timings, "deviations", surface.closest, aligned)
    match = _timed(timings, "compare", match_regions, scan, nominal, nearest_face)
    datums = _timed(
        timings,
        "datum_alignment",
        datum_alignment,
        scan,
        nominal,
        match,
        alignment.transform,
        surface,
        tolerances.datums or None,
    )
    rows, missing = _timed(timings, "compare", feature_rows, scan, nominal, match)
    rows = [judge(row, tolerances) for row in rows]
    band = _surface_band(tolerances, nominal)
    sections = {
        "alignment": alignment.to_dict(),
        "datum_alignment": datums,
        "nominal": {
            "vertices": nominal_mesh.vertex_count,
            "faces": nominal_mesh.face_count,
            "regions": len(nominal.regions),
            "timings": nominal.timings,
        },
        "region_matches": [{"nominal": k, "scan": v} for k, v in sorted(match.items())],
        "missing": missing,
        "extra": extra_regions(scan, match),
        "surface": {
            "band": band,
            "band_source": "tolerance file"
            if tolerances.surface_band
            else "ISO 2768-1 of the nominal's bounding-box diagonal",
            "mean": float(deviation.mean()),
            "std": float(deviation.std()),
            "quantiles": dict(
                zip(("p1", "p50", "p99"), np.quantile(deviation, [0.01, 0.5, 0.99]).tolist())
            ),
            "outside_share": float(np.mean(np.abs(deviation) > band)),
            "regions": region_deviation_stats(scan.region_index(), deviation, band),
        },
    }
    document = build_document(scan, rows, tolerances, **sections)
    if out_dir is not None:
        files = _scan_files(scan, document, title, aligned, deviation)
        write_outputs(out_dir, document, scan.labels, files)
    return document
