"""The mesh model: validated vertex and face arrays, repairs done at load time, topology."""

from __future__ import annotations

import os
import warnings
from dataclasses import asdict, dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from . import _core
from .errors import MeshError
from .geometry import triangle_areas
from .io import read_mesh_file


@dataclass(frozen=True)
class RepairReport:
    """What loading repaired (counts) and what it found (components, boundary, non-manifold)."""

    welded_vertices: int = 0
    degenerate_faces: int = 0
    duplicate_faces: int = 0
    unreferenced_vertices: int = 0
    flipped_faces: int = 0
    components: int = 0
    closed_components: int = 0
    non_orientable_components: int = 0
    boundary_edges: int = 0
    non_manifold_edges: int = 0

    @property
    def changed_anything(self) -> bool:
        """True when vertices or faces were merged, dropped or flipped."""
        return any(
            (
                self.welded_vertices,
                self.degenerate_faces,
                self.duplicate_faces,
                self.unreferenced_vertices,
                self.flipped_faces,
            )
        )

    def to_dict(self) -> dict[str, int]:
        return asdict(self)

    def describe(self) -> str:
        """One line for users, e.g. 'welded 120 vertices, dropped 4 degenerate faces'."""
        parts = []
        if self.welded_vertices:
            parts.append(f"welded {self.welded_vertices} duplicate vertices")
        if self.degenerate_faces:
            parts.append(f"dropped {self.degenerate_faces} degenerate faces")
        if self.duplicate_faces:
            parts.append(f"dropped {self.duplicate_faces} duplicate faces")
        if self.unreferenced_vertices:
            parts.append(f"dropped {self.unreferenced_vertices} unreferenced vertices")
        if self.flipped_faces:
            parts.append(f"flipped {self.flipped_faces} faces to a consistent orientation")
        if self.non_manifold_edges:
            parts.append(f"{self.non_manifold_edges} non-manifold edges kept")
        if self.non_orientable_components:
            parts.append(f"{self.non_orientable_components} non-orientable components")
        return ", ".join(parts) if parts else "nothing repaired"


class Mesh:
    """A triangle mesh with validated arrays and its topology (built once, in Rust).

    Parameters
    ----------
    vertices : (n, 3) float
        Vertex positions; converted to float64.
    faces : (m, 3) int
        Vertex indices of each triangle; converted to int64.

    Raises :class:`MeshError` for an empty mesh, NaN or infinite coordinates, or indices out
    of range. The arrays are stored read-only: the Rust side holds the same mesh.

    Attributes
    ----------
    vertices : (n, 3) float64
    faces : (m, 3) int64
    repairs : RepairReport
        What :func:`load` repaired (all zeros for a mesh built directly).
    face_origin : (m,) int64 or None
        For each face, the index of the file's face it came from (``None`` when nothing was
        dropped, so faces are in file order).
    face_attributes : dict[str, (m,) array]
        Per-face scalar properties from a PLY file (e.g. ``segment``), in this mesh's face order.
    """

    def __init__(
        self,
        vertices,
        faces,
        *,
        repairs: RepairReport | None = None,
        face_origin=None,
        face_attributes=None,
        source: str | None = None,
        _core_mesh=None,
    ):
        if _core_mesh is None:  # a user's arrays: copy, so later changes to them cannot desync
            vertices = _as_array(vertices, np.float64, "vertices")
            faces = _as_array(faces, np.int64, "faces")
            _core_mesh = _core.CoreMesh(vertices, faces)
        self._core = _core_mesh
        vertices.flags.writeable = False
        faces.flags.writeable = False
        self.vertices = vertices
        self.faces = faces
        self.repairs = repairs or RepairReport()
        self.face_origin = face_origin
        self.face_attributes = face_attributes or {}
        self.source = source

    @property
    def vertex_count(self) -> int:
        return len(self.vertices)

    @property
    def face_count(self) -> int:
        return len(self.faces)

    @cached_property
    def topology(self) -> dict:
        """Edge statistics: ``mean_edge_length``, ``edge_count``, ``boundary_edge_count``,
        ``non_manifold_edge_count``, ``boundary_vertex_count``."""
        return self._core.topology_summary()

    @property
    def mean_edge_length(self) -> float:
        """Mean length of the unique edges: the unit of normalized curvature (Section 3.1.1)."""
        return float(self.topology["mean_edge_length"])

    @cached_property
    def boundary_vertices(self) -> np.ndarray:
        """(n,) bool: vertices on a boundary edge."""
        return self._core.boundary_vertices()

    def vertex_normals(self, weighting: str = "max") -> np.ndarray:
        """(n, 3) unit vertex normals; ``weighting`` is 'max' (Max 1999), 'angle' or 'area'."""
        return self._core.vertex_normals(weighting)

    def face_normals(self) -> np.ndarray:
        """(m, 3) unit face normals (right-hand rule), NaN for zero-area faces."""
        return self._core.face_normals()

    def face_areas(self) -> np.ndarray:
        """(m,) triangle areas (computed once: the arrays are read-only)."""
        return self._face_areas

    @cached_property
    def _face_areas(self) -> np.ndarray:
        areas = triangle_areas(self.vertices, self.faces)
        areas.flags.writeable = False
        return areas

    def __repr__(self) -> str:
        return f"Mesh({self.vertex_count} vertices, {self.face_count} faces)"


