"""The mesh held once (issue 13): numpy's vertices and faces view the core mesh's arrays, for
loaded and for user-made meshes, with the values and the safety of separate copies."""

import numpy as np
import pytest

import curvhist
from support import SAMPLE, icosphere


def _views_core(array: np.ndarray) -> bool:
    """The array does not own its memory: something else (the core mesh) does."""
    return not array.flags.owndata and array.base is not None


def test_loaded_faces_are_int32_views_equal_to_the_file():
    mesh = curvhist.load(SAMPLE)
    assert mesh.faces.dtype == np.int32 and mesh.faces.shape == (mesh.face_count, 3)
    assert _views_core(mesh.faces) and _views_core(mesh.vertices)
    raw = curvhist.io.read_mesh_file(SAMPLE)
    assert not mesh.repairs.changed_anything  # so the file's faces come back unchanged
    np.testing.assert_array_equal(mesh.faces, raw.faces)


def test_a_user_mesh_views_the_core_copy_and_ignores_later_changes():
    vertices, faces = icosphere()
    mesh = curvhist.Mesh(vertices, faces)
    assert mesh.faces.dtype == np.int32 and _views_core(mesh.faces)
    np.testing.assert_array_equal(mesh.faces, faces)
    np.testing.assert_array_equal(mesh.vertices, vertices)
    faces[0] = [1, 2, 3]
    vertices[0] = 1e6
    assert not np.array_equal(mesh.faces[0], faces[0])
    assert mesh.vertices[0, 0] != 1e6
    assert mesh.mean_edge_length < 10  # the core's copy did not change either


def test_the_views_are_read_only_and_outlive_their_mesh():
    mesh = curvhist.Mesh(*icosphere())
    with pytest.raises(ValueError):
        mesh.faces[0, 0] = 1
    faces, expected = mesh.faces, mesh.faces.copy()
    del mesh  # the view keeps the core mesh alive
    np.testing.assert_array_equal(faces, expected)


def test_label_regions_vertex_counts_are_exact_with_int32_faces():
    # label_regions' vertex counts pair a label with a vertex index in int64
    from curvhist.pipeline import label_regions

    mesh = curvhist.Mesh(*icosphere())
    labels = np.arange(mesh.face_count) % 7
    regions = label_regions(mesh, labels).regions
    assert sum(r.face_count for r in regions) == mesh.face_count
    for region in regions:
        corners = mesh.faces[labels == region.label]
        assert region.vertex_count == len(np.unique(corners))
