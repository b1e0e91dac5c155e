"""Score a predicted segmentation (and its primitives and noise) against ground truth.

The metrics and the prediction format are those of the synthetic benchmark's README
(``data/synthetic/README.md``, "Prediction format and metrics"); the first metric is the paper's
(Section 5.2, Table 2: the share of submeshes that contain only one primitive).

A prediction is one integer label per face (equal value = same region, negative = unassigned)
and, optionally, a ``pred.json`` with a type, parameters and a noise estimate per region. Every
measure is area-weighted with the face areas of the *clean* mesh, so that a prediction made on a
noisy variant is scored on the same areas as one made on the clean mesh.

Ground truth comes in two formats, both read by :func:`load_ground_truth`:

* synthetic parts: ``NAME.gt.json`` + ``NAME.labels.npy`` (CAD face id per face) + ``NAME.ply``;
  the scoring unit is the *group* (CAD faces on the very same surface merged, README) unless
  ``unit="cad_face"``;
* real labelled meshes (``labelled_mesh/``): PLY face property ``segment`` + the sidecar
  ``NAME.segments.json``; the unit is the segment (one B-rep face).

Conventions (README, resolved where it is silent):

* *GT unit* = group, CAD face or segment; units without area are not counted.
* *Region* = the faces sharing one non-negative predicted label. Regions under
  ``min_region_fraction`` (0.1 %) of the total mesh area are *ignored* by the one-primitive
  fraction, the region count, precision and the Hoover noise count; they still take part in
  the matching (a tiny GT unit can be recovered by a tiny region) and in Hoover instances.
* Unassigned faces (negative label) belong to no region: they lower recall, IoU and coverage
  but are never counted as a region.
* Hoover et al. (1996) instances are classified in their order: correct detections first, so
  a unit that has a correct detection is not also counted as over-segmented (and a region
  that is a correct detection not as under-segmented). The README's literal wording would
  call a plane covered to 90 % by one region plus a one-face sliver "over-segmented".

Everything is vectorised: the region x unit contingency table is built once from the face
pairs (``np.unique`` on combined keys + ``np.bincount``), as a sparse list of non-zero cells,
and the Hungarian matching runs on at most U^2 candidate regions (sparse above a size
limit). On 2M faces and 500 units: 0.2 s with 3000 regions, 1.1 s with one region per face.
"""

from __future__ import annotations

import argparse
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

#: Primitive types of the README, in the order of the confusion matrix rows.
TYPES = ("plane", "cylinder", "cone", "sphere", "torus", "other")
#: Real labelled meshes: PLY face property ``primitive`` codes (MANIFEST.md, "Conventions").
PRIMITIVE_CODES = {0: "plane", 1: "cylinder", 2: "cone", 3: "sphere", 4: "torus"}

#: README defaults: regions under 0.1 % of the area ignored, >= 95 % inside one unit, IoU >= 0.5
#: for a match, Hoover tolerance T = 0.8.
MIN_REGION_FRACTION = 0.001
PURITY = 0.95
IOU_THRESHOLD = 0.5
HOOVER_THRESHOLD = 0.8

_SLACK = 1e-12  # relative slack on ">=" thresholds, so that an exact 95 % is not lost to rounding


# ---- ground truth ---------------------------------------------------------------------------


@dataclass
class GroundTruth:
    """Per-face ground-truth units of one mesh, with their types and parameters.

    Attributes
    ----------
    labels : (F,) int64
        Unit index per face, ``0..len(units)-1``; -1 = face in no unit.
    face_areas : (F,) float64
        Face areas of the clean mesh (mesh units squared), used for every variant.
    units : list of dict
        One per unit index: ``id`` (group id, CAD face id or segment id of the source),
        ``type`` (one of :data:`TYPES`), ``params`` (README parameter names, vectors unit
        length), ``area``; synthetic groups also keep ``face_ids`` (their CAD faces).
    unit : str
        ``"group"``, ``"cad_face"``, ``"segment"`` (real labelled meshes) or ``"label"``.
    vertices : (V, 3) float64 or None
        Clean mesh vertices; needed for the plane distance and cone radius errors.
    faces : (F, 3) int64 or None
    mean_edge_length : float
        Of the clean mesh (NaN when unknown); the unit of ``noise_sigma_units = "mean_edge"``.
    variants : list of dict
        Synthetic noise variants (``file``, ``sigma`` in mm, ...); empty for real meshes.
    variant : dict or None
        The variant named by the ground-truth path (``NAME.noise0.15.ply``), if any.
    cad_faces : list of dict
        Synthetic ``primitives`` (per CAD face); needed for per-face noise of striped variants.
    name, source : str
    """

    labels: np.ndarray
    face_areas: np.ndarray
    units: list[dict]
    unit: str = "label"
    vertices: np.ndarray | None = None
    faces: np.ndarray | None = None
    mean_edge_length: float = math.nan
    variants: list[dict] = field(default_factory=list)
    variant: dict | None = None
    cad_faces: list[dict] = field(default_factory=list)
    name: str = ""
    source: str = ""

    @classmethod
    def from_arrays(
        cls,
        labels,
        *,
        vertices=None,
        faces=None,
        face_areas=None,
        units: list[dict] | None = None,
        unit: str = "label",
        name: str = "",
        mean_edge: float | None = None,
    ) -> GroundTruth:
        """Ground truth from arrays: ``labels`` (F,) int unit index per face (-1 = none).

        Face areas are taken from ``face_areas`` or computed from ``vertices`` (V, 3) and
        ``faces`` (F, 3). ``units`` (optional, one dict per unit index) give ``type`` and
        ``params``; missing entries are type ``other``. ``mean_edge`` (mesh units) defaults to
        the mean edge length of the mesh.
        """
        labels = np.asarray(labels)
        if labels.ndim != 1 or not np.issubdtype(labels.dtype, np.integer):
            raise ValueError(f"ground-truth labels must be a 1-D integer array, got {labels.dtype}")
        labels = np.where(labels < 0, -1, labels).astype(np.int64)
        if (vertices is None) != (faces is None):
            raise ValueError("give both vertices and faces, or neither")
        if vertices is not None:
            vertices = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
            faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
            if len(faces) != len(labels):
                raise ValueError(f"{len(labels)} ground-truth labels for {len(faces)} faces")
        if face_areas is None:
            if vertices is None:
                raise ValueError("give face_areas or vertices and faces")
            face_areas = triangle_areas(vertices, faces)
        face_areas = np.asarray(face_areas, dtype=np.float64)
        if face_areas.shape != labels.shape:
            raise ValueError(f"{len(face_areas)} face areas for {len(labels)} faces")
        count = max(int(labels.max()) + 1 if len(labels) else 0, len(units or []))
        unit_areas = np.bincount(labels[labels >= 0], face_areas[labels >= 0], minlength=count)
        given = list(units or [])
        given += [{} for _ in range(count - len(given))]
        normalized = []
        for index, (entry, area) in enumerate(zip(given, unit_areas)):
            kind = str(entry.get("type", "other")).lower()
            normalized.append(
                {
                    **entry,
                    "id": entry.get("id", index),
                    "type": kind if kind in TYPES else "other",
                    "params": dict(entry.get("params", {})),
                    "area": float(area),
                }
            )
        if mean_edge is None:
            mean_edge = mean_edge_length(vertices, faces) if vertices is not None else math.nan
        return cls(
            labels=labels,
            face_areas=face_areas,
            units=normalized,
            unit=unit,
            vertices=vertices,
            faces=faces,
            mean_edge_length=float(mean_edge),
            name=name,
        )

    @property
    def face_count(self) -> int:
        return len(self.labels)

    @property
    def unit_count(self) -> int:
        """Units with positive area: the "GT primitive count" of the metrics."""
        return int(np.count_nonzero(self.unit_areas > 0))

    @property
    def unit_areas(self) -> np.ndarray:
        """(U,) float64 area of each unit."""
        inside = self.labels >= 0
        return np.bincount(self.labels[inside], self.face_areas[inside], minlength=len(self.units))

    def find_variant(self, variant: str | None) -> dict | None:
        """The variant entry named ``variant``: file name, ``noise0.15``, ``0.15s`` or a path.

        ``None`` gives the variant named by the ground-truth path (or None). Raises ValueError
        for a name that matches no variant.
        """
        if variant is None:
            return self.variant
        name = Path(str(variant)).name
        wanted = {name, f"{self.name}.{name}.ply", f"{self.name}.noise{name}.ply"}
        for entry in self.variants:
            if entry.get("file") in wanted:
                return entry
        known = ", ".join(str(v.get("file")) for v in self.variants) or "none"
        raise ValueError(f"unknown variant {variant!r} of {self.name or 'the part'}: {known}")


