"""Mesh a gmsh/OpenCASCADE solid face by face and weld the face meshes into one closed,
outward-oriented triangle mesh with a CAD-face label per triangle.

gmsh meshes every CAD face in its own parameter space; nodes on shared CAD edges are shared,
so welding is a renumbering of node tags. Each face's triangles are consistently oriented
among themselves but a face may be inward, so faces are flipped as wholes by a breadth-first
walk over the CAD-face adjacency (a shared edge must be traversed in opposite directions by
its two triangles) and the whole mesh once more if its signed volume is negative.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import gmsh
import numpy as np


@dataclass
class WeldedMesh:
    vertices: np.ndarray  # (V, 3) float64
    faces: np.ndarray  # (F, 3) int64, outward (counter-clockwise seen from outside)
    labels: np.ndarray  # (F,) int32 CAD face index
    surface_tags: list[int]  # gmsh surface tag of each CAD face index


def boundary_surfaces(volumes: list[tuple[int, int]]) -> list[int]:
    """Surface tags bounding the given volumes, in increasing order."""
    return sorted(
        {abs(t) for _, t in gmsh.model.getBoundary(volumes, combined=True, oriented=False)}
    )


def mesh_surfaces(surfaces: list[int], h: float, size_callback=None) -> WeldedMesh:
    """2D-mesh the model with near-uniform edge length ``h`` (or ``size_callback``) and
    return the welded mesh of ``surfaces``."""
    gmsh.option.setNumber("Mesh.MeshSizeMin", h if size_callback is None else 0.0)
    gmsh.option.setNumber("Mesh.MeshSizeMax", h if size_callback is None else 1e22)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0 if size_callback else 1)
    gmsh.option.setNumber("Mesh.Algorithm", 6)  # Frontal-Delaunay: near-equilateral
    gmsh.option.setNumber("General.NumThreads", 1)  # deterministic
    if size_callback is not None:
        gmsh.model.mesh.setSizeCallback(size_callback)
    gmsh.model.mesh.generate(2)
    tags, coords, _ = gmsh.model.mesh.getNodes()
    position = {int(t): i for i, t in enumerate(tags)}
    all_xyz = coords.reshape(-1, 3)
    triangles, labels = [], []
    for index, surface in enumerate(surfaces):
        types, _, nodes = gmsh.model.mesh.getElements(2, surface)
        if list(types) != [2]:
            raise RuntimeError(f"surface {surface}: expected only 3-node triangles, got {types}")
        tri = np.array([position[int(t)] for t in nodes[0]], dtype=np.int64).reshape(-1, 3)
        triangles.append(tri)
        labels.append(np.full(len(tri), index, dtype=np.int32))
    faces = np.concatenate(triangles)
    used, faces = np.unique(faces, return_inverse=True)
    faces = faces.reshape(-1, 3)
    mesh = WeldedMesh(all_xyz[used].astype(np.float64), faces, np.concatenate(labels), surfaces)
    orient_outward(mesh)
    return mesh


def edge_pairs(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For a closed manifold mesh: (E, 2) the two faces of each edge and (E, 2) whether each
    traverses the edge from its lower to its higher vertex. Raises when not closed manifold."""
    directed = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    owner = np.tile(np.arange(len(faces)), 3)
    forward = directed[:, 0] < directed[:, 1]
    key = np.sort(directed, axis=1)
    key = key[:, 0] * (int(faces.max()) + 1) + key[:, 1]
    order = np.argsort(key, kind="stable")
    unique, counts = np.unique(key, return_counts=True)
    if not np.all(counts == 2):
        raise RuntimeError(
            f"mesh is not closed manifold: {int(np.sum(counts != 2))} edges not shared by 2 faces"
        )
    order = order.reshape(-1, 2)
    return owner[order], forward[order]


def orient_outward(mesh: WeldedMesh) -> None:
    """Flip whole CAD faces so every edge is traversed once each way, then the whole mesh
    so the signed volume is positive."""
    pairs, forward = edge_pairs(mesh.faces)
    count = int(mesh.labels.max()) + 1
    cad = mesh.labels[pairs]
    # Same direction on both sides of an edge = the two CAD faces need opposite flips.
    differ = forward[:, 0] == forward[:, 1]
    if np.any(differ & (cad[:, 0] == cad[:, 1])):
        raise RuntimeError("a CAD face's own triangles are inconsistently oriented")
    links: list[dict[int, bool]] = [{} for _ in range(count)]
    for (a, b), d in zip(cad[cad[:, 0] != cad[:, 1]], differ[cad[:, 0] != cad[:, 1]]):
        links[a][int(b)] = bool(d)
        links[b][int(a)] = bool(d)
    flip = np.full(count, -1, dtype=np.int8)
    for start in range(count):
        if flip[start] >= 0:
            continue
        flip[start] = 0
        queue = deque([start])
        while queue:
            a = queue.popleft()
            for b, d in links[a].items():
                want = flip[a] ^ int(d)
                if flip[b] < 0:
                    flip[b] = want
                    queue.append(b)
                elif flip[b] != want:
                    raise RuntimeError("CAD faces cannot be oriented consistently")
    swap = flip[mesh.labels].astype(bool)
    mesh.faces[swap] = mesh.faces[swap][:, [0, 2, 1]]
    if signed_volume(mesh.vertices, mesh.faces) < 0:
        mesh.faces[:] = mesh.faces[:, [0, 2, 1]]


def signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def surface_samples(surface: int, count: int = 14) -> dict[str, np.ndarray]:
    """Exact points, unit normals and principal curvatures of the underlying surface on a
    ``count`` x ``count`` grid strictly inside the face's parameter box."""
    low, high = gmsh.model.getParametrizationBounds(2, surface)
    t = np.linspace(0.07, 0.93, count)
    u = low[0] + t * (high[0] - low[0])
    v = low[1] + t * (high[1] - low[1])
    uv = np.column_stack([np.repeat(u, count), np.tile(v, count)]).ravel()
    points = np.asarray(gmsh.model.getValue(2, surface, uv)).reshape(-1, 3)
    normals = np.asarray(gmsh.model.getNormal(surface, uv)).reshape(-1, 3)
    kmax, kmin, _, _ = gmsh.model.getPrincipalCurvatures(surface, uv)
    curvatures = np.column_stack([kmax, kmin])
    good = np.isfinite(normals).all(axis=1) & (np.linalg.norm(normals, axis=1) > 0.5)
    good &= np.isfinite(curvatures).all(axis=1)
    normals = normals / np.linalg.norm(np.where(good[:, None], normals, 1.0), axis=1)[:, None]
    return {"points": points[good], "normals": normals[good], "curvatures": curvatures[good]}


def closest_point_distances(surface: int, points: np.ndarray) -> np.ndarray:
    """Distance of each point to the CAD surface (for free-form faces)."""
    closest, _ = gmsh.model.getClosestPoint(2, surface, points.ravel())
    return np.linalg.norm(np.asarray(closest).reshape(-1, 3) - points, axis=1)