def _as_array(values, dtype, what: str) -> np.ndarray:
    try:
        array = np.array(values, dtype=dtype, order="C", copy=True)
    except (TypeError, ValueError, OverflowError) as error:
        raise MeshError(f"{what} cannot be converted to {np.dtype(dtype).name}: {error}") from None
    if array.ndim != 2 or array.shape[1] != 3:
        raise MeshError(f"{what} must have shape (n, 3), got {array.shape}")
    return array


def _worth_warning(report: RepairReport, is_soup: bool) -> bool:
    """Welding a triangle soup (STL) is expected; anything else repaired is worth a warning."""
    if not is_soup:
        return report.changed_anything
    return any((report.degenerate_faces, report.duplicate_faces, report.flipped_faces))


def load(path: str | os.PathLike, *, weld: bool = True, orient: bool = True) -> Mesh:
    """Read a mesh file (STL, PLY, OBJ, OFF, ASCII or binary) and repair it.

    Repairs, each counted in ``mesh.repairs`` and announced with a ``UserWarning`` when any is
    made: weld bit-identical vertices (``weld``), drop degenerate and duplicate faces and
    unreferenced vertices, make the orientation consistent per connected component and outward
    on closed ones (``orient``). A mesh that needs none keeps the file's vertex and face order.

    Raises :class:`MeshError` on a missing, truncated or unknown file and on invalid content.
    """
    raw = read_mesh_file(path)
    if len(raw.vertices) == 0 or len(raw.faces) == 0:
        raise MeshError(f"mesh is empty (no vertices or no faces): {Path(path).name}")
    core_mesh, vertices, faces, report, _vertex_map, face_origin = _core.repair_mesh(
        np.ascontiguousarray(raw.vertices, np.float64),
        np.ascontiguousarray(raw.faces, np.int64),
        weld or raw.is_soup,
        orient,
    )
    attributes = {name: values[face_origin] for name, values in raw.face_attributes.items()}
    is_soup, file_face_count = raw.is_soup, len(raw.faces)
    del raw  # the file's arrays: free them before the mesh's topology is built
    report = RepairReport(**report)
    if _worth_warning(report, is_soup):
        warnings.warn(f"{Path(path).name}: {report.describe()}", UserWarning, stacklevel=2)
    face_origin = face_origin.astype(np.int64)
    identity = len(face_origin) == file_face_count
    return Mesh(
        vertices,
        faces,
        repairs=report,
        face_origin=None if identity else face_origin,
        face_attributes=attributes,
        source=str(path),
        _core_mesh=core_mesh,
    )