def triangle_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F,) float64 areas of triangles ``faces`` (F, 3) over ``vertices`` (V, 3)."""
    corners = np.asarray(vertices, dtype=np.float64)[np.asarray(faces, dtype=np.int64)]
    cross = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    return 0.5 * np.linalg.norm(cross, axis=1)


def mean_edge_length(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Mean length of the distinct (undirected) edges of a triangle mesh."""
    faces = np.asarray(faces, dtype=np.int64)
    if len(faces) == 0:
        return math.nan
    edges = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    keys = np.unique(edges[:, 0] * (int(faces.max()) + 1) + edges[:, 1])
    a, b = np.divmod(keys, int(faces.max()) + 1)
    vertices = np.asarray(vertices, dtype=np.float64)
    return float(np.linalg.norm(vertices[a] - vertices[b], axis=1).mean())


def load_ground_truth(path: str | os.PathLike, *, unit: str = "group") -> GroundTruth:
    """Read ground truth of the synthetic benchmark or of a real labelled mesh.

    ``path`` may be, for a synthetic part ``NAME``: the prefix ``.../NAME``, ``NAME.gt.json``,
    ``NAME.labels.npy``, ``NAME.ply`` or a variant ``NAME.noise0.15.ply`` (which also selects
    that variant for noise scoring); for a real labelled mesh: ``NAME.ply`` (with face
    property ``segment``) or ``NAME.segments.json``, the other file beside it.

    ``unit`` (synthetic only): ``"group"`` (default, the README's scoring unit: CAD faces on the
    same surface merged) or ``"cad_face"``. Real meshes are always scored per segment.

    Areas are those of the clean mesh ``NAME.ply`` for every variant (README). Raises
    ValueError (or :class:`curvhist.MeshError`, a ValueError) for missing or inconsistent
    files.
    """
    if unit not in ("group", "cad_face"):
        raise ValueError(f"unit must be 'group' or 'cad_face', got {unit!r}")
    path = Path(path)
    text = str(path)
    for suffix in (".gt.json", ".labels.npy", ".segments.json"):
        if text.endswith(suffix):
            prefix = Path(text[: -len(suffix)])
            break
    else:
        prefix = path.with_suffix("") if path.suffix.lower() == ".ply" else path
    variant_file = None
    if not Path(f"{prefix}.gt.json").is_file() and path.suffix.lower() == ".ply":
        # NAME.noise0.15.ply -> NAME
        stem = prefix.name.split(".", 1)
        if len(stem) == 2 and Path(f"{prefix.parent / stem[0]}.gt.json").is_file():
            variant_file, prefix = path.name, prefix.parent / stem[0]
    if Path(f"{prefix}.gt.json").is_file():
        truth = _load_synthetic(prefix, unit)
        if variant_file is not None and variant_file != f"{truth.name}.ply":
            truth.variant = truth.find_variant(variant_file)
        return truth
    if Path(f"{prefix}.segments.json").is_file():
        return _load_labelled_mesh(prefix)
    raise ValueError(
        f"no ground truth at {path}: expected {prefix.name}.gt.json (synthetic) or "
        f"{prefix.name}.segments.json + {prefix.name}.ply (labelled mesh)"
    )


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ValueError(f"cannot read {path.name}: {error}".splitlines()[0]) from None


def _read_mesh(path: Path):
    from .io import read_mesh_file

    return read_mesh_file(path)


def _load_synthetic(prefix: Path, unit: str) -> GroundTruth:
    info = _read_json(Path(f"{prefix}.gt.json"))
    name = info.get("name", prefix.name)
    folder = prefix.parent
    mesh_path = folder / info.get("mesh_file", f"{prefix.name}.ply")
    mesh = _read_mesh(mesh_path)
    labels_path = folder / info.get("labels_file", f"{prefix.name}.labels.npy")
    cad_labels = _load_labels(labels_path, "ground-truth labels")
    if len(cad_labels) != len(mesh.faces):
        raise ValueError(
            f"{labels_path.name} has {len(cad_labels)} labels but {mesh_path.name} has "
            f"{len(mesh.faces)} faces"
        )
    primitives = info.get("primitives", [])
    if cad_labels.size and (cad_labels.max() >= len(primitives)):
        raise ValueError(
            f"{labels_path.name}: label {int(cad_labels.max())} but only {len(primitives)} "
            "primitives in the json"
        )
    if unit == "group":
        groups = info.get("groups", [])
        position = {int(g["group"]): i for i, g in enumerate(groups)}
        to_unit = np.array([position[int(p["group"])] for p in primitives] + [-1], np.int64)
        units = groups
    else:
        to_unit = np.append(np.arange(len(primitives), dtype=np.int64), -1)
        units = primitives
    labels = to_unit[np.where(cad_labels < 0, -1, cad_labels)]
    units = [{**u, "id": u.get("group", u.get("id"))} for u in units]
    truth = GroundTruth.from_arrays(
        labels,
        vertices=mesh.vertices,
        faces=mesh.faces,
        units=units,
        unit=unit,
        name=name,
        mean_edge=info.get("mesh", {}).get("mean_edge_length"),
    )
    truth.variants = list(info.get("variants", []))
    truth.cad_faces = primitives
    truth.source = str(prefix)
    return truth


