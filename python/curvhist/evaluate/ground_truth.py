"""Ground truth: the per-face units of a synthetic part or of a real labelled mesh, with their
types and parameters (:func:`load_ground_truth`)."""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import MeshError
from ..geometry import mean_edge_length, triangle_areas
from ..io import read_mesh_file
from ..labels import read_labels
from ..primitive_types import PRIMITIVE_CODES, PRIMITIVE_TYPES, type_or_other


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
        ``type`` (one of :data:`~curvhist.primitive_types.PRIMITIVE_TYPES`), ``params`` (README
        parameter names, vectors unit length), ``area``; synthetic groups also keep
        ``face_ids`` (their CAD faces).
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
            normalized.append(
                {
                    **entry,
                    "id": entry.get("id", index),
                    "type": type_or_other(entry.get("type", "other")),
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


def load_ground_truth(path: str | os.PathLike, *, unit: str = "group") -> GroundTruth:
    """Read ground truth of the synthetic benchmark or of a real labelled mesh.

    ``path`` may be, for a synthetic part ``NAME``: the prefix ``.../NAME``, ``NAME.gt.json``,
    ``NAME.labels.npy``, ``NAME.ply`` or a variant ``NAME.noise0.15.ply`` (which also selects
    that variant for noise scoring); for a real labelled mesh: ``NAME.ply`` (with face
    property ``segment``) or ``NAME.segments.json``, the other file beside it.

    ``unit`` (synthetic only): ``"group"`` (default, the README's scoring unit: CAD faces on the
    same surface merged) or ``"cad_face"``. Real meshes are always scored per segment.

    Areas are those of the clean mesh ``NAME.ply`` for every variant (README). Raises
    :class:`curvhist.MeshError` (a ValueError) for missing, unreadable or inconsistent files,
    ValueError for a bad ``unit``.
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
    raise MeshError(
        f"no ground truth at {path}: expected {prefix.name}.gt.json (synthetic) or "
        f"{prefix.name}.segments.json + {prefix.name}.ply (labelled mesh)"
    )


def read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise MeshError(f"cannot read {path.name}: {error}".splitlines()[0]) from None


def _load_synthetic(prefix: Path, unit: str) -> GroundTruth:
    info = read_json(Path(f"{prefix}.gt.json"))
    name = info.get("name", prefix.name)
    folder = prefix.parent
    mesh_path = folder / info.get("mesh_file", f"{prefix.name}.ply")
    mesh = read_mesh_file(mesh_path)
    labels_path = folder / info.get("labels_file", f"{prefix.name}.labels.npy")
    cad_labels = read_npy_labels(labels_path, "ground-truth labels")
    if len(cad_labels) != len(mesh.faces):
        raise MeshError(
            f"{labels_path.name} has {len(cad_labels)} labels but {mesh_path.name} has "
            f"{len(mesh.faces)} faces"
        )
    primitives = info.get("primitives", [])
    if cad_labels.size and (cad_labels.max() >= len(primitives)):
        raise MeshError(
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
    sidecar = read_json(Path(f"{prefix}.segments.json"))
    mesh_path = Path(f"{prefix}.ply")
    mesh = read_mesh_file(mesh_path)
    if "segment" not in mesh.face_attributes:
        raise MeshError(f"{mesh_path.name} has no per-face property 'segment'")
    segments = sidecar.get("segments", []) if isinstance(sidecar, dict) else list(sidecar)
    labels = np.asarray(mesh.face_attributes["segment"]).astype(np.int64)
    if labels.size and labels.max() >= len(segments):
        raise MeshError(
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
    if name in PRIMITIVE_TYPES:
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


def read_npy_labels(path: Path, what: str = "labels") -> np.ndarray:
    """One integer label per face from a ``.npy`` file (:func:`curvhist.labels.read_labels`),
    refusing any other file type."""
    if path.suffix.lower() != ".npy":
        raise MeshError(f"{what} {path} is not a .npy file")
    return read_labels(path, what=what)
