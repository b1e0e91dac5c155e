"""Which vertices belong to which region, and how many rings each lies from a region border:
computed once per labelled mesh (a few passes over the faces) and shared by every region's
fit, its interior, the surface sample and the comparison, instead of one whole-mesh pass per
region (at 1M faces and a few hundred regions those passes were the whole run time)."""

from __future__ import annotations

import numpy as np

#: Ring depths beyond this are not told apart (the deepest interior asked for is
#: ``BORDER_RINGS + 1`` rings).
MAX_DEPTH = 4


class RegionIndex:
    """Per-face ``labels`` of a mesh's ``faces``: each region's vertices (sorted) and each
    vertex's ring depth, the number of edges to the nearest vertex that touches faces of two
    labels (-1, unlabelled, counts as a label). A vertex ``d`` rings deep in its region is
    what :func:`interior` keeps when ``d`` rings are left out (the BFS is global, but from a
    vertex whose faces all carry one label the nearest border vertex lies in that region)."""

    def __init__(self, faces: np.ndarray, labels: np.ndarray, vertex_count: int | None = None):
        faces = np.asarray(faces, np.int64)
        labels = np.asarray(labels, np.int64)
        count = int(faces.max()) + 1 if vertex_count is None and faces.size else vertex_count
        self.faces, self.labels, self.vertex_count = faces, labels, int(count or 0)
        self._starts, self._vertices, self._keys = _region_vertices(faces, labels)
        # a vertex listed under two labels touches faces of both: a border vertex
        border = np.bincount(self._vertices, minlength=self.vertex_count) > 1
        self.depth = _ring_depth(faces, border)
        self._face_order = np.argsort(labels, kind="stable")
        self._face_starts = np.searchsorted(labels[self._face_order], self._keys)
        self._face_ends = np.searchsorted(labels[self._face_order], self._keys, side="right")

    @property
    def region_labels(self) -> np.ndarray:
        """The labels present (sorted, -1 included when some face has none)."""
        return self._keys

    def faces_of(self, label: int) -> np.ndarray:
        """Ids (ascending) of the faces labelled ``label``."""
        i = int(np.searchsorted(self._keys, label))
        if i >= len(self._keys) or self._keys[i] != label:
            return np.zeros(0, np.int64)
        return self._face_order[self._face_starts[i] : self._face_ends[i]]

    def vertices(self, label: int) -> np.ndarray:
        """Sorted ids of the vertices of the region's faces (empty for an unknown label)."""
        i = int(np.searchsorted(self._keys, label))
        if i >= len(self._keys) or self._keys[i] != label:
            return np.zeros(0, np.int64)
        return self._vertices[self._starts[i] : self._starts[i + 1]]

    def interior(self, label: int, rings: int) -> tuple[np.ndarray, int]:
        """(vertices at least ``rings`` rings from the region's border, the rings actually
        left out): fewer rings when that would leave under 30 % of the vertices, or under 20."""
        ids = self.vertices(label)
        depth = self.depth[ids]
        limit = max(20, 0.3 * len(ids))
        done = 0
        for ring in range(1, rings + 1):
            if np.count_nonzero(depth >= ring) < limit:
                break
            done = ring
        return (ids if done == 0 else ids[depth >= done]), done


def sorted_unique(values: np.ndarray) -> np.ndarray:
    """``np.unique(values)`` by a sort: numpy 2.4's hash-based ``np.unique`` measured 6.5 s on
    1M random int64 here against 0.1 s for this (and for ``np.unique(..., return_counts=True)``,
    which sorts)."""
    ordered = np.sort(np.asarray(values).ravel())
    if len(ordered) == 0:
        return ordered
    return ordered[np.r_[True, ordered[1:] != ordered[:-1]]]


#: Nearest-neighbour queries (points x neighbours) below this run on the calling thread: a
#: scipy ``cKDTree.query(workers=-1)`` starts and joins a thread per core on every call, and on
#: the few-thousand-point queries of one region (or one ICP step of 800 points) that cost more
#: than the query (measured: 3.3 s of 12.7 s of the refit of 137 regions). The neighbours
#: found are the same either way.
THREADED_QUERY_SIZE = 200_000


#: cKDTree options for the trees built here: sliding-midpoint splits (no median search) and no
#: node shrinking build a 500K-point tree in half the time, with the same neighbours found
#: and queries as fast (measured interleaved: 0.55 -> 0.28 s build, queries 0.8 s both).
FAST_TREE = {"balanced_tree": False, "compact_nodes": False}


def query_workers(points: int, neighbours: int = 1) -> int:
    """``workers`` for a cKDTree query of ``points`` x ``neighbours``: -1 (all cores) for
    large queries, else 1."""
    return -1 if points * neighbours >= THREADED_QUERY_SIZE else 1


def _region_vertices(faces, labels):
    """(starts, vertices, labels): each label's sorted unique vertices, concatenated."""
    if not faces.size:
        return np.zeros(1, np.int64), np.zeros(0, np.int64), np.zeros(0, np.int64)
    width = int(faces.max()) + 1
    keys = sorted_unique(np.repeat(labels, 3) * width + faces.ravel())
    owner, vertex = np.divmod(keys, width)  # floor division: negative labels sort first too
    starts = np.flatnonzero(np.r_[True, owner[1:] != owner[:-1]])
    present = owner[starts]
    return np.r_[starts, len(keys)], vertex, present


def _ring_depth(faces, border: np.ndarray) -> np.ndarray:
    """(V,) int8 ring depth of every vertex from the ``border`` vertices (breadth-first over
    the faces), capped at MAX_DEPTH (vertices of no face too)."""
    depth = np.full(len(border), MAX_DEPTH, np.int8)
    frontier = border
    depth[frontier] = 0
    for ring in range(1, MAX_DEPTH):
        reached = np.zeros(len(border), bool)
        reached[faces[frontier[faces].any(axis=1)].ravel()] = True
        frontier = reached & (depth == MAX_DEPTH)
        depth[frontier] = ring
    return depth
