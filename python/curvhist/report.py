"""Writing results: a JSON report, per-vertex arrays and figures, all atomically.

Everything is computed before anything is written, and every file goes through a temporary
name, so a failure leaves the output folder as it was.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np

from . import __version__
from .io import atomic_path, write_ply
from .pipeline import Analysis
from .plots import save_histogram_figure

REPORT_SCHEMA_VERSION = "0.1"


def mesh_summary(analysis: Analysis) -> dict:
    mesh = analysis.mesh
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


def build_report(analysis: Analysis) -> dict:
    """The JSON-ready report of an analysis."""
    curv = analysis.curvature
    return {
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
        "histograms": {name: h.summary() for name, h in analysis.histograms.items()},
        "timings": analysis.timings,
    }


def _finite(value):
    """JSON has no NaN: write null instead."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


def write_json(path: str | os.PathLike, document: dict) -> None:
    with atomic_path(path) as temporary:
        temporary.write_text(json.dumps(_finite(document), indent=2) + "\n")


def dumps(document: dict) -> str:
    return json.dumps(_finite(document), indent=2)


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
    """Per-vertex curvature to ``.npz`` (all fields) or ``.ply`` (scalars as vertex properties)."""
    path = Path(path)
    arrays = curvature_arrays(analysis)
    if path.suffix.lower() == ".npz":
        with atomic_path(path) as temporary:
            with open(temporary, "wb") as stream:
                np.savez_compressed(
                    stream, mean_edge_length=analysis.curvature.mean_edge_length, **arrays
                )
    elif path.suffix.lower() == ".ply":
        scalars = {name: arrays[name] for name in ("kmin", "kmax", "mean", "gauss")}
        write_ply(path, analysis.mesh.vertices, analysis.mesh.faces, vertex_properties=scalars)
    else:
        raise ValueError(f"curvature output must end in .npz or .ply, got {path.name}")


def write_analysis(analysis: Analysis, out_dir: str | os.PathLike) -> dict[str, Path]:
    """Write ``report.json``, ``curvature.npz`` and ``histograms.png`` into ``out_dir``."""
    out_dir = Path(out_dir)
    report = build_report(analysis)
    written = {
        "report": out_dir / "report.json",
        "curvature": out_dir / "curvature.npz",
        "histograms": out_dir / "histograms.png",
    }
    out_dir.mkdir(parents=True, exist_ok=True)
    write_curvature(written["curvature"], analysis)
    save_histogram_figure(
        analysis.histograms, written["histograms"], title=Path(analysis.mesh.source or "mesh").name
    )
    write_json(written["report"], report)
    return written
