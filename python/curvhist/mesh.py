"""The mesh model: validated vertex and face arrays, repairs done at load time, topology.

:func:`as_mesh` turns what Python users hold (a :class:`Mesh`, a ``trimesh.Trimesh`` or any
object with ``.vertices`` and ``.faces``, a ``(vertices, faces)`` pair, a file path) into a
:class:`Mesh`; every pipeline function calls it first.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import asdict, dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from . import _core
from .errors import MeshError
from .io import read_mesh_file

#: Default of ``load(weld_tolerance=...)``: vertices closer than this share of the bounding-box
#: diagonal are welded. The rule: far below the closest distinct vertices of real meshes (the
#: smallest spacing over the 43 shared meshes is 4.3e-5 of the diagonal) and far above the
#: rounding of float64 coordinates (about 1e-16 of their magnitude): 1e-9 is four decades from
#: both. Float32 files round to about 6e-8 of the coordinates, so their copies are either
#: bit-identical (welded anyway) or need a larger tolerance, which the error message proposes.
DEFAULT_WELD_TOLERANCE = 1e-9


@dataclass(frozen=True)
class RepairReport:
    """What loading repaired (counts) and what it found (components, boundary, non-manifold)."""

    welded_vertices: int = 0
    near_welded_vertices: int = 0
    degenerate_faces: int = 0
    duplicate_faces: int = 0
    unreferenced_vertices: int = 0
    flipped_faces: int = 0
    components: int = 0
    closed_components: int = 0
    non_orientable_components: int = 0
    boundary_edges: int = 0
    non_manifold_edges: int = 0
    weld_tolerance: float = 0.0  # share of the bounding-box diagonal, 0 = bit-identical only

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
        """The counts (``near_welded_vertices`` only when some were, so that reports of meshes
        without near-duplicates are unchanged)."""
        counts = asdict(self)
        del counts["weld_tolerance"]
        if not self.near_welded_vertices:
            del counts["near_welded_vertices"]
        return counts

    def __repr__(self) -> str:
        return f"RepairReport({self.describe()})"

    def describe(self) -> str:
        """One line for users, e.g. 'welded 120 vertices, dropped 4 degenerate faces'."""
        parts = []
        exact = self.welded_vertices - self.near_welded_vertices
        if exact:
            parts.append(f"welded {exact} duplicate vertices")
        if self.near_welded_vertices:
            parts.append(
                f"welded {self.near_welded_vertices} vertices closer than "
                f"{self.weld_tolerance:g} of the bounding-box diagonal to another"
            )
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
    vertices : (n, 3) float, or a mesh-like object
        Vertex positions; converted to float64. Instead of two arrays, one object may be
        given: a ``trimesh.Trimesh`` (or anything with ``.vertices`` and ``.faces``) or a
        ``(vertices, faces)`` pair.
    faces : (m, 3) int
        Vertex indices of each triangle (0-based), any integer type. Float arrays are
        accepted only when every value is a whole number; bool arrays are refused.

    Raises :class:`MeshError` for an empty mesh, NaN or infinite coordinates, indices that are
    not whole numbers or out of range. The arrays are read-only views of the mesh the Rust
    side holds (the mesh is held once).

    Attributes
    ----------
    vertices : (n, 3) float64
    faces : (m, 3) int32
        (int64 for a mesh of more than 2^31 - 1 vertices.)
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
        faces=None,
        *,
        repairs: RepairReport | None = None,
        face_origin=None,
        face_attributes=None,
        source: str | None = None,
        _core_mesh=None,
    ):
        if _core_mesh is None:  # a user's arrays: the core copies them
            if faces is None:
                vertices, faces = _mesh_arrays(vertices)
            vertices = _as_array(vertices, np.float64, "vertices")
            faces = _as_indices(faces)
            _core_mesh = _core.CoreMesh(vertices, faces)
            # Hold the mesh once: numpy views the core's copy (later changes to the user's
            # arrays cannot desync it).
            vertices, faces = _core_mesh.vertices(), _core_mesh.faces()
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
        areas = self._core.face_areas()  # triangle_areas in Rust: same bits, no temporaries
        areas.flags.writeable = False
        return areas

    def __repr__(self) -> str:
        return f"Mesh({self.vertex_count} vertices, {self.face_count} faces)"


def as_mesh(source) -> Mesh:
    """``source`` as a :class:`Mesh`: a Mesh itself, a path (then :func:`load`), a
    ``(vertices, faces)`` pair, or an object with ``.vertices`` and ``.faces`` (e.g. a
    ``trimesh.Trimesh``). Raises ``TypeError`` for anything else, :class:`MeshError` for
    invalid arrays."""
    if isinstance(source, Mesh):
        return source
    if isinstance(source, (str, os.PathLike)):
        return load(source)
    return Mesh(*_mesh_arrays(source))


def _mesh_arrays(source) -> tuple:
    """(vertices, faces) of a mesh-like object or pair."""
    if hasattr(source, "vertices") and hasattr(source, "faces"):
        return source.vertices, source.faces
    if isinstance(source, (tuple, list)) and len(source) == 2:
        return source[0], source[1]
    raise TypeError(
        f"expected a curvhist.Mesh, a mesh file path, a (vertices, faces) pair or an object "
        f"with .vertices and .faces (e.g. trimesh.Trimesh), got {type(source).__name__}"
    )


def _as_indices(faces) -> np.ndarray:
    """(m, 3) int64 face indices; refuses bool and non-whole numbers instead of truncating."""
    array = np.asarray(faces)
    if array.dtype.kind == "b":
        raise MeshError("faces must be vertex indices (integers), got a bool array")
    if array.dtype.kind == "f":
        whole = np.isfinite(array) & (array == np.floor(array))
        if not whole.all():
            bad = np.argwhere(~whole)[0]
            raise MeshError(
                f"faces must be vertex indices (whole numbers), face {bad[0]} holds "
                f"{array[tuple(bad)]!r}"
            )
    elif array.dtype.kind not in "iu" and array.size:
        raise MeshError(f"faces must be vertex indices (integers), got {array.dtype} values")
    return _as_array(array, np.int64, "faces")


def _as_array(values, dtype, what: str) -> np.ndarray:
    try:
        array = np.asarray(values, dtype=dtype, order="C")  # the core copies it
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


def load(
    path: str | os.PathLike,
    *,
    weld: bool = True,
    orient: bool = True,
    weld_tolerance: float | None = None,
) -> Mesh:
    """Read a mesh file (STL, PLY, OBJ, OFF, ASCII or binary) and repair it.

    Repairs, each counted in ``mesh.repairs`` and announced with a ``UserWarning`` when any is
    made: weld bit-identical vertices (``weld``) and vertices closer than ``weld_tolerance``
    times the bounding-box diagonal (default :data:`DEFAULT_WELD_TOLERANCE`, 1e-9; 0 welds
    bit-identical vertices only), drop degenerate and duplicate faces and unreferenced
    vertices, make the orientation consistent per connected component and outward on closed
    ones (``orient``). A mesh that needs none keeps the file's vertex and face order.

    Raises :class:`MeshError` on a missing, truncated, inconsistent or unknown file, on invalid
    content, and on a mesh no curvature can be computed on (every face degenerate, or no two
    faces sharing an edge); the message names the file and says why.
    """
    name = Path(path).name
    tolerance = _weld_tolerance(weld_tolerance)
    raw = read_mesh_file(path, as_stored=True)
    if len(raw.vertices) == 0 or len(raw.faces) == 0:
        what = "no vertices" if len(raw.vertices) == 0 else "no faces"
        raise MeshError(f"{name}: the file holds {what}, curvhist needs a triangle mesh")
    try:
        core_mesh, vertices, faces, report, _vertex_map, face_origin = _core.repair_mesh(
            _stored_array(raw.vertices, (np.float64, np.float32)),
            _stored_array(raw.faces, (np.int64, np.int32)),
            weld or raw.is_soup,
            orient,
            tolerance if (weld or raw.is_soup) else 0.0,
        )
    except MeshError as error:
        raise _repair_error(name, raw, error) from None
    attributes = {name: values[face_origin] for name, values in raw.face_attributes.items()}
    is_soup, file_face_count = raw.is_soup, len(raw.faces)
    del raw  # the file's arrays: free them before the mesh's topology is built
    report = RepairReport(**report, weld_tolerance=tolerance)
    if _worth_warning(report, is_soup):
        hint = _cut_short_hint(path, report)
        warnings.warn(f"{name}: {report.describe()}{hint}", UserWarning, stacklevel=2)
    face_origin = face_origin.astype(np.int64)
    identity = len(face_origin) == file_face_count
    mesh = Mesh(
        vertices,
        faces,
        repairs=report,
        face_origin=None if identity else face_origin,
        face_attributes=attributes,
        source=str(path),
        _core_mesh=core_mesh,
    )
    _check_usable(mesh, name)
    return mesh


def _stored_array(array: np.ndarray, dtypes: tuple) -> np.ndarray:
    """``array`` C-contiguous in its own dtype when the core takes it, else in the first."""
    dtype = array.dtype if array.dtype in dtypes else dtypes[0]
    return np.ascontiguousarray(array, dtype)


def _cut_short_hint(path, report: RepairReport) -> str:
    """For an OBJ with vertices no face uses: it may have been cut short. OBJ states no
    counts and has no end marker, so a file cut at the end of a line is a valid OBJ; the one
    trace a cut in the face list leaves is the vertices only the lost faces used (see
    docs/loading.md, "Files cut short")."""
    if Path(path).suffix.lower() != ".obj" or not report.unreferenced_vertices:
        return ""
    return " (an OBJ states no counts: if the file was cut short, its last faces are missing)"


def _weld_tolerance(value) -> float:
    if value is None:
        return DEFAULT_WELD_TOLERANCE
    try:
        tolerance = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"weld_tolerance must be a number, got {value!r}") from None
    if not (np.isfinite(tolerance) and 0.0 <= tolerance < 1.0):
        raise ValueError(
            f"weld_tolerance is a share of the bounding-box diagonal in [0, 1), got {value!r}"
        )
    return tolerance


def _repair_error(name: str, raw, error: MeshError) -> MeshError:
    """The core's error in the terms of the file."""
    if str(error).startswith("mesh is empty"):
        faces = f"all {len(raw.faces)} faces are" if len(raw.faces) > 1 else "its only face is"
        return MeshError(
            f"{name}: {faces} degenerate (zero area or a repeated corner), nothing is left "
            f"to analyse"
        )
    return MeshError(f"{name}: {error}")