def _load_labelled_mesh(prefix: Path) -> GroundTruth:
    sidecar = _read_json(Path(f"{prefix}.segments.json"))
    mesh_path = Path(f"{prefix}.ply")
    mesh = _read_mesh(mesh_path)
    if "segment" not in mesh.face_attributes:
        raise ValueError(f"{mesh_path.name} has no per-face property 'segment'")
    segments = sidecar.get("segments", []) if isinstance(sidecar, dict) else list(sidecar)
    labels = np.asarray(mesh.face_attributes["segment"]).astype(np.int64)
    if labels.size and labels.max() >= len(segments):
        raise ValueError(
            f"{mesh_path.name}: segment {int(labels.max())} but {len(segments)} segments "
            "in the sidecar"
        )
    codes = mesh.face_attributes.get("primitive")
    face_code = {}
    if codes is not None:
        inside = labels >= 0
        first = np.unique(labels[inside], return_index=True)
        face_code = dict(zip(first[0].tolist(), np.asarray(codes)[inside][first[1]].tolist()))
    units = []
    for index, segment in enumerate(segments):
        kind = _segment_type(segment, face_code.get(index))
        units.append(
            {
                "id": segment.get("id", index),
                "type": kind,
                "params": _segment_params(kind, segment),
                "source_type": segment.get("type"),
            }
        )
    truth = GroundTruth.from_arrays(
        labels,
        vertices=mesh.vertices,
        faces=mesh.faces,
        units=units,
        unit="segment",
        name=prefix.name,
    )
    truth.source = str(prefix)
    return truth


def _segment_type(segment: dict, code: int | None) -> str:
    name = str(segment.get("type", "")).lower()
    if name in TYPES:
        return name
    if not name and "type_code" in segment:
        return PRIMITIVE_CODES.get(int(segment["type_code"]), "other")
    if not name and code is not None:
        return PRIMITIVE_CODES.get(int(code), "other")
    return "other"


def _unit(vector) -> list[float]:
    vector = np.asarray(vector, dtype=np.float64)
    return (vector / np.linalg.norm(vector)).tolist()


def _segment_params(kind: str, s: dict) -> dict:
    """Sidecar parameters (OCC or ABC field names) renamed to the README's."""
    axis = s.get("axis", s.get("z_axis"))
    center = s.get("center", s.get("location"))
    try:
        if kind == "plane":
            normal = _unit(s.get("normal", s.get("z_axis")))
            point = [float(x) for x in s["location"]]
            return {"normal": normal, "offset": float(np.dot(normal, point)), "point": point}
        if kind == "cylinder":
            return {"axis": _unit(axis), "point": list(s["location"]), "radius": s["radius"]}
        if kind == "cone":
            half = float(s.get("semi_angle_rad", s.get("angle", s.get("half_angle"))))
            axis = _unit(axis)
            apex = s.get("apex")
            if apex is None:  # ABC: base circle at `location` with `radius`
                apex = np.asarray(s["location"]) - s["radius"] / math.tan(half) * np.asarray(axis)
                apex = apex.tolist()
            return {"apex": list(apex), "axis": axis, "half_angle": half}
        if kind == "sphere":
            return {"center": list(center), "radius": s["radius"]}
        if kind == "torus":
            return {
                "center": list(center),
                "axis": _unit(axis),
                "major_radius": s.get("major_radius", s.get("max_radius")),
                "minor_radius": s.get("minor_radius", s.get("min_radius")),
            }
    except (KeyError, TypeError, ValueError, ZeroDivisionError):
        return {}
    return {}


def _load_labels(path: Path, what: str = "labels") -> np.ndarray:
    if path.suffix.lower() != ".npy":
        raise ValueError(f"{what} {path} is not a .npy file")
    try:
        labels = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as error:
        raise ValueError(f"cannot read {what} {path}: {error}".splitlines()[0]) from None
    return _as_labels(labels, f"{what} {Path(path).name}")


def _as_labels(labels, what: str = "predicted labels") -> np.ndarray:
    labels = np.asarray(labels)
    if labels.ndim != 1:
        raise ValueError(f"{what} must be one integer per face, got shape {labels.shape}")
    if np.issubdtype(labels.dtype, np.integer) or labels.dtype == bool:
        return labels.astype(np.int64)
    if np.issubdtype(labels.dtype, np.floating) and np.all(np.isfinite(labels)):
        if np.all(labels == np.round(labels)):
            return labels.astype(np.int64)
    raise ValueError(f"{what} must be integers, got dtype {labels.dtype}")


# ---- segmentation scores --------------------------------------------------------------------


