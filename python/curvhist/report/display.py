"""Display decimation: the mesh the HTML 3D view draws, at most :data:`MAX_DISPLAY_FACES`
faces, with per drawn face its region, primitive type and mean curvature. The analysis always
uses the full mesh; only the picture is decimated."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry import triangle_areas
from ..jsonsafe import field_of
from .style import face_mean_curvature, type_codes

#: Faces drawn at most in the 3D view; bigger meshes are decimated for display only.
MAX_DISPLAY_FACES = 200_000

#: A grid of up to this many cells numbers its cells with a dense table, a bigger one by a sort.
_DENSE_GRID_CELLS = 1 << 26


def decimate(
    vertices: np.ndarray, faces: np.ndarray, max_faces: int, *, area: float | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float | None]:
    """Vertex clustering on a uniform grid, down to at most ``max_faces`` faces.

    Vertices in one grid cell merge into their mean; faces whose corners fall in fewer than
    three cells disappear (the few faces that collapse onto the same three cells are all
    kept: under 1% measured, harmless to draw). The cell size comes from the surface area
    (a cell of side s leaves about 2.5 area / s^2 faces on a scan) and grows until the result
    fits. Winding is kept, so normals still point outward.

    Returns ``(vertices (n, 3) float32, faces (m, 3) int32, face_index (m,) int64, cell)``:
    ``face_index[i]`` is the input face that drawn face ``i`` comes from, ``cell`` the grid
    size (None when nothing was decimated). Time: about 0.1 s for 1M faces (a dense cell table
    when the grid has at most 2^26 cells, else a sort of the vertices' cell keys).
    """
    vertices = np.asarray(vertices)
    faces = np.asarray(faces)
    if len(faces) <= max_faces:
        return (
            vertices.astype(np.float32),
            faces.astype(np.int32),
            np.arange(len(faces), dtype=np.int64),
            None,
        )
    if max_faces < 1:
        raise ValueError(f"max_faces must be positive, got {max_faces}")
    lo = vertices.min(axis=0)
    span = np.maximum(vertices.max(axis=0) - lo, 0.0)
    if area is None or not area > 0:
        area = triangle_areas(vertices, faces).sum()
    cell = float(np.sqrt(2.5 * area / (0.9 * max_faces)))
    if not cell > 0:  # zero-area mesh: one cell per bounding box size
        cell = float(span.max()) or 1.0
    for _ in range(12):
        cluster, cell_count = _grid_clusters(vertices, lo, span, cell)
        corner = cluster[faces]
        a, b, c = corner[:, 0], corner[:, 1], corner[:, 2]
        alive = np.flatnonzero((a != b) & (b != c) & (a != c))
        if len(alive) <= max_faces:
            break
        cell *= float(np.sqrt(len(alive) / max_faces)) * 1.03
    kept = corner[alive]
    used = np.zeros(cell_count, dtype=bool)
    used[kept] = True
    compact = np.cumsum(used, dtype=np.int32) - 1
    centre = _cluster_means(vertices, cluster, cell_count)
    return (
        centre[used].astype(np.float32),
        compact[kept].astype(np.int32),
        alive.astype(np.int64),
        cell,
    )


def _grid_clusters(vertices, lo, span, cell: float) -> tuple[np.ndarray, int]:
    """Per vertex the number of its occupied grid cell (cells of side ``cell`` from ``lo``),
    and the number of occupied cells."""
    dims = np.floor(span / cell).astype(np.int64) + 1
    grid = np.minimum(np.floor((vertices - lo) / cell).astype(np.int64), dims - 1)
    key = (grid[:, 0] * dims[1] + grid[:, 1]) * dims[2] + grid[:, 2]
    if int(np.prod(dims)) <= _DENSE_GRID_CELLS:
        occupied = np.zeros(int(np.prod(dims)), dtype=bool)
        occupied[key] = True
        number = np.cumsum(occupied, dtype=np.int32) - 1
        return number[key], int(number[-1]) + 1
    _, cluster = np.unique(key, return_inverse=True)
    cluster = cluster.reshape(-1)
    return cluster, int(cluster.max()) + 1


def _cluster_means(vertices, cluster: np.ndarray, cell_count: int) -> np.ndarray:
    """(cell_count, 3) mean position of the vertices of each cluster."""
    count = np.bincount(cluster, minlength=cell_count).astype(np.float64)
    total = np.stack(
        [
            np.bincount(cluster, weights=vertices[:, axis], minlength=cell_count)
            for axis in range(3)
        ],
        axis=1,
    )
    return total / np.maximum(count, 1.0)[:, None]


@dataclass
class DisplayMesh:
    """What the 3D view draws: the (decimated) mesh and a colour key per drawn face."""

    vertices: np.ndarray  # (n, 3) float32
    faces: np.ndarray  # (m, 3) int32
    face_index: np.ndarray  # (m,) int64, source face
    region: np.ndarray | None  # (m,) int32, index into the report's regions, -1 = none
    type_code: np.ndarray | None  # (m,) int8, index into PRIMITIVE_TYPES, -1 = none
    curvature: np.ndarray  # (m,) float32, normalized mean curvature of the source face
    info: dict


def _region_positions(labels: np.ndarray, regions: list[dict]) -> np.ndarray:
    """Per face the position of its region in ``regions`` (-1: no region)."""
    size = int(max(labels.max(initial=-1), max((r["label"] for r in regions), default=-1)))
    index = np.full(size + 2, -1, np.int32)
    for position, row in enumerate(regions):
        index[row["label"]] = position
    return index[np.where(labels >= 0, labels, size + 1)]


def decimate_for_display(result, regions: list[dict] | None, max_faces: int) -> DisplayMesh:
    """The 3D view's mesh: :func:`decimate` of the analysed mesh and per drawn face its
    region, primitive type and normalized mean curvature (taken from the source face)."""
    mesh = result.mesh
    area = float(mesh.face_areas().sum())
    vertices, faces, face_index, cell = decimate(mesh.vertices, mesh.faces, max_faces, area=area)
    region = type_code = None
    if regions is not None and result.segmentation is not None:
        labels = np.asarray(field_of(result.segmentation, "labels"))[face_index]
        region = _region_positions(labels, regions)
        if any(row.get("type") is not None for row in regions):
            type_code = type_codes(regions, labels)
    curvature = face_mean_curvature(result, face_index).astype(np.float32)
    info = {
        "max_faces": int(max_faces),
        "faces_drawn": int(len(faces)),
        "vertices_drawn": int(len(vertices)),
        "decimated": cell is not None,
        "method": "vertex clustering" if cell is not None else "none",
        "cell_size": cell,
    }
    return DisplayMesh(vertices, faces, face_index, region, type_code, curvature, info)
