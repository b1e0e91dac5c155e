"""Triangle-mesh measures computed in numpy, defined once: face areas and mean edge length
(and the distinct values of an integer array, by a sort).

:class:`curvhist.Mesh` caches both (its mean edge length comes from the Rust topology); these
functions serve arrays that are not a :class:`~curvhist.Mesh` (ground truth, display meshes,
benchmarks).
"""

from __future__ import annotations

import math

import numpy as np


def triangle_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F,) float64 areas of the triangles ``faces`` (F, 3) over ``vertices`` (V, 3)."""
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    p0 = v[f[:, 0]]
    e1, e2 = v[f[:, 1]] - p0, v[f[:, 2]] - p0
    # The cross product written out: 3x faster than np.cross (0.12 s for 1M faces).
    cx = e1[:, 1] * e2[:, 2] - e1[:, 2] * e2[:, 1]
    cy = e1[:, 2] * e2[:, 0] - e1[:, 0] * e2[:, 2]
    cz = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    return 0.5 * np.sqrt(cx * cx + cy * cy + cz * cz)


def sorted_distinct(values: np.ndarray) -> np.ndarray:
    """The distinct values of a 1-D array, sorted: ``np.unique(values)`` by one sort.

    numpy 2.4's plain ``np.unique`` of integers goes through a hash table that is
    pathologically slow on large arrays (13 s for 3M int64 keys, where this takes 0.1 s)."""
    ordered = np.sort(np.asarray(values).ravel())
    if len(ordered) == 0:
        return ordered
    first = np.empty(len(ordered), dtype=bool)
    first[0] = True
    np.not_equal(ordered[1:], ordered[:-1], out=first[1:])
    return ordered[first]


def mean_edge_length(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Mean length of the distinct (undirected) edges of a triangle mesh; NaN without faces."""
    faces = np.asarray(faces, dtype=np.int64)
    if len(faces) == 0:
        return math.nan
    edges = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    base = int(faces.max()) + 1
    a, b = np.divmod(sorted_distinct(edges[:, 0] * base + edges[:, 1]), base)
    vertices = np.asarray(vertices, dtype=np.float64)
    return float(np.linalg.norm(vertices[a] - vertices[b], axis=1).mean())
