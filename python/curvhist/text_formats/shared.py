"""What every text reader shares: the raw arrays read, index and coordinate checks, fans,
and plural words for messages."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import MeshError


def as_indices(values: np.ndarray, what) -> np.ndarray:
    """Integral float values as int64; ``what(i)`` describes value ``i`` for the message."""
    bad = np.flatnonzero(
        (values != np.floor(values)) | ~np.isfinite(values) | (np.abs(values) > 2**53)
    )
    if len(bad):
        raise MeshError(f"{what(bad[0])}: {shown(values[bad[0]])} is not a whole number")
    return values.astype(np.int64)


def shown(value: float) -> str:
    return f"{value:g}"


def fan_triangles(corners: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Triangulate polygons as fans: corners of all polygons concatenated, ``counts`` corners
    each. Returns (triangles, polygon of each triangle)."""
    polygon = np.repeat(np.arange(len(counts)), counts - 2)
    first = (np.cumsum(counts) - counts)[polygon]
    step = np.arange(len(polygon)) - (np.cumsum(counts - 2) - (counts - 2))[polygon]
    triangles = np.stack(
        [corners[first], corners[first + step + 1], corners[first + step + 2]], axis=1
    )
    return triangles, polygon


def concatenated_ranges(counts: np.ndarray) -> np.ndarray:
    """0..n-1 for each n of ``counts``, concatenated."""
    starts = np.cumsum(counts) - counts
    return np.arange(int(counts.sum())) - np.repeat(starts, counts)


def check_vertices(vertices: np.ndarray, where) -> None:
    """Finite coordinates; ``where(i)`` names vertex ``i`` for the message."""
    bad = np.flatnonzero(~np.isfinite(vertices).all(axis=1))
    if len(bad):
        raise MeshError(f"{where(bad[0])} has a NaN or infinite coordinate")


def check_index_range(faces: np.ndarray, vertex_count: int, where, base: int = 0) -> None:
    """Every index in [0, vertex_count); ``where(f)`` names face ``f``, indices shown + base."""
    bad = np.flatnonzero(((faces < 0) | (faces >= vertex_count)).any(axis=1))
    if len(bad):
        index = faces[bad[0]][(faces[bad[0]] < 0) | (faces[bad[0]] >= vertex_count)][0]
        raise MeshError(
            f"{where(bad[0])} refers to vertex {index + base}, but there are {vertex_count} "
            f"vertices (numbered {base} to {vertex_count - 1 + base})"
        )


def plural(count: int, singular: str, plural_form: str | None = None) -> str:
    word = singular if count == 1 else (plural_form or singular + "s")
    return f"{count} {word}"


def prefixed(path: Path, error: MeshError) -> MeshError:
    """The error with the file name in front."""
    return MeshError(f"{path.name}: {error}")


@dataclass
class RawMesh:
    """Arrays as read from a file, before validation and repair.

    ``face_attributes`` holds per-face scalar properties of a PLY file (e.g. ``segment``), in
    the order of ``faces`` (a polygon's value repeated for each of its triangles).
    """

    vertices: np.ndarray
    faces: np.ndarray
    is_soup: bool = False
    face_attributes: dict = None

    def __post_init__(self):
        if self.face_attributes is None:
            self.face_attributes = {}