@dataclass
class SegmentationScore:
    """Scores of one predicted segmentation against ground truth (README metrics).

    Attributes
    ----------
    unit : str
        The GT unit ("group", "cad_face", "segment", "label").
    gt_count : int
        GT units with positive area (the denominator of recall and mean IoU).
    gt_count_min_area : int
        GT units with at least ``min_region_fraction`` of the total area: the like-for-like
        count to compare ``region_count`` with (real CAD meshes have many tiny faces).
    region_count : int
        Predicted regions with at least ``min_region_fraction`` (0.1 %) of the total area: the
        paper's submesh count (Table 1 "R.", Table 2 "Total").
    region_count_all : int
        All predicted regions (distinct non-negative labels), tiny ones included.
    one_primitive_count, one_primitive_fraction : int, float
        Counted regions with >= ``purity`` (95 %) of their area inside one GT unit, and their
        share of ``region_count`` (the paper's metric, Table 2 "O.P." and "in %").
    mean_iou : float
        Hungarian matching (maximum total area IoU, one region per unit) of regions to units;
        IoU averaged over the GT units, unmatched units counting 0.
    true_positives : int
        Matched pairs with IoU >= ``iou_threshold`` (0.5).
    precision, recall, f1 : float
        precision = true positives among counted regions / ``region_count``;
        recall = ``true_positives`` / ``gt_count``; F1 their harmonic mean (0 when undefined).
    correct_detections, over_segmented, under_segmented, missed, noise : int
        Hoover et al. instances at tolerance T (0.8). ``over_segmented`` counts GT units split
        into >= 2 regions each >= T inside the unit, together covering >= T of it;
        ``under_segmented`` counts regions holding >= T of each of >= 2 units which make up
        >= T of the region; ``missed`` units and ``noise`` regions (counted regions only) are in
        no instance. Correct detections (>= T both ways) take precedence.
    unassigned_area_fraction : float
        Share of the total area on faces with a negative label.
    matched_regions, matched_units, matched_iou : (M,) arrays
        The Hungarian pairs with IoU > 0: region label, unit index, IoU.
    settings : dict
        The thresholds used.
    """

    unit: str
    gt_count: int
    gt_count_min_area: int
    region_count: int
    region_count_all: int
    one_primitive_count: int
    one_primitive_fraction: float
    mean_iou: float
    true_positives: int
    precision: float
    recall: float
    f1: float
    correct_detections: int
    over_segmented: int
    under_segmented: int
    missed: int
    noise: int
    unassigned_area_fraction: float
    matched_regions: np.ndarray
    matched_units: np.ndarray
    matched_iou: np.ndarray
    settings: dict

    def to_dict(self, include_matches: bool = False) -> dict:
        """Plain-Python dict (JSON-ready); the match arrays only with ``include_matches``."""
        out = {
            name: getattr(self, name)
            for name in self.__dataclass_fields__
            if not name.startswith("matched_")
        }
        if include_matches:
            out["matches"] = [
                {"region": int(r), "unit": int(u), "iou": float(i)}
                for r, u, i in zip(self.matched_regions, self.matched_units, self.matched_iou)
            ]
        return _json_safe(out)


@dataclass
class _Contingency:
    """Non-zero cells of the region x unit area table, sorted by (region, unit)."""

    region_labels: np.ndarray  # (R,) distinct predicted labels
    region_areas: np.ndarray  # (R,)
    unit_areas: np.ndarray  # (U,)
    rows: np.ndarray  # (nnz,) region index
    cols: np.ndarray  # (nnz,) unit index
    overlap: np.ndarray  # (nnz,) shared area
    total_area: float
    unassigned_area: float


def _contingency(labels: np.ndarray, gt: GroundTruth, areas: np.ndarray) -> _Contingency:
    assigned = labels >= 0
    region_labels, region_of = np.unique(labels[assigned], return_inverse=True)
    region_of = region_of.reshape(-1)
    region_areas = np.bincount(region_of, areas[assigned], minlength=len(region_labels))
    units = len(gt.units)
    inside = gt.labels >= 0
    unit_areas = np.bincount(gt.labels[inside], areas[inside], minlength=units)
    both = gt.labels[assigned] >= 0
    keys = region_of[both] * max(units, 1) + gt.labels[assigned][both]
    cells, cell_of = np.unique(keys, return_inverse=True)
    overlap = np.bincount(cell_of.reshape(-1), areas[assigned][both], minlength=len(cells))
    rows, cols = np.divmod(cells, max(units, 1))
    return _Contingency(
        region_labels,
        region_areas,
        unit_areas,
        rows,
        cols,
        overlap,
        float(areas.sum()),
        float(areas[~assigned].sum()),
    )


def _at_least(value: np.ndarray, fraction: float, of: np.ndarray) -> np.ndarray:
    return value >= fraction * of * (1.0 - _SLACK)


