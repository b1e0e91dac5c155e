"""A golden part as the nominal: the ``inspect.json`` of a known-good part and the surface sample
written beside it (``surface_sample.npz``).

The golden part's fitted primitives are its nominal surface: a scan vertex's deviation is its
signed distance to the primitive of the nearest sampled golden vertex, and the golden features'
measured values are the nominals. Nothing of the golden mesh is needed; the sample (region
vertices at least two rings inside their region, their vertex normals, their labels; at most
:data:`SAMPLE_POINTS`) gives the alignment its points.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import MeshError
from .fit import Fit, signed_distance
from .measure import BORDER_RINGS, RegionMeasure
from .regions import query_workers, sorted_unique
from .sheet import Sheet

SAMPLE_FILE = "surface_sample.npz"
#: Points of the golden sample at most (a per-region stride; every region keeps at least
#: MIN_REGION_POINTS, so that a small chamfer still anchors the alignment).
SAMPLE_POINTS = 40000
MIN_REGION_POINTS = 100


def surface_sample(sheet: Sheet) -> dict:
    """``{"points", "normals", "labels"}`` of the measured regions' interior vertices."""
    mesh = sheet.mesh
    normals = np.asarray(mesh.vertex_normals())
    index = sheet.region_index()
    chosen = {k: index.interior(k, BORDER_RINGS)[0] for k in sorted(sheet.regions)}
    total = sum(len(ids) for ids in chosen.values())
    stride = max(1, math.ceil(total / SAMPLE_POINTS))
    ids, labels = [], []
    for label, region_ids in chosen.items():
        step = max(1, min(stride, len(region_ids) // MIN_REGION_POINTS))
        ids.append(region_ids[::step])
        labels.append(np.full(len(ids[-1]), label, np.int32))
    ids = np.concatenate(ids) if ids else np.zeros(0, int)
    return {
        "points": np.asarray(mesh.vertices, float)[ids],
        "normals": normals[ids].astype(float),
        "labels": np.concatenate(labels) if labels else np.zeros(0, np.int32),
    }


def write_sample(path, sample: dict) -> None:
    with open(path, "wb") as handle:
        np.savez_compressed(handle, **sample)


@dataclass
class SampleMesh:
    """What the comparison reads of a nominal mesh, for a golden part: its sampled vertices,
    the golden mesh's counts and mean edge length."""

    vertices: np.ndarray
    vertex_count: int
    face_count: int
    mean_edge_length: float


class PrimitiveSurface:
    """The golden part's nominal surface for nearest-point queries: the nearest sample point
    picks the region, the distance is to that region's fitted primitive (signed outward)."""

    def __init__(self, points, normals, labels, regions: dict):
        from scipy.spatial import cKDTree

        self.vertices, self.normals, self.labels = points, normals, labels
        self.tree = cKDTree(points)
        #: No bound on the nearest-sample search of the alignment's pose scores (a sample
        #: has no edges to bound its spacing by).
        self.reach = np.inf
        self.regions = regions
        self.signs = {
            k: _outward_sign(r, points[labels == k], normals[labels == k])
            for k, r in regions.items()
        }

    def closest(self, points: np.ndarray):
        """(signed distance, index of the nearest sample point) of every point."""
        _, nearest = self.tree.query(points, workers=query_workers(len(points)))
        distance = np.empty(len(points))
        owner = self.labels[nearest]
        for label in sorted_unique(owner):
            rows = owner == label
            region = self.regions[int(label)]
            distance[rows] = self.signs[int(label)] * signed_distance(
                region.type, region.fit.params, points[rows]
            )
        return distance, nearest


def _outward_sign(region, points, normals) -> float:
    """+1 when the primitive's signed distance grows along the golden part's outward
    normals, else -1 (a hole's radius grows into the material)."""
    if len(points) == 0:
        return 1.0
    step = 1e-3 * max(region.length, 1.0)
    params = region.fit.params
    grow = signed_distance(region.type, params, points + step * normals)
    grow -= signed_distance(region.type, params, points)
    return 1.0 if float(np.mean(grow)) >= 0 else -1.0


def _params(raw: dict) -> dict:
    return {k: (np.asarray(v, float) if isinstance(v, list) else v) for k, v in raw.items()}


def _region(row: dict, points: np.ndarray) -> RegionMeasure:
    fit = Fit(
        row["type"], _params(row["params"]), None, None, row["fit_sigma"], row["point_count"], None
    )
    return RegionMeasure(
        int(row["label"]),
        row["type"],
        fit,
        float(row["area"]),
        points,
        float(row["length"]),
        float(row["width"]),
        float(row.get("noise_sigma") or 0.0),
        dict(row.get("form", {})),
        int(row.get("interior_rings", BORDER_RINGS)),
    )


def read_golden(path) -> Sheet:
    """The measured golden part of an ``inspect.json`` (and its ``surface_sample.npz``)."""
    path = Path(path)
    try:
        document = json.loads(path.read_text())
        regions_rows, feature_rows = document["regions"], document["features"]
    except FileNotFoundError:
        raise MeshError(f"golden nominal not found: {path}") from None
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError) as error:
        raise MeshError(f"{path}: not an inspect.json ({error})") from None
    sample_path = path.parent / SAMPLE_FILE
    try:
        with np.load(sample_path) as data:
            points, normals = data["points"], data["normals"]
            labels = data["labels"].astype(np.int64)
    except FileNotFoundError:
        raise MeshError(f"golden nominal: {SAMPLE_FILE} missing beside {path}") from None
    except (OSError, ValueError, KeyError) as error:
        raise MeshError(f"golden nominal: cannot read {sample_path}: {error}") from None
    regions = {int(r["label"]): _region(r, points[labels == r["label"]]) for r in regions_rows}
    keep = np.isin(labels, list(regions))
    points, normals, labels = points[keep], normals[keep], labels[keep]
    if len(points) < 10:
        raise MeshError(f"golden nominal {path}: no measured region to compare with")
    features = [_feature(row, regions) for row in feature_rows]
    mesh_info = document.get("mesh", {})
    mesh = SampleMesh(
        points,
        int(mesh_info.get("vertices", len(points))),
        int(mesh_info.get("faces", 0)),
        float(mesh_info.get("mean_edge_length") or _spacing(points)),
    )
    sheet = Sheet(mesh, labels, regions, {}, [f for f in features if f], 0.0)
    sheet.noise_sigma = float(document.get("noise_sigma") or 0.0)
    sheet.surface = PrimitiveSurface(points, normals, labels, regions)
    return sheet


def _feature(row: dict, regions: dict) -> dict | None:
    """A golden feature as the nominal of a comparison (its measured value is the nominal)."""
    try:
        measures = tuple(regions[int(label)] for label in row["regions"])
    except KeyError:
        return None
    if row.get("measured") is None:
        return None
    return {
        "kind": row["kind"],
        "iso1101": row.get("iso1101", row["kind"]),
        "region_measures": measures,
        "measured": float(row["measured"]),
        "length": float(row.get("length") or 0.0),
        "U": float(row.get("U") or 0.0),
        "border_only": bool(row.get("border_only")),
    }


def _spacing(points: np.ndarray) -> float:
    from scipy.spatial import cKDTree

    distance, _ = cKDTree(points).query(points[:: max(1, len(points) // 2000)], k=2)
    return float(np.median(distance[:, 1]))
