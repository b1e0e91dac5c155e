"""Face areas and mean edge length (curvhist.geometry), checked on exact small cases."""

from __future__ import annotations

import math

import numpy as np
import pytest

import curvhist
from curvhist.geometry import mean_edge_length, triangle_areas
from support import icosphere


def test_unit_square_areas_and_edges():
    vertices = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    faces = np.array([[0, 1, 2], [0, 2, 3]])
    assert triangle_areas(vertices, faces).tolist() == [0.5, 0.5]
    # four sides of length 1 and the shared diagonal counted once
    assert mean_edge_length(vertices, faces) == pytest.approx((4 + math.sqrt(2)) / 5)
    assert math.isnan(mean_edge_length(vertices, np.zeros((0, 3), int)))


def test_the_mesh_and_the_rust_topology_agree():
    vertices, faces = icosphere(10.0, 3)
    mesh = curvhist.Mesh(vertices, faces)
    corners = vertices[faces]
    cross = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    assert np.allclose(mesh.face_areas(), 0.5 * np.linalg.norm(cross, axis=1), rtol=1e-12)
    assert mean_edge_length(vertices, faces) == pytest.approx(mesh.mean_edge_length, rel=1e-12)
