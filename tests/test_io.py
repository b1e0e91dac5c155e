"""Reading every supported format, repairs, and a clear MeshError for each kind of bad input."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

import curvhist
from conftest import icosphere
from curvhist.io import write_ply


@pytest.fixture
def sphere():
    return icosphere(10.0, 2)


EXPORTS = {
    "binary-ply": ("ply", {"file_type": "ply", "encoding": "binary"}),
    "ascii-ply": ("ply", {"file_type": "ply", "encoding": "ascii"}),
    "binary-stl": ("stl", {"file_type": "stl"}),
    "ascii-stl": ("stl", {"file_type": "stl_ascii"}),
    "obj": ("obj", {"file_type": "obj"}),
    "off": ("off", {"file_type": "off"}),
}


@pytest.mark.parametrize("variant", sorted(EXPORTS))
def test_every_format_loads_the_same_geometry(tmp_path, sphere, variant):
    vertices, faces = sphere
    suffix, options = EXPORTS[variant]
    exported = trimesh.Trimesh(vertices, faces, process=False).export(**options)
    path = tmp_path / f"sphere.{suffix}"
    path.write_bytes(exported if isinstance(exported, bytes) else exported.encode())
    mesh = curvhist.load(path)
    assert mesh.vertex_count == len(vertices) and mesh.face_count == len(faces)
    if suffix == "stl":  # a soup, welded: same surface, vertex order of first appearance
        distances, _ = trimesh.proximity.ProximityQuery(trimesh.Trimesh(vertices, faces)).vertex(
            mesh.vertices
        )
        assert distances.max() < 1e-5
    else:  # indexed formats keep the file's order (trimesh writes float32 or 8 digits)
        assert np.allclose(mesh.vertices, vertices, atol=1e-5)
        assert np.array_equal(mesh.faces, faces)


def test_binary_stl_soup_is_welded_without_warning(tmp_path, sphere):
    vertices, faces = sphere
    path = tmp_path / "soup.stl"
    trimesh.Trimesh(vertices, faces, process=False).export(path)
    mesh = curvhist.load(path)  # pytest turns warnings into errors: there must be none
    assert mesh.repairs.welded_vertices == 3 * len(faces) - len(vertices)
    assert mesh.repairs.closed_components == 1


def test_ply_face_properties_are_kept(tmp_path, sphere):
    vertices, faces = sphere
    labels = np.arange(len(faces), dtype=np.int32) % 7
    path = tmp_path / "labelled.ply"
    write_ply(path, vertices, faces, face_properties={"segment": labels})
    mesh = curvhist.load(path)
    assert np.array_equal(mesh.face_attributes["segment"], labels)


def test_degenerate_and_duplicate_faces_are_dropped_with_a_warning(tmp_path, sphere):
    vertices, faces = sphere
    bad_faces = np.concatenate([faces, [[0, 0, 1]], faces[:2]])
    path = tmp_path / "bad.ply"
    write_ply(path, vertices, bad_faces)
    with pytest.warns(UserWarning, match="degenerate"):
        mesh = curvhist.load(path)
    assert mesh.repairs.degenerate_faces == 1 and mesh.repairs.duplicate_faces == 2
    assert mesh.face_count == len(faces)
    assert np.array_equal(mesh.face_origin, np.arange(len(faces)))


def test_inconsistent_orientation_is_repaired_outward(tmp_path, sphere):
    vertices, faces = sphere
    flipped = faces.copy()
    flipped[::5] = flipped[::5, ::-1]
    path = tmp_path / "flipped.ply"
    write_ply(path, vertices, flipped[:, ::-1])  # mostly inward, some outward
    with pytest.warns(UserWarning, match="flipped"):
        mesh = curvhist.load(path)
    assert np.array_equal(_canonical(mesh.faces), _canonical(faces))


def _canonical(faces: np.ndarray) -> np.ndarray:
    """Rotate each face so its smallest index comes first (same orientation, same face)."""
    shift = np.argmin(faces, axis=1)
    return np.take_along_axis(faces, (shift[:, None] + np.arange(3)) % 3, axis=1)


def test_non_manifold_mesh_loads(tmp_path):
    # Three triangles on one edge (a "book"), plus an isolated vertex.
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [5, 5, 5]], float)
    faces = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]])
    path = tmp_path / "book.ply"
    write_ply(path, vertices, faces)
    with pytest.warns(UserWarning):
        mesh = curvhist.load(path)
    assert mesh.repairs.non_manifold_edges == 1 and mesh.repairs.unreferenced_vertices == 1
    curv = curvhist.curvature(mesh)
    assert curv.kmin.shape == (5,)


def _write(tmp_path, name, content: bytes):
    path = tmp_path / name
    path.write_bytes(content)
    return path


@pytest.mark.parametrize(
    "name,content,message",
    [
        ("missing.ply", None, "not found"),
        ("mesh.xyz", b"1 2 3\n", "unknown mesh format"),
        ("empty.stl", b"", "empty"),
        ("short.stl", b"\0" * 80 + (10).to_bytes(4, "little") + b"\1" * 30, "truncated"),
    ],
)
def test_bad_files_raise_mesh_error(tmp_path, name, content, message):
    path = tmp_path / name if content is None else _write(tmp_path, name, content)
    with pytest.raises(curvhist.MeshError, match=message):
        curvhist.load(path)


def test_truncated_binary_ply_raises_mesh_error(tmp_path, sphere):
    path = tmp_path / "whole.ply"
    write_ply(path, *sphere)
    data = path.read_bytes()
    cut = _write(tmp_path, "cut.ply", data[: len(data) - 100])
    with pytest.raises(curvhist.MeshError, match="truncated"):
        curvhist.load(cut)


def test_truncated_stl_header_count_raises(tmp_path, sphere):
    path = tmp_path / "whole.stl"
    trimesh.Trimesh(*sphere, process=False).export(path)
    data = path.read_bytes()
    with pytest.raises(curvhist.MeshError, match="truncated"):
        curvhist.load(_write(tmp_path, "cut.stl", data[:-120]))


def test_nan_coordinates_and_bad_indices_raise_mesh_error(tmp_path, sphere):
    vertices, faces = sphere
    with_nan = vertices.copy()
    with_nan[3, 1] = np.nan
    write_ply(tmp_path / "nan.ply", with_nan, faces)
    with pytest.raises(curvhist.MeshError, match="NaN"):
        curvhist.load(tmp_path / "nan.ply")
    bad = faces.copy()
    bad[2, 0] = len(vertices) + 10
    write_ply(tmp_path / "index.ply", vertices, bad)
    with pytest.raises(curvhist.MeshError, match="refers to vertex"):
        curvhist.load(tmp_path / "index.ply")
    with pytest.raises(curvhist.MeshError, match="refers to vertex"):
        curvhist.Mesh(vertices, -faces - 1)


def test_empty_and_all_degenerate_meshes_raise_mesh_error(tmp_path):
    with pytest.raises(curvhist.MeshError, match="empty"):
        curvhist.Mesh(np.zeros((0, 3)), np.zeros((0, 3), int))
    write_ply(tmp_path / "flat.ply", np.zeros((3, 3)), np.array([[0, 1, 2]]))
    with pytest.raises(curvhist.MeshError, match="flat.ply: its only face is degenerate"):
        curvhist.load(tmp_path / "flat.ply")


def test_wrong_array_shapes_raise_mesh_error():
    with pytest.raises(curvhist.MeshError, match="shape"):
        curvhist.Mesh(np.zeros((4, 2)), np.array([[0, 1, 2]]))


def test_sample_mesh_loads_in_file_order(sample_mesh_path):
    mesh = curvhist.load(sample_mesh_path)
    assert (mesh.vertex_count, mesh.face_count) == (16050, 32112)
    assert mesh.face_origin is None and not mesh.repairs.changed_anything
    assert set(mesh.face_attributes) == {"segment", "primitive"}


def test_written_files_get_the_usual_permissions(tmp_path, sphere):
    import os

    mask = os.umask(0)
    os.umask(mask)
    write_ply(tmp_path / "out.ply", *sphere)
    assert (tmp_path / "out.ply").stat().st_mode & 0o777 == 0o666 & ~mask


def test_binary_files_reach_the_core_as_stored(tmp_path, sphere):
    """A float32 PLY and a binary STL are read as float32 / int32 (no float64 or int64 copy
    at load) and give the mesh their float64 reading gives, widened exactly."""
    from curvhist.io import read_mesh_file

    vertices, faces = sphere[0].astype(np.float32), np.asarray(sphere[1])
    write_ply(tmp_path / "f32.ply", vertices, faces.astype(np.int32))
    trimesh.Trimesh(vertices, faces, process=False).export(tmp_path / "s.stl", file_type="stl")
    for name in ("f32.ply", "s.stl"):
        stored = read_mesh_file(tmp_path / name, as_stored=True)
        wide = read_mesh_file(tmp_path / name)
        assert (stored.vertices.dtype, stored.faces.dtype) == (np.float32, np.int32)
        assert (wide.vertices.dtype, wide.faces.dtype) == (np.float64, np.int64)
        assert np.array_equal(stored.vertices.astype(np.float64), wide.vertices)
    mesh = curvhist.load(tmp_path / "f32.ply")
    assert np.array_equal(mesh.vertices, vertices.astype(np.float64))
    assert np.array_equal(mesh.faces, faces)


def test_a_negative_int32_index_is_refused_by_the_core():
    from curvhist import _core

    vertices = np.eye(3, dtype=np.float32)
    with pytest.raises(curvhist.MeshError, match="face 0"):
        _core.repair_mesh(vertices, np.array([[0, 1, -2]], np.int32))
