"""The report's output files other than the pages: ``report.json`` (and any JSON document),
``labels.npy``, ``segments.ply``, ``curvature.npz`` (or ``.ply``) and ``histograms.png``.

Every file goes through a temporary name and is renamed once complete (:func:`atomic_path`),
so a failure never leaves a half-written file.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from ..io import atomic_path, write_ply
from ..jsonsafe import field_of, json_safe
from ..plots import save_histogram_figure
from .style import label_colours, type_codes


def dumps(document: dict) -> str:
    """``document`` as strict, indented JSON."""
    return json.dumps(json_safe(document), indent=2)


def write_json(path: str | os.PathLike, document: dict) -> None:
    with atomic_path(path) as temporary:
        temporary.write_text(dumps(document) + "\n")


def curvature_arrays(result) -> dict[str, np.ndarray]:
    """The per-vertex fields of ``result.curvature`` by their names in ``curvature.npz``."""
    curv = result.curvature
    return {
        "kmin": curv.kmin,
        "kmax": curv.kmax,
        "mean": curv.mean,
        "gauss": curv.gauss,
        "dmin": curv.dmin,
        "dmax": curv.dmax,
        "normals": curv.normals,
    }


def write_curvature(path: str | os.PathLike, result) -> None:
    """Per-vertex curvature to ``.npz`` (all fields) or ``.ply`` (scalars as vertex properties).

    The ``.npz`` is not compressed: curvature of a scan is noise to zlib (4% smaller at 1M
    triangles, for 1.8 s instead of 0.1 s)."""
    path = Path(path)
    arrays = curvature_arrays(result)
    if path.suffix.lower() == ".npz":
        with atomic_path(path) as temporary:
            with open(temporary, "wb") as stream:
                np.savez(stream, mean_edge_length=result.curvature.mean_edge_length, **arrays)
    elif path.suffix.lower() == ".ply":
        scalars = {name: arrays[name] for name in ("kmin", "kmax", "mean", "gauss")}
        write_ply(path, result.mesh.vertices, result.mesh.faces, vertex_properties=scalars)
    else:
        raise ValueError(f"curvature output must end in .npz or .ply, got {path.name}")


def write_label_array(path: str | os.PathLike, labels: np.ndarray) -> None:
    """``labels`` to a ``.npy`` file, atomically."""
    with atomic_path(path) as temporary, open(temporary, "wb") as stream:
        np.save(stream, labels)


def write_labels(result, regions: list[dict], out_dir: Path) -> dict[str, Path]:
    """``labels.npy`` (per face int32) and ``segments.ply`` (per-face ``red green blue`` of the
    region, ``label`` int and ``type`` char code of
    :data:`~curvhist.primitive_types.PRIMITIVE_TYPES`)."""
    labels = np.asarray(field_of(result.segmentation, "labels")).astype(np.int32)
    paths = {"labels": out_dir / "labels.npy", "segments": out_dir / "segments.ply"}
    write_label_array(paths["labels"], labels)
    size = int(labels.max(initial=-1)) + 1
    palette = label_colours(np.arange(-1, size))  # row 0: the grey of label -1
    colours = palette[np.maximum(labels, -1) + 1]
    write_ply(
        paths["segments"],
        result.mesh.vertices,
        result.mesh.faces,
        face_properties={
            "red": colours[:, 0],
            "green": colours[:, 1],
            "blue": colours[:, 2],
            "label": labels,
            "type": type_codes(regions, labels),
        },
    )
    return paths


def write_histogram_png(path: Path, result, driver: str | None, thresholds: list[float]):
    """``histograms.png``: every histogram of ``result``, the segmentation's thresholds on the
    histogram of the curvature it thresholded (``driver``)."""
    save_histogram_figure(
        result.histograms,
        path,
        title=Path(result.mesh.source or "mesh").name,
        thresholds={driver: thresholds} if driver else None,
    )
