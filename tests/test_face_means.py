"""The core's per-face mean of a per-vertex field (``CoreMesh.face_means``, behind the report's
per-face mean curvature) gives the bits of the numpy sum over the (face, corner) table."""

from __future__ import annotations

import numpy as np
import pytest

import curvhist
from conftest import icosphere


def _numpy_face_means(values: np.ndarray, table: np.ndarray) -> np.ndarray:
    corners = values[table]
    finite = np.isfinite(corners)
    total = np.where(finite, corners, 0.0)
    total = (total[:, 0] + total[:, 1]) + total[:, 2]
    count = finite.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        means = total / np.maximum(count, 1)
    means[count == 0] = np.nan
    return means


def test_face_means_match_numpy_bit_for_bit_with_undefined_corners():
    mesh = curvhist.Mesh(*icosphere(1.0, 3))
    rng = np.random.default_rng(7)
    values = rng.normal(size=mesh.vertex_count)
    values[rng.random(mesh.vertex_count) < 0.3] = np.nan  # faces with 0-3 defined corners
    values[rng.random(mesh.vertex_count) < 0.05] = -0.0
    values[:3] = np.inf
    chosen = rng.integers(0, mesh.face_count, 500)
    expected_all = _numpy_face_means(values, mesh.faces)
    got_all = mesh._core.face_means(values)
    assert np.isnan(got_all).any() and not np.isnan(got_all).all()
    assert np.array_equal(got_all.view(np.int64), expected_all.view(np.int64))
    got = mesh._core.face_means(values, chosen.astype(np.uint32))
    assert np.array_equal(got.view(np.int64), expected_all[chosen].view(np.int64))


def test_face_means_refuse_wrong_lengths_and_face_numbers():
    mesh = curvhist.Mesh(*icosphere(1.0, 1))
    with pytest.raises(ValueError, match="per-vertex values"):
        mesh._core.face_means(np.zeros(mesh.vertex_count + 1))
    with pytest.raises(curvhist.MeshError):
        mesh._core.face_means(np.zeros(mesh.vertex_count), np.array([mesh.face_count], np.uint32))
