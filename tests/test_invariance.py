"""Invariance of the whole analysis (hypothesis property tests): a capped cylinder (two planes
and a cylinder, 10,560 triangles) moved rigidly, scaled uniformly, or with its vertices, faces
and face corners renumbered gives

* the same regions, up to the renumbering of labels (and of faces);
* the same primitive types, with parameters transformed: plane normals and cylinder axes
  rotated, points moved, radii scaled;
* curvatures rotated with the mesh (invariant), scaled as 1 / s, permuted with the vertices;
* the same normalized histograms (curvature x mean edge length: invariant under all three).

The bounds are those of floating-point rounding (measured: curvature and histograms agree to
2e-11 of their largest value, fitted parameters to 5e-11; the bounds are 1e-8), so any
dependence on position, orientation, size or order fails them; only the fitted parameters
after renumbering get a looser bound (:data:`SAMPLED`: the fits sample vertices by index).
Few examples, derandomized, no deadline: the suite stays fast and reproducible.
"""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import curvhist
from support import random_rotation

trimesh = pytest.importorskip("trimesh")

FEW = settings(max_examples=4, derandomize=True, deadline=None)
CURVATURES = ("mean", "kmin", "kmax", "gauss")
TOLERANCE = 1e-8
#: Fitted parameters after renumbering: the fits take strided samples of a region's vertices
#: (at most ``max_fit_points``), so another vertex order fits other points of this chordal
#: (not exactly cylindrical: its radius varies by 5.4e-3) mesh. Measured over the examples:
#: radius up to 1.6e-5 of the size (12) apart, axis position 2.9e-5, directions 1 - |cos| =
#: 1.2e-8; a wrong fit is off by far more.
SAMPLED = 1e-4


@pytest.fixture(scope="module")
def part():
    """Capped cylinder r = 5, h = 12, edges <= 0.8, and its analysis."""
    cylinder = trimesh.creation.cylinder(radius=5.0, height=12.0, sections=48)
    vertices, faces = trimesh.remesh.subdivide_to_size(
        cylinder.vertices, cylinder.faces, max_edge=0.8
    )
    vertices, faces = np.asarray(vertices, float), np.asarray(faces, np.int64)
    return vertices, faces, curvhist.analyze(curvhist.Mesh(vertices, faces))


def label_map(reference: np.ndarray, other: np.ndarray) -> dict[int, int]:
    """The other analysis's label of each reference label, asserting that the two partitions
    of the faces are the same up to renumbering (a bijection, every face agreeing)."""
    pairs = Counter(zip(reference.tolist(), other.tolist()))
    mapping = dict(pairs)
    assert len({a for a, _ in mapping}) == len(mapping) == len({b for _, b in mapping}), pairs
    return {a: b for a, b in mapping}


def assert_close(found, expected, scale=1.0):
    assert np.allclose(found, expected, rtol=0, atol=TOLERANCE * scale, equal_nan=True)


def assert_same_histograms(result, reference):
    for name in CURVATURES:
        density, expected = result.histograms[name].density, reference.histograms[name].density
        assert_close(density, expected, np.max(expected))


def assert_primitives_moved(result, reference, labels, rotation, scale, shift, tolerance):
    """Types equal; parameters of the other analysis = the reference's moved by
    ``x -> scale * rotation @ x + shift`` (directions up to sign), within ``tolerance``
    (of 1 for directions, of the part's size for lengths)."""
    found = {p.label: p for p in result.primitives}
    size = scale * 12.0
    for p in reference.primitives:
        q = found[labels[p.label]]
        assert q.type == p.type
        point = scale * rotation @ np.asarray(p.params["point"]) + shift
        offset = point - np.asarray(q.params["point"])
        if p.type == "plane":
            normal = rotation @ np.asarray(p.params["normal"])
            assert abs(abs(normal @ q.params["normal"]) - 1) < tolerance
            assert abs(offset @ q.params["normal"]) < tolerance * size  # on the moved plane
        else:
            assert p.type == "cylinder"
            axis, found_axis = rotation @ np.asarray(p.params["axis"]), np.asarray(q.params["axis"])
            assert abs(abs(axis @ found_axis) - 1) < tolerance
            assert abs(q.params["radius"] - scale * p.params["radius"]) < tolerance * size
            across = offset - (offset @ found_axis) * found_axis
            assert np.linalg.norm(across) < tolerance * size  # on the moved axis


def test_the_part_is_what_the_properties_compare(part):
    _, faces, reference = part
    assert sorted(p.type for p in reference.primitives) == ["cylinder", "plane", "plane"]
    assert len(faces) == 10_560 and reference.curvature.kmin.shape == (5282,)


@FEW
@given(seed=st.integers(0, 2**16), shift=st.tuples(*[st.floats(-1e3, 1e3)] * 3))
def test_rigid_motion(part, seed, shift):
    vertices, faces, reference = part
    rotation, shift = random_rotation(seed), np.asarray(shift)
    result = curvhist.analyze(curvhist.Mesh(vertices @ rotation.T + shift, faces))
    labels = label_map(reference.segmentation.labels, result.segmentation.labels)
    assert_primitives_moved(result, reference, labels, rotation, 1.0, shift, TOLERANCE)
    for name in ("kmin", "kmax"):
        expected = getattr(reference.curvature, name)
        assert_close(getattr(result.curvature, name), expected, np.nanmax(np.abs(expected)))
    assert_same_histograms(result, reference)


@FEW
@given(exponent=st.floats(-3, 3))
def test_uniform_scale(part, exponent):
    """Curvatures scale as 1 / s; normalized histograms, regions and types do not change."""
    vertices, faces, reference = part
    scale = 10.0**exponent
    result = curvhist.analyze(curvhist.Mesh(scale * vertices, faces))
    labels = label_map(reference.segmentation.labels, result.segmentation.labels)
    assert_primitives_moved(result, reference, labels, np.eye(3), scale, np.zeros(3), TOLERANCE)
    for name in ("kmin", "kmax"):
        expected = getattr(reference.curvature, name)
        found = scale * getattr(result.curvature, name)
        assert_close(found, expected, np.nanmax(np.abs(expected)))
    assert_same_histograms(result, reference)


@FEW
@given(seed=st.integers(0, 2**16))
def test_vertex_face_and_corner_renumbering(part, seed):
    """Vertices and faces shuffled, each face's corners rotated (orientation kept)."""
    vertices, faces, reference = part
    generator = np.random.default_rng(seed)
    vertex_order = generator.permutation(len(vertices))  # new vertex i = old vertex_order[i]
    new_index = np.argsort(vertex_order)
    face_order = generator.permutation(len(faces))
    shifts = generator.integers(0, 3, len(faces))
    corners = (np.arange(3) + shifts[:, None]) % 3
    renumbered = np.take_along_axis(new_index[faces][face_order], corners[face_order], axis=1)
    result = curvhist.analyze(curvhist.Mesh(vertices[vertex_order], renumbered))
    labels_in_old_order = np.empty_like(result.segmentation.labels)
    labels_in_old_order[face_order] = result.segmentation.labels
    labels = label_map(reference.segmentation.labels, labels_in_old_order)
    assert_primitives_moved(result, reference, labels, np.eye(3), 1.0, np.zeros(3), SAMPLED)
    for name in ("kmin", "kmax"):
        expected = getattr(reference.curvature, name)
        found = getattr(result.curvature, name)[new_index]
        assert_close(found, expected, np.nanmax(np.abs(expected)))
    assert_same_histograms(result, reference)
