"""Per-face region labels, validated and read in one place.

A label array holds one integer per face: equal values = one region, negative = no region.
Every stage that takes labels (given regions, primitives, quality, evaluation, the command
line) goes through :func:`as_labels`; files go through :func:`read_labels`.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .errors import MeshError
from .io import read_npy


def as_labels(labels, face_count: int | None = None, *, what: str = "labels") -> np.ndarray:
    """(F,) int64 contiguous labels from an array-like or an object with ``.labels``.

    Integers and booleans are taken as they are; floats only when every value is a finite
    whole number (a labels file written by a float tool). ``face_count``, when given, is the
    length required. Raises ``ValueError`` (naming ``what``) otherwise.
    """
    array = np.asarray(getattr(labels, "labels", labels))
    if array.ndim != 1 or (face_count is not None and len(array) != face_count):
        count = "" if face_count is None else f" ({face_count})"
        raise ValueError(f"{what} must hold one integer per face{count}, got shape {array.shape}")
    if array.dtype.kind == "f" and np.all(np.isfinite(array)) and np.all(array % 1 == 0):
        array = array.astype(np.int64)
    if array.dtype.kind not in "iub":
        raise ValueError(f"{what} must be integers, got dtype {array.dtype}")
    return np.ascontiguousarray(array, dtype=np.int64)


def read_labels(
    path: str | os.PathLike, face_count: int | None = None, *, what: str = "labels"
) -> np.ndarray:
    """Labels from a ``.npy`` file, checked by :func:`as_labels`.

    Raises :class:`~curvhist.MeshError` (the file is input that cannot be processed) for a
    missing, unreadable or empty file, or labels that are not one integer per face.
    """
    path = Path(path)
    raw = read_npy(path, what)
    try:
        return as_labels(raw, face_count, what=f"{what} {path.name}")
    except ValueError as error:
        raise MeshError(str(error)) from None
