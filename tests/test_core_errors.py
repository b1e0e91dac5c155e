"""One error conversion: input that cannot be processed is a MeshError, a bad option a plain
ValueError (not a MeshError), whichever binding argument it comes through."""

from __future__ import annotations

import numpy as np
import pytest

import curvhist
from curvhist import _core

TETRAHEDRON = (
    np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], np.float64),
    np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], np.int64),
)


def _bad_option(call):
    with pytest.raises(ValueError) as caught:
        call()
    assert not isinstance(caught.value, curvhist.MeshError), caught.value
    return str(caught.value)


def test_bad_options_are_value_errors_with_the_option_named():
    mesh = _core.CoreMesh(*TETRAHEDRON)
    assert "curvature" in _bad_option(lambda: _core.segment(mesh, curvature="gauss"))
    assert "min_region_faces" in _bad_option(lambda: _core.segment(mesh, min_region_faces=-1))
    assert "bins" in _bad_option(lambda: _core.kde(np.zeros(3), bins=-5))
    assert "weighting" in _bad_option(lambda: mesh.curvature(weighting="bogus"))
    assert "rings" in _bad_option(lambda: mesh.curvature(rings=0))
    message = _bad_option(lambda: _core.analyze_histogram(np.zeros(5), np.zeros(4), 0))
    assert "expected length 5, found 4" in message


def test_mesh_content_is_a_mesh_error():
    with pytest.raises(curvhist.MeshError, match="refers to vertex"):
        _core.CoreMesh(TETRAHEDRON[0], TETRAHEDRON[1] + 1)
    with pytest.raises(curvhist.MeshError, match="shape"):
        _core.CoreMesh(TETRAHEDRON[0], np.zeros((2, 4), np.int64))
    # All vertices coincide: no edge length to measure curvature in.
    flat = _core.CoreMesh(np.zeros((4, 3)), TETRAHEDRON[1])
    c = flat.curvature()
    labels = np.zeros(4, np.int64)
    with pytest.raises(curvhist.MeshError, match="edge of positive length"):
        _core.detect_primitives(
            flat, labels, c["kmin"], c["kmax"], c["dmin"], c["dmax"], c["normals"], 1
        )


def test_primitive_options_are_validated_once_in_the_core():
    mesh = curvhist.Mesh(*TETRAHEDRON)
    for options in ({"mode": "loose"}, {"min_inlier_share": 1.5}, {"model_f_critical": 0.0}):
        _bad_option(lambda options=options: curvhist.primitives(mesh, **options))