def _check_usable(mesh: Mesh, name: str) -> None:
    """Refuse a mesh on which no vertex can get a curvature: no two faces share an edge."""
    boundary = mesh.repairs.boundary_edges if mesh.repairs.components else None
    if boundary is None:
        boundary = mesh.topology["boundary_edge_count"]
    if boundary < 3 * mesh.face_count:
        return
    raise MeshError(f"{name}: {_separate_triangles_reason(mesh)}")


def check_curvature_defined(mesh: Mesh) -> None:
    """Raise :class:`MeshError` when no vertex of ``mesh`` is surrounded by faces: every
    referenced vertex lies on the boundary (a lone quad, a strip or fan of triangles), so the
    curvature of eq. 1 is fitted, if at all, from one-sided samples and the histograms, regions
    and noise would describe nothing. The message names the file (``mesh.source``).

    Cheap for a real mesh: every boundary vertex touches a boundary edge and an edge has two
    ends, so fewer than half as many boundary edges as vertices leaves an interior vertex
    without building the topology."""
    boundary_edges = mesh.repairs.boundary_edges if mesh.repairs.components else None
    if boundary_edges is not None and 2 * boundary_edges < mesh.vertex_count:
        return
    referenced = np.zeros(mesh.vertex_count, bool)
    referenced[mesh.faces.ravel()] = True
    if np.any(referenced & ~mesh.boundary_vertices):
        return
    name = Path(mesh.source).name if mesh.source else "the mesh"
    raise MeshError(
        f"{name}: no curvature is defined: all {int(referenced.sum())} vertices of its "
        f"{mesh.face_count} triangles lie on the surface's boundary, none is surrounded by faces"
    )