def _hungarian(
    table: _Contingency, iou: np.ndarray, dense_limit: int = 4_000_000
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Maximum-total-IoU one-to-one matching; returns (region index, unit index, IoU).

    Only each unit's ``U`` best regions can be in an optimal matching (the others can always
    be swapped for a free better one), so at most ``U^2`` candidate regions remain. Up to
    ``dense_limit`` candidate x unit cells, scipy's ``linear_sum_assignment`` solves the dense
    problem; above (e.g. one region per face), the sparse ``min_weight_full_bipartite_matching``
    on the non-zero cells, with a private dummy region of IoU 0 per unit so that a full
    matching of the units exists, and cost ``2 - IoU`` (never 0, which sparse storage drops).
    Both are exact.
    """
    # scipy imports here: the command line builds this module's parser for every command.
    from scipy.optimize import linear_sum_assignment
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import min_weight_full_bipartite_matching

    empty = np.zeros(0, np.int64)
    if len(iou) == 0:
        return empty, empty, np.zeros(0)
    unit_total = len(table.unit_areas)
    order = np.lexsort((-iou, table.cols))
    sorted_cols = table.cols[order]
    starts = np.searchsorted(sorted_cols, sorted_cols, side="left")
    keep = order[np.arange(len(order)) - starts < unit_total]
    candidates, row_in = np.unique(table.rows[keep], return_inverse=True)
    row_in = row_in.reshape(-1)
    if len(candidates) * unit_total <= dense_limit:
        dense = np.zeros((len(candidates), unit_total))
        dense[row_in, table.cols[keep]] = iou[keep]
        rows, cols = linear_sum_assignment(dense, maximize=True)
        values = dense[rows, cols]
        positive = values > 0
        return candidates[rows[positive]], cols[positive].astype(np.int64), values[positive]
    dummies = np.arange(unit_total)
    cost = coo_matrix(
        (
            np.concatenate([2.0 - iou[keep], np.full(unit_total, 2.0)]),
            (
                np.concatenate([table.cols[keep], dummies]),
                np.concatenate([row_in, len(candidates) + dummies]),
            ),
        ),
        shape=(unit_total, len(candidates) + unit_total),
    ).tocsr()
    units, columns = min_weight_full_bipartite_matching(cost)
    real = columns < len(candidates)
    units, columns = units[real], columns[real]
    values = 2.0 - np.asarray(cost[units, columns]).reshape(-1)
    positive = values > 0
    return candidates[columns[positive]], units[positive].astype(np.int64), values[positive]


def score_segmentation(
    pred_labels,
    gt: GroundTruth,
    *,
    face_areas=None,
    min_region_fraction: float = MIN_REGION_FRACTION,
    purity: float = PURITY,
    iou_threshold: float = IOU_THRESHOLD,
    hoover_threshold: float = HOOVER_THRESHOLD,
) -> SegmentationScore:
    """Score predicted region labels against the GT units (README "Prediction format and metrics").

    Parameters
    ----------
    pred_labels : (F,) int
        One label per face in the GT mesh's face order; equal value = same region, negative =
        unassigned. Any integer values (they need not be contiguous).
    gt : GroundTruth
    face_areas : (F,) float, optional
        Areas to weight faces with; default ``gt.face_areas`` (the clean mesh's, README).
    min_region_fraction : float, default 0.001
        Regions below this share of the total area are ignored by the one-primitive fraction,
        the region count, precision and the noise count. Raising it ignores more slivers.
    purity : float, default 0.95
        Share of a region's area that must lie in one unit for it to be "one primitive" (paper
        Table 2, README). Lowering it forgives more bleeding across edges.
    iou_threshold : float, default 0.5
        IoU from which a matched pair is a true positive.
    hoover_threshold : float in (0.5, 1], default 0.8
        Hoover et al.'s overlap tolerance T; lowering it finds more over/under-segmentations.

    Raises ValueError when the label count differs from the face count, labels are not
    integers, or the ground truth has no area.
    """
    labels = _as_labels(pred_labels)
    if len(labels) != gt.face_count:
        raise ValueError(
            f"{len(labels)} predicted labels for {gt.face_count} faces of "
            f"{gt.name or 'the ground-truth mesh'}"
        )
    if not 0.5 < hoover_threshold <= 1.0:
        raise ValueError(f"hoover_threshold must be in (0.5, 1], got {hoover_threshold}")
    areas = gt.face_areas if face_areas is None else np.asarray(face_areas, dtype=np.float64)
    if areas.shape != labels.shape:
        raise ValueError(f"{len(areas)} face areas for {len(labels)} faces")
    table = _contingency(labels, gt, areas)
    present = table.unit_areas > 0
    gt_count = int(np.count_nonzero(present))
    if table.total_area <= 0 or gt_count == 0:
        raise ValueError(f"ground truth {gt.name or '(unnamed)'} has no labelled area")
    rows, cols, overlap = table.rows, table.cols, table.overlap
    region_area, unit_area = table.region_areas, table.unit_areas
    region_total = len(table.region_labels)

    # (a) the paper's one-primitive fraction on regions >= 0.1 % of the area
    counted = _at_least(region_area, min_region_fraction, table.total_area)
    best = np.zeros(region_total)
    if len(overlap):
        starts = np.flatnonzero(np.r_[True, rows[1:] != rows[:-1]])
        best[rows[starts]] = np.maximum.reduceat(overlap, starts)
    pure = counted & _at_least(best, purity, region_area) & (region_area > 0)
    region_count = int(np.count_nonzero(counted))
    one_primitive = int(np.count_nonzero(pure))

    # (b) Hungarian matching on area IoU
    iou = overlap / np.maximum(region_area[rows] + unit_area[cols] - overlap, 1e-300)
    match_rows, match_cols, match_iou = _hungarian(table, iou)
    unit_iou = np.zeros(len(unit_area))
    unit_iou[match_cols] = match_iou
    hit = match_iou >= iou_threshold * (1.0 - _SLACK)
    true_positives = int(np.count_nonzero(hit))
    precision = _ratio(np.count_nonzero(hit & counted[match_rows]), region_count)
    recall = _ratio(true_positives, gt_count)
    f1 = _ratio(2 * precision * recall, precision + recall)

    # (c) Hoover et al. instances at tolerance T
    t = hoover_threshold
    in_unit = _at_least(overlap, t, region_area[rows])  # region >= T inside the unit
    covers = _at_least(overlap, t, unit_area[cols])  # unit >= T inside the region
    correct = in_unit & covers
    correct_region = np.zeros(region_total, bool)
    correct_unit = np.zeros(len(unit_area), bool)
    correct_region[rows[correct]] = True
    correct_unit[cols[correct]] = True
    pieces = np.bincount(cols[in_unit], minlength=len(unit_area))
    piece_area = np.bincount(cols[in_unit], overlap[in_unit], minlength=len(unit_area))
    over = (pieces >= 2) & _at_least(piece_area, t, unit_area) & ~correct_unit & present
    parts = np.bincount(rows[covers], minlength=region_total)
    part_area = np.bincount(rows[covers], overlap[covers], minlength=region_total)
    under = (parts >= 2) & _at_least(part_area, t, region_area) & ~correct_region
    over_member = np.zeros(region_total, bool)
    over_member[rows[in_unit & over[cols]]] = True
    under_member = np.zeros(len(unit_area), bool)
    under_member[cols[covers & under[rows]]] = True
    missed = present & ~correct_unit & ~over & ~under_member
    noise = counted & ~correct_region & ~over_member & ~under

    return SegmentationScore(
        unit=gt.unit,
        gt_count=gt_count,
        gt_count_min_area=int(
            np.count_nonzero(_at_least(unit_area, min_region_fraction, table.total_area))
        ),
        region_count=region_count,
        region_count_all=region_total,
        one_primitive_count=one_primitive,
        one_primitive_fraction=_ratio(one_primitive, region_count),
        mean_iou=float(unit_iou[present].sum() / gt_count),
        true_positives=true_positives,
        precision=precision,
        recall=recall,
        f1=f1,
        correct_detections=int(np.count_nonzero(correct)),
        over_segmented=int(np.count_nonzero(over)),
        under_segmented=int(np.count_nonzero(under)),
        missed=int(np.count_nonzero(missed)),
        noise=int(np.count_nonzero(noise)),
        unassigned_area_fraction=table.unassigned_area / table.total_area,
        matched_regions=table.region_labels[match_rows],
        matched_units=match_cols.astype(np.int64),
        matched_iou=match_iou,
        settings={
            "min_region_fraction": min_region_fraction,
            "purity": purity,
            "iou_threshold": iou_threshold,
            "hoover_threshold": hoover_threshold,
        },
    )


def _ratio(numerator, denominator) -> float:
    return float(numerator) / float(denominator) if denominator else 0.0


# ---- primitive types, parameters and noise --------------------------------------------------


def _vector(params: dict, key: str) -> np.ndarray:
    value = np.asarray(params[key], dtype=np.float64).reshape(-1)
    if value.shape != (3,) or not np.all(np.isfinite(value)):
        raise ValueError(f"{key} is not a finite 3-vector")
    return value


def _direction(params: dict, key: str) -> np.ndarray:
    value = _vector(params, key)
    norm = np.linalg.norm(value)
    if norm == 0:
        raise ValueError(f"{key} is the zero vector")
    return value / norm


def _scalar(params: dict, key: str) -> float:
    value = float(params[key])
    if not math.isfinite(value):
        raise ValueError(f"{key} is not finite")
    return value


def _angle_deg(a: np.ndarray, b: np.ndarray, *, signed: bool) -> float:
    """Angle between unit vectors; ``signed=False`` compares lines (|cos|), 0..90 deg."""
    dot = float(np.dot(a, b))
    sine = float(np.linalg.norm(np.cross(a, b)))
    return math.degrees(math.atan2(sine, dot if signed else abs(dot)))


def _line_distance(point: np.ndarray, origin: np.ndarray, axis: np.ndarray) -> float:
    offset = point - origin
    return float(np.linalg.norm(offset - np.dot(offset, axis) * axis))


def _relative(estimate: float, truth: float) -> float:
    return abs(estimate - truth) / abs(truth) if truth else math.nan


def _plane_params(params: dict) -> tuple[np.ndarray, float]:
    raw = _vector(params, "normal")
    norm = np.linalg.norm(raw)
    if norm == 0:
        raise ValueError("normal is the zero vector")
    if "offset" in params:
        return raw / norm, _scalar(params, "offset") / norm
    return raw / norm, float(np.dot(raw / norm, _vector(params, "point")))


def _half_angle(params: dict) -> float:
    if "half_angle" in params:
        return _scalar(params, "half_angle")
    return math.radians(_scalar(params, "half_angle_deg"))


def parameter_errors(kind: str, pred: dict, truth: dict, points: np.ndarray | None) -> dict:
    """Errors of predicted parameters ``pred`` against GT ``truth`` of one primitive ``kind``.

    ``points`` (n, 3): the clean-mesh vertices of the GT unit (for the plane's mean distance,
    the cone's radius at the region's mean height and the axis point nearest the face); None
    skips those. Angles in degrees, distances in mesh units, relative errors as fractions
    (README "parameter errors"):

    * plane: ``normal_angle_deg`` (sign-free: a plane is the same with either normal),
      ``mean_distance`` of the GT face vertices to the predicted plane;
    * cylinder: ``radius_rel_error``, ``axis_angle_deg`` (sign-free), ``axis_distance`` (of the
      GT axis point nearest the face centroid to the predicted axis);
    * sphere: ``radius_rel_error``, ``center_distance``;
    * cone: ``radius_rel_error`` at the GT face's mean height, ``half_angle_error_deg``,
      ``axis_angle_deg`` (signed: the axis points from the apex into the cone),
      ``apex_distance``;
    * torus: ``major_radius_rel_error``, ``minor_radius_rel_error``, ``axis_angle_deg``
      (sign-free), ``center_distance``.

    Raises KeyError or ValueError when a parameter is missing or malformed.
    """
    centroid = points.mean(axis=0) if points is not None and len(points) else None
    if kind == "plane":
        normal, offset = _plane_params(pred)
        true_normal, _ = _plane_params(truth)
        out = {"normal_angle_deg": _angle_deg(normal, true_normal, signed=False)}
        if points is not None and len(points):
            out["mean_distance"] = float(np.abs(points @ normal - offset).mean())
        return out
    if kind == "cylinder":
        axis, true_axis = _direction(pred, "axis"), _direction(truth, "axis")
        true_point = _vector(truth, "point")
        if centroid is not None:
            true_point = true_point + np.dot(centroid - true_point, true_axis) * true_axis
        return {
            "radius_rel_error": _relative(_scalar(pred, "radius"), _scalar(truth, "radius")),
            "axis_angle_deg": _angle_deg(axis, true_axis, signed=False),
            "axis_distance": _line_distance(true_point, _vector(pred, "point"), axis),
        }
    if kind == "sphere":
        return {
            "radius_rel_error": _relative(_scalar(pred, "radius"), _scalar(truth, "radius")),
            "center_distance": float(
                np.linalg.norm(_vector(pred, "center") - _vector(truth, "center"))
            ),
        }
    if kind == "cone":
        apex, true_apex = _vector(pred, "apex"), _vector(truth, "apex")
        axis, true_axis = _direction(pred, "axis"), _direction(truth, "axis")
        half, true_half = _half_angle(pred), _half_angle(truth)
        out = {
            "half_angle_error_deg": abs(math.degrees(half - true_half)),
            "axis_angle_deg": _angle_deg(axis, true_axis, signed=True),
            "apex_distance": float(np.linalg.norm(apex - true_apex)),
        }
        if centroid is not None:
            true_radius = float(np.dot(centroid - true_apex, true_axis)) * math.tan(true_half)
            radius = float(np.dot(centroid - apex, axis)) * math.tan(half)
            out["radius_rel_error"] = _relative(radius, true_radius)
        return out
    if kind == "torus":
        return {
            "major_radius_rel_error": _relative(
                _scalar(pred, "major_radius"), _scalar(truth, "major_radius")
            ),
            "minor_radius_rel_error": _relative(
                _scalar(pred, "minor_radius"), _scalar(truth, "minor_radius")
            ),
            "axis_angle_deg": _angle_deg(
                _direction(pred, "axis"), _direction(truth, "axis"), signed=False
            ),
            "center_distance": float(
                np.linalg.norm(_vector(pred, "center") - _vector(truth, "center"))
            ),
        }
    return {}


def _sigma_mm(value, units: str, mean_edge: float) -> float:
    value = float(value)
    if units == "mean_edge":
        return value * mean_edge
    if units in ("mm", "mesh", "absolute"):
        return value
    raise ValueError(f"noise_sigma_units must be 'mm' or 'mean_edge', got {units!r}")


def score_noise(sigma_est: float, variant: dict, mean_edge: float, *, units: str = "mm") -> dict:
    """Error of a noise estimate against a synthetic variant (README "noise").

    ``sigma_est`` is the std of the normal displacement, in mm (``units="mm"``) or in multiples
    of the clean mesh's mean edge length (``units="mean_edge"``). Returns ``sigma_est`` and
    ``sigma`` in mm, ``abs_error`` (mm), ``rel_error`` (abs / sigma; NaN for the noise-free
    variant) and ``error_over_mean_edge`` (abs / mean edge length).
    """
    estimate = _sigma_mm(sigma_est, units, mean_edge)
    sigma = float(variant["sigma"])
    error = abs(estimate - sigma)
    return {
        "variant": variant.get("file"),
        "sigma_est": estimate,
        "sigma": sigma,
        "abs_error": error,
        "rel_error": error / sigma if sigma > 0 else math.nan,
        "error_over_mean_edge": error / mean_edge if mean_edge > 0 else math.nan,
    }


def _unit_sigmas(gt: GroundTruth, variant: dict) -> np.ndarray:
    """(U,) the noise sigma (mm) on each GT unit: per CAD face for striped variants."""
    sigmas = np.full(len(gt.units), float(variant["sigma"]))
    per_face = variant.get("sigma_per_primitive")
    if per_face is None or not gt.cad_faces:
        return sigmas
    per_face = np.asarray(per_face, dtype=np.float64)
    for index, unit in enumerate(gt.units):
        ids = unit.get("face_ids", [unit.get("id")])
        if any(i is None or not 0 <= int(i) < len(per_face) for i in ids):
            continue
        weights = np.array([float(gt.cad_faces[int(i)].get("area", 1.0)) for i in ids])
        values = per_face[np.asarray(ids, dtype=np.int64)]
        sigmas[index] = math.sqrt(float(np.sum(weights * values**2) / np.sum(weights)))
    return sigmas


def _summary(values: list[float]) -> dict:
    finite = np.asarray([v for v in values if v is not None and math.isfinite(v)])
    if not len(finite):
        return {"count": 0, "mean": math.nan, "median": math.nan, "max": math.nan}
    return {
        "count": int(len(finite)),
        "mean": float(finite.mean()),
        "median": float(np.median(finite)),
        "max": float(finite.max()),
    }


def _unit_points(gt: GroundTruth, units: np.ndarray) -> dict[int, np.ndarray]:
    """Clean-mesh vertices of each of ``units`` (one argsort of the faces, no face loop)."""
    if gt.vertices is None or gt.faces is None or not len(units):
        return {}
    order = np.argsort(gt.labels, kind="stable")
    bounds = np.searchsorted(gt.labels[order], [units, units + 1])
    return {
        int(u): gt.vertices[np.unique(gt.faces[order[lo:hi]])]
        for u, lo, hi in zip(units, bounds[0], bounds[1])
    }


def score_primitives(
    pred_regions: list[dict],
    pred_labels,
    gt: GroundTruth,
    *,
    score: SegmentationScore | None = None,
    noise_sigma: float | None = None,
    noise_sigma_units: str = "mm",
    variant: dict | None = None,
) -> dict:
    """Type accuracy, confusion matrix, parameter and noise errors (README metrics).

    ``pred_regions`` are the ``regions`` of ``pred.json``: dicts with ``label`` (the region's
    value in ``pred_labels``), ``type``, ``params`` (README names) and optionally
    ``noise_sigma``. Types and parameters are judged on the Hungarian pairs of
    :func:`score_segmentation` (``score``, computed if not given) with IoU >= its threshold:

    * ``type_accuracy``: share of those pairs whose predicted type equals the GT type; a region
      missing from ``pred_regions`` has type ``"none"``;
    * ``confusion``: counts, ``rows`` = GT types, ``columns`` = predicted types (+ "none");
    * ``parameter_errors``: per type, for pairs of the right type, ``count`` and per error
      (see :func:`parameter_errors`) ``mean``/``median``/``max``; ``pairs`` lists each pair
      with its errors or the ``reason`` they could not be computed;
    * ``noise`` (when ``noise_sigma`` and ``variant`` are given): :func:`score_noise`;
      ``region_noise``: |sigma_est - sigma| (mm) of the regions' own ``noise_sigma`` against the
      sigma on their matched unit (per CAD face for the striped variant).
    """
    labels = _as_labels(pred_labels)
    if score is None:
        score = score_segmentation(labels, gt)
    by_label: dict[int, dict] = {}
    for region in pred_regions:
        if "label" not in region:
            raise ValueError("a pred.json region has no 'label'")
        label = int(region["label"])
        if label in by_label:
            raise ValueError(f"pred.json lists region label {label} twice")
        by_label[label] = region
    threshold = score.settings["iou_threshold"] * (1.0 - _SLACK)
    hit = score.matched_iou >= threshold
    pairs_rows, pairs_units = score.matched_regions[hit], score.matched_units[hit]
    points = _unit_points(gt, pairs_units)
    columns = [*TYPES, "none"]
    confusion = np.zeros((len(TYPES), len(columns)), np.int64)
    errors: dict[str, dict[str, list[float]]] = {}
    pairs = []
    correct = 0
    sigmas = _unit_sigmas(gt, variant) if variant is not None else None
    region_noise = []
    for label, unit_index, iou in zip(pairs_rows, pairs_units, score.matched_iou[hit]):
        truth = gt.units[int(unit_index)]
        region = by_label.get(int(label), {})
        kind = str(region.get("type", "none")).lower()
        kind = kind if kind in columns else "other"
        confusion[TYPES.index(truth["type"]), columns.index(kind)] += 1
        pair = {"region": int(label), "unit": truth["id"], "iou": float(iou)}
        pair.update(gt_type=truth["type"], type=kind)
        if kind == truth["type"]:
            correct += 1
            try:
                found = parameter_errors(
                    kind,
                    dict(region.get("params", {})),
                    truth["params"],
                    points.get(int(unit_index)),
                )
            except (KeyError, TypeError, ValueError) as error:
                pair["reason"] = f"parameters not comparable: {error}"
            else:
                pair["errors"] = found
                for name, value in found.items():
                    errors.setdefault(kind, {}).setdefault(name, []).append(value)
        if sigmas is not None and region.get("noise_sigma") is not None:
            units = region.get("noise_sigma_units", noise_sigma_units)
            estimate = _sigma_mm(region["noise_sigma"], units, gt.mean_edge_length)
            region_noise.append(abs(estimate - sigmas[int(unit_index)]))
        pairs.append(pair)
    result = {
        "matched_pairs": len(pairs),
        "typed_regions": len(by_label),
        "type_accuracy": _ratio(correct, len(pairs)) if pairs else math.nan,
        "confusion": {"rows": list(TYPES), "columns": columns, "matrix": confusion.tolist()},
        "parameter_errors": {
            kind: {
                "count": len(next(iter(values.values()))),
                **{name: _summary(v) for name, v in values.items()},
            }
            for kind, values in errors.items()
        },
        "pairs": pairs,
    }
    if noise_sigma is not None and variant is not None:
        result["noise"] = score_noise(
            noise_sigma, variant, gt.mean_edge_length, units=noise_sigma_units
        )
    if region_noise:
        result["region_noise"] = {"abs_error": _summary(region_noise)}
    return _json_safe(result)


# ---- files and the command line -------------------------------------------------------------


def evaluate_files(
    labels_npy: str | os.PathLike,
    gt_prefix: str | os.PathLike,
    pred_json: str | os.PathLike | None = None,
    variant: str | None = None,
    *,
    unit: str = "group",
) -> dict:
    """Score ``labels.npy`` (and ``pred.json``) against ground truth ``gt_prefix``.

    ``gt_prefix`` is anything :func:`load_ground_truth` accepts; ``variant`` names the noise
    variant the prediction was made on (``noise0.15``, ``0.15s``, a file name), default the one
    named by ``gt_prefix``. Returns a JSON-ready dict with ``ground_truth``, ``segmentation``
    (:meth:`SegmentationScore.to_dict`), and, with ``pred_json``, ``primitives``
    (:func:`score_primitives`) and ``noise``. Raises ValueError on bad input, e.g. a label
    count that differs from the face count.
    """
    gt = load_ground_truth(gt_prefix, unit=unit)
    labels = _load_labels(Path(labels_npy), "predicted labels")
    if len(labels) != gt.face_count:
        raise ValueError(
            f"{Path(labels_npy).name} has {len(labels)} labels but the ground-truth mesh "
            f"{gt.name} has {gt.face_count} faces"
        )
    chosen = gt.find_variant(variant)
    score = score_segmentation(labels, gt)
    result: dict[str, Any] = {
        "ground_truth": {
            "name": gt.name,
            "source": gt.source,
            "unit": gt.unit,
            "units": gt.unit_count,
            "faces": gt.face_count,
            "variant": None if chosen is None else chosen.get("file"),
        },
        "prediction": {"labels": str(labels_npy), "pred_json": None},
        "segmentation": score.to_dict(),
    }
    if pred_json is None:
        return result
    pred = _read_json(Path(pred_json))
    if not isinstance(pred, dict):
        raise ValueError(f"{Path(pred_json).name}: expected a JSON object with 'regions'")
    result["prediction"]["pred_json"] = str(pred_json)
    regions = pred.get("regions", [])
    if not isinstance(regions, list) or not all(isinstance(r, dict) for r in regions):
        raise ValueError(f"{Path(pred_json).name}: 'regions' must be a list of objects")
    units = pred.get("noise_sigma_units", "mm")
    primitives = score_primitives(
        regions,
        labels,
        gt,
        score=score,
        noise_sigma=pred.get("noise_sigma"),
        noise_sigma_units=units,
        variant=chosen,
    )
    noise = primitives.pop("noise", None)
    if noise is None and pred.get("noise_sigma") is not None:
        sigma = _sigma_mm(pred["noise_sigma"], units, gt.mean_edge_length)
        noise = {"sigma_est": sigma, "reason": "no ground-truth noise variant: pass --variant"}
    result["primitives"] = primitives
    result["noise"] = noise
    return result


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``curvhist evaluate PRED GT``."""
    parser.add_argument(
        "prediction",
        metavar="PRED",
        help="prediction folder with labels.npy (and optional pred.json), or a labels .npy file",
    )
    parser.add_argument(
        "ground_truth",
        metavar="GT",
        help="synthetic part: NAME, NAME.gt.json, NAME.ply or NAME.noise<s>.ply; "
        "labelled mesh: NAME.ply with a NAME.segments.json beside it",
    )
    parser.add_argument(
        "--pred-json", metavar="JSON", help="types/params/noise (default PRED/pred.json if present)"
    )
    parser.add_argument(
        "--variant",
        help="noise variant the prediction was made on (e.g. noise0.15, noise0.15s), to score "
        "noise_sigma (default: the variant named by GT)",
    )
    parser.add_argument(
        "--unit",
        choices=("group", "cad_face"),
        default="group",
        help="synthetic scoring unit (default group, the README's)",
    )
    parser.add_argument("--json", action="store_true", help="print the scores as JSON")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run ``curvhist evaluate``; prints a summary (or JSON) and returns 0."""
    prediction = Path(args.prediction)
    pred_json = getattr(args, "pred_json", None)
    if prediction.is_dir():
        labels = prediction / "labels.npy"
        if not labels.is_file():
            raise ValueError(f"prediction folder {prediction} has no labels.npy")
        if pred_json is None and (prediction / "pred.json").is_file():
            pred_json = prediction / "pred.json"
    elif prediction.is_file():
        labels = prediction
    else:
        raise ValueError(f"prediction not found: {prediction}")
    result = evaluate_files(
        labels,
        args.ground_truth,
        pred_json,
        getattr(args, "variant", None),
        unit=getattr(args, "unit", "group"),
    )
    if getattr(args, "json", False):
        print(json.dumps(result, indent=1, allow_nan=False))
    else:
        print(format_evaluation(result))
    return 0


def format_evaluation(result: dict) -> str:
    """Human summary of an :func:`evaluate_files` result."""
    gt, seg = result["ground_truth"], result["segmentation"]
    unit = {"group": "groups", "cad_face": "CAD faces", "segment": "segments"}.get(
        gt["unit"], "units"
    )
    variant = f", variant {gt['variant']}" if gt.get("variant") else ""
    pct = "{:.1%}".format
    lines = [
        f"ground truth  {gt['name']}: {gt['units']} {unit}, {gt['faces']} faces{variant}",
        f"regions       {seg['region_count']} (>= 0.1 % of the area; {seg['region_count_all']} "
        f"in all) vs {seg['gt_count_min_area']} GT {unit} >= 0.1 % ({seg['gt_count']} in "
        f"all); unassigned area "
        f"{pct(seg['unassigned_area_fraction'])}",
        f"one-primitive {seg['one_primitive_count']}/{seg['region_count']} = "
        f"{pct(seg['one_primitive_fraction'])} (>= 95 % of the area in one GT unit)",
        f"matching      mean IoU {seg['mean_iou']:.3f}, precision {seg['precision']:.3f}, "
        f"recall {seg['recall']:.3f}, F1 {seg['f1']:.3f} ({seg['true_positives']} pairs "
        "with IoU >= 0.5)",
        f"Hoover T=0.8  {seg['correct_detections']} correct, {seg['over_segmented']} over-, "
        f"{seg['under_segmented']} under-segmented, {seg['missed']} missed, "
        f"{seg['noise']} noise",
    ]
    primitives = result.get("primitives")
    if primitives:
        accuracy = primitives["type_accuracy"]
        shown = "n/a" if accuracy is None else pct(accuracy)
        lines.append(f"types         accuracy {shown} on {primitives['matched_pairs']} pairs")
        for kind, errors in primitives["parameter_errors"].items():
            parts = ", ".join(
                f"{name} {stats['median']:.3g}"
                for name, stats in errors.items()
                if isinstance(stats, dict) and stats.get("median") is not None
            )
            lines.append(f"  {kind:<11} ({errors['count']}) median {parts}")
    noise = result.get("noise")
    if noise:
        if "reason" in noise:
            lines.append(f"noise         sigma_est {noise['sigma_est']:.4g} mm: {noise['reason']}")
        else:
            relative = "n/a" if noise["rel_error"] is None else pct(noise["rel_error"])
            lines.append(
                f"noise         sigma_est {noise['sigma_est']:.4g} vs {noise['sigma']:.4g} mm: "
                f"error {noise['abs_error']:.3g} mm ({relative}, "
                f"{noise['error_over_mean_edge']:.3g} x mean edge)"
            )
    return "\n".join(lines)


def _json_safe(value):
    """numpy scalars/arrays to Python, NaN and inf to None (strict JSON)."""
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return _json_safe(value.tolist())
    if isinstance(value, (np.integer, np.bool_)):
        return value.item()
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return value if math.isfinite(value) else None
    return value