def _separate_triangles_reason(mesh: Mesh) -> str:
    """Why every triangle stands alone, with the tolerance that would weld it if the copies
    of shared corners are merely a little apart (an unwelded soup)."""
    from scipy.spatial import cKDTree

    vertices = mesh.vertices
    diagonal = float(np.linalg.norm(vertices.max(axis=0) - vertices.min(axis=0)))
    corners = vertices[mesh.faces]
    edges = np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=2)
    near = 0.01 * float(np.median(edges))  # a copy, not a neighbour, is closer than this
    # The 8 nearest vertices cover a corner's copies (6 on average in a soup).
    gaps, _ = cKDTree(vertices).query(vertices, k=min(8, len(vertices)))
    close = gaps[:, 1] < near
    message = (
        f"no two of its {mesh.face_count} triangles share an edge, so no curvature can be computed"
    )
    if diagonal > 0 and close.mean() > 0.9:  # nearly every corner has a copy close by
        needed = float(gaps[gaps < near].max()) / diagonal
        suggestion = 10.0 ** np.ceil(np.log10(1.5 * needed))
        message += (
            f": the copies of shared corners lie up to {needed:.1e} of the bounding-box "
            f"diagonal apart, more than the weld tolerance {mesh.repairs.weld_tolerance:g}; "
            f"load it with weld_tolerance={suggestion:g} (command line: --weld-tolerance "
            f"{suggestion:g})"
        )
    return message
