"""Strict loading: header and body must agree, near-duplicate vertices are welded, unusable
meshes and bad arrays are refused, and every message names the file in the user's terms.

Each test here failed on main before the strict readers (issue 10): the file loaded silently
with data lost, or the message leaked numpy, trimesh or errno wording.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest
import trimesh

import curvhist
from conftest import icosphere
from curvhist.io import write_ply

LEAKED_WORDS = ("unmatched data", "reshape", "allow_pickle", "Errno", "out of bounds for axis")


@pytest.fixture(scope="module")
def sphere():
    return icosphere(10.0, 1)  # 42 vertices, 80 faces


def ascii_ply(vertices, faces, *, vertex_count=None, face_count=None, face_lines=None) -> str:
    """An ASCII PLY whose header may declare other counts than the body holds."""
    header = [
        "ply",
        "format ascii 1.0",
        f"element vertex {len(vertices) if vertex_count is None else vertex_count}",
        "property float x",
        "property float y",
        "property float z",
        f"element face {len(faces) if face_count is None else face_count}",
        "property list uchar int vertex_indices",
        "end_header",
    ]
    body = [" ".join(f"{c:.6f}" for c in p) for p in vertices]
    body += face_lines or ["3 " + " ".join(map(str, f)) for f in faces]
    return "\n".join(header + body) + "\n"


def write(tmp_path: Path, name: str, content) -> Path:
    path = tmp_path / name
    path.write_bytes(content.encode() if isinstance(content, str) else content)
    return path


def load_error(path, **options) -> str:
    with pytest.raises(curvhist.MeshError) as caught:
        curvhist.load(path, **options)
    message = str(caught.value)
    assert message.startswith(Path(path).name) or str(path) in message, message
    assert not any(word in message for word in LEAKED_WORDS), message
    return message


# ---- ASCII PLY: header counts against the body -------------------------------------------------


def test_ascii_ply_declaring_more_vertices_than_present_is_refused(tmp_path, sphere):
    path = write(tmp_path, "more_vertices.ply", ascii_ply(*sphere, vertex_count=47))
    message = load_error(path)
    assert "47 vertices and 80 faces" in message and "122 lines" in message
    assert "line 52" in message  # the first face line, read as the 43rd vertex


def test_ascii_ply_declaring_fewer_faces_than_present_is_refused(tmp_path, sphere):
    path = write(tmp_path, "fewer_faces.ply", ascii_ply(*sphere, face_count=70))
    message = load_error(path)
    assert "70 faces" in message and "10 lines after the last face" in message


def test_ascii_ply_declaring_more_faces_than_present_is_refused(tmp_path, sphere):
    path = write(tmp_path, "more_faces.ply", ascii_ply(*sphere, face_count=90))
    message = load_error(path)
    assert "90 faces" in message and "truncated" in message


def test_ascii_ply_declaring_a_billion_faces_with_one_present_is_refused(tmp_path, sphere):
    vertices, faces = sphere
    path = write(tmp_path, "huge.ply", ascii_ply(vertices, faces[:1], face_count=10**9))
    assert "1000000000 faces" in load_error(path)


def test_ascii_ply_face_with_a_missing_index_is_refused(tmp_path, sphere):
    vertices, faces = sphere
    lines = ["3 " + " ".join(map(str, f)) for f in faces]
    lines[5] = "3 1 2"
    path = write(tmp_path, "short_face.ply", ascii_ply(vertices, faces, face_lines=lines))
    assert "line 57" in load_error(path)


def test_ascii_ply_polygons_are_triangulated_with_their_properties(tmp_path):
    text = "\n".join(
        [
            "ply",
            "format ascii 1.0",
            "element vertex 5",
            "property double x",
            "property double y",
            "property double z",
            "element face 2",
            "property list uchar int vertex_indices",
            "property int segment",
            "end_header",
            "0 0 0",
            "1 0 0",
            "1 1 0",
            "0 1 0",
            "0.5 0.5 1",
            "4 0 1 2 3 7",
            "3 0 1 4 9",
            "",
        ]
    )
    raw = curvhist.io.read_mesh_file(write(tmp_path, "quads.ply", text))
    assert raw.faces.tolist() == [[0, 1, 2], [0, 2, 3], [0, 1, 4]]
    assert raw.face_attributes["segment"].tolist() == [7, 7, 9]


def test_ascii_ply_header_errors_name_the_header_line(tmp_path, sphere):
    text = ascii_ply(*sphere).replace("element vertex 42", "element vertex forty-two")
    assert "header line 3" in load_error(write(tmp_path, "words.ply", text))
    text = ascii_ply(*sphere).replace("format ascii 1.0\n", "")
    assert "no format line" in load_error(write(tmp_path, "noformat.ply", text))
    text = ascii_ply(*sphere).replace("format ascii 1.0", "format")
    assert "header line 2" in load_error(write(tmp_path, "bareformat.ply", text))


# ---- binary formats ----------------------------------------------------------------------------


def stl_with_count(vertices, faces, count: int) -> bytes:
    data = trimesh.Trimesh(vertices, faces, process=False).export(file_type="stl")
    return data[:80] + struct.pack("<I", count) + data[84:]


def test_binary_stl_count_below_the_triangles_held_is_refused(tmp_path, sphere):
    path = write(tmp_path, "low.stl", stl_with_count(*sphere, 75))
    message = load_error(path)
    assert "75 triangles" in message and "holds 80" in message


def test_binary_stl_count_above_the_triangles_held_is_refused(tmp_path, sphere):
    message = load_error(write(tmp_path, "high.stl", stl_with_count(*sphere, 85)))
    assert "85 triangles" in message and "holds 80" in message


def test_binary_ply_declaring_fewer_faces_than_present_is_refused(tmp_path, sphere):
    write_ply(tmp_path / "whole.ply", *sphere)
    data = (tmp_path / "whole.ply").read_bytes().replace(b"element face 80", b"element face 70")
    message = load_error(write(tmp_path, "fewer.ply", data))
    assert "70 faces" in message and "follow the last face" in message


def test_binary_ply_out_of_range_index_names_the_face(tmp_path, sphere):
    vertices, faces = sphere
    bad = faces.copy()
    bad[7, 1] = 99
    write_ply(tmp_path / "index.ply", vertices, bad)
    message = load_error(tmp_path / "index.ply")
    assert "triangle 7 refers to vertex 99" in message and "numbered 0 to 41" in message


# ---- OFF, OBJ and ASCII STL: what trimesh let through -------------------------------------------


def off_text(vertices, faces, vertex_count=None, face_count=None) -> str:
    nv = len(vertices) if vertex_count is None else vertex_count
    nf = len(faces) if face_count is None else face_count
    lines = ["OFF", f"{nv} {nf} 0"]
    lines += [" ".join(f"{c:.6f}" for c in p) for p in vertices]
    lines += ["3 " + " ".join(map(str, f)) for f in faces]
    return "\n".join(lines) + "\n"


def test_off_with_missing_faces_is_refused(tmp_path, sphere):
    message = load_error(write(tmp_path, "short.off", off_text(*sphere, face_count=81)))
    assert "42 vertices and 81 faces" in message and "truncated" in message


def obj_text(vertices, faces) -> str:
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in vertices]
    lines += ["f " + " ".join(str(i + 1) for i in f) for f in faces]
    return "\n".join(lines) + "\n"


def test_obj_index_zero_is_refused_not_wrapped_to_the_last_vertex(tmp_path, sphere):
    text = obj_text(*sphere).replace("\nf 1 ", "\nf 0 ", 1)
    assert "vertex index 0 (OBJ counts from 1)" in load_error(write(tmp_path, "zero.obj", text))


def test_obj_index_beyond_the_vertices_is_given_as_written(tmp_path, sphere):
    text = obj_text(*sphere) + "f 1 2 43\n"
    message = load_error(write(tmp_path, "beyond.obj", text))
    assert "line 123" in message and "vertex 43" in message and "42 vertices" in message


def test_obj_face_with_two_corners_is_refused_not_dropped(tmp_path, sphere):
    text = obj_text(*sphere) + "f 1 2\n"
    assert "at least 3 corners" in load_error(write(tmp_path, "two.obj", text))


def test_obj_number_errors_name_the_line_and_value(tmp_path, sphere):
    text = obj_text(*sphere).replace("v ", "v 1x ", 1).replace("v 1x ", "v ", 1)
    lines = text.splitlines()
    lines[3] = "v 1.0 x 0.5"
    message = load_error(write(tmp_path, "letter.obj", "\n".join(lines) + "\n"))
    assert "line 4: 'x' is not a number" in message


def test_obj_unknown_statement_is_refused(tmp_path, sphere):
    text = obj_text(*sphere).replace("v ", "w ", 1)  # a flipped byte would drop a vertex
    assert "line 1: 'w' is not an OBJ statement" in load_error(write(tmp_path, "w.obj", text))


def test_obj_negative_indices_slashes_and_quads(tmp_path):
    text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1 4/1\nf -4//1 -3//1 -1//1\n"
    raw = curvhist.io.read_mesh_file(write(tmp_path, "quad.obj", text))
    assert raw.faces.tolist() == [[0, 1, 2], [0, 2, 3], [0, 1, 3]]


def ascii_stl(vertices, faces) -> str:
    return trimesh.Trimesh(vertices, faces, process=False).export(file_type="stl_ascii")


def test_ascii_stl_without_endsolid_is_refused(tmp_path, sphere):
    text = ascii_stl(*sphere)
    cut = text[: text.rindex("endfacet")]
    assert "without 'endsolid'" in load_error(write(tmp_path, "cut.stl", cut))


def test_ascii_stl_facet_with_two_vertices_is_refused(tmp_path, sphere):
    text = ascii_stl(*sphere)
    start = text.index("vertex", text.index("facet", 200))
    end = text.index("\n", start) + 1
    message = load_error(write(tmp_path, "two.stl", text[:start] + text[end:]))
    assert "facet" in message and "line" in message


# ---- near-duplicate vertices -------------------------------------------------------------------


def jittered_soup_obj(vertices, faces, jitter: float, seed: int = 0) -> str:
    soup = vertices[faces].reshape(-1, 3)
    soup = soup + np.random.default_rng(seed).uniform(-jitter, jitter, soup.shape)
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in soup.tolist()]
    lines += [f"f {3 * i + 1} {3 * i + 2} {3 * i + 3}" for i in range(len(faces))]
    return "\n".join(lines) + "\n"


def test_near_duplicate_soup_is_welded_and_reported(tmp_path, sphere):
    vertices, faces = sphere
    path = write(tmp_path, "near.obj", jittered_soup_obj(vertices, faces, 1e-12))
    with pytest.warns(UserWarning, match="welded 198 vertices closer than 1e-09"):
        mesh = curvhist.load(path)
    assert (mesh.vertex_count, mesh.face_count) == (42, 80)
    assert mesh.repairs.near_welded_vertices == 198 and mesh.repairs.closed_components == 1
    assert mesh.repairs.to_dict()["near_welded_vertices"] == 198
    assert curvhist.curvature(mesh).undefined_count == 0


def test_soup_beyond_the_tolerance_is_refused_with_the_tolerance_that_welds_it(tmp_path, sphere):
    vertices, faces = sphere
    path = write(tmp_path, "far.obj", jittered_soup_obj(vertices, faces, 1e-6))
    message = load_error(path)
    assert "no two of its 80 triangles share an edge" in message
    suggested = float(message.split("weld_tolerance=")[1].split()[0])
    with pytest.warns(UserWarning, match="welded"):
        mesh = curvhist.load(path, weld_tolerance=suggested)
    assert mesh.vertex_count == 42 and mesh.repairs.closed_components == 1


def test_weld_tolerance_zero_keeps_near_copies_apart(tmp_path, sphere):
    path = write(tmp_path, "near.obj", jittered_soup_obj(*sphere, 1e-12))
    assert "share an edge" in load_error(path, weld_tolerance=0)
    with pytest.raises(ValueError, match="weld_tolerance"):
        curvhist.load(path, weld_tolerance=-1)


def test_meshes_without_near_duplicates_report_as_before(tmp_path, sphere):
    write_ply(tmp_path / "clean.ply", *sphere)
    mesh = curvhist.load(tmp_path / "clean.ply")
    assert "near_welded_vertices" not in mesh.repairs.to_dict()
    assert mesh.repairs.near_welded_vertices == 0


# ---- arrays and objects Python users hold ------------------------------------------------------


def test_float_faces_with_fractions_and_bool_faces_are_refused(sphere):
    vertices, faces = sphere
    with pytest.raises(curvhist.MeshError, match="whole numbers"):
        curvhist.Mesh(vertices, faces + 0.5)
    with pytest.raises(curvhist.MeshError, match="bool"):
        curvhist.Mesh(vertices, np.ones((3, 3), bool))
    mesh = curvhist.Mesh(vertices, faces.astype(float))  # whole floats are indices
    assert np.array_equal(mesh.faces, faces)


def test_trimesh_objects_and_pairs_are_meshes(sphere):
    vertices, faces = sphere
    tri = trimesh.Trimesh(vertices, faces, process=False)
    for source in (tri, (vertices, faces), [vertices, faces]):
        mesh = curvhist.Mesh(source)
        assert np.array_equal(mesh.faces, faces) and np.allclose(mesh.vertices, vertices)
    reference = curvhist.curvature(curvhist.Mesh(vertices, faces)).mean
    assert np.allclose(curvhist.curvature(tri).mean, reference)
    assert np.allclose(curvhist.curvature((vertices, faces)).mean, reference)
    with pytest.raises(TypeError, match="expected a curvhist.Mesh"):
        curvhist.curvature(42)


def test_pipeline_functions_take_mesh_like_objects(sphere):
    vertices, faces = sphere
    analysis = curvhist.analyze((vertices, faces))
    assert analysis.mesh.face_count == 80
    segmentation = curvhist.segment(trimesh.Trimesh(vertices, faces, process=False))
    assert len(segmentation.labels) == 80
    found = curvhist.primitives((vertices, faces), segmentation)
    assert curvhist.quality((vertices, faces), segmentation, found=found).verdict


def test_reprs_are_short(tmp_path, sphere):
    mesh = curvhist.Mesh(*sphere)
    assert repr(mesh) == "Mesh(42 vertices, 80 faces)"
    assert repr(mesh.repairs) == "RepairReport(nothing repaired)"
    quality = curvhist.quality(mesh)
    assert len(repr(quality)) < 2000


def test_package_ships_py_typed():
    assert (Path(curvhist.__file__).parent / "py.typed").is_file()


# ---- messages in the user's terms --------------------------------------------------------------


def test_a_folder_is_called_a_folder(tmp_path):
    folder = tmp_path / "scan.stl"
    folder.mkdir()
    assert "is a folder" in load_error(folder)


def test_unreadable_file_gives_the_reason_without_errno(tmp_path, sphere, monkeypatch):
    path = tmp_path / "locked.ply"
    write_ply(path, *sphere)

    def refuse(self):
        raise PermissionError(13, "Permission denied", str(self))

    monkeypatch.setattr(Path, "read_bytes", refuse)
    message = load_error(path)
    assert "permission denied" in message


def test_labels_files_are_read_in_plain_words(tmp_path):
    from curvhist.labels import read_labels

    np.save(tmp_path / "objects.npy", np.array([{"a": 1}], dtype=object))
    with pytest.raises(curvhist.MeshError) as caught:
        read_labels(tmp_path / "objects.npy")
    assert "allow_pickle" not in str(caught.value) and "objects.npy" in str(caught.value)
    folder = tmp_path / "labels.npy"
    folder.mkdir()
    with pytest.raises(curvhist.MeshError, match="is a folder"):
        read_labels(folder)
    np.save(tmp_path / "short.npy", np.arange(3))
    with pytest.raises(curvhist.MeshError, match="one integer per face"):
        read_labels(tmp_path / "short.npy", 80)
    np.save(tmp_path / "good.npy", np.array([1, 2, 3]))
    assert read_labels(tmp_path / "good.npy").tolist() == [1, 2, 3]


def test_all_degenerate_faces_are_called_degenerate_not_empty(tmp_path):
    write_ply(tmp_path / "flat.ply", np.zeros((4, 3)), np.array([[0, 1, 2], [1, 2, 3]]))
    assert "all 2 faces are degenerate" in load_error(tmp_path / "flat.ply")


def test_cli_weld_tolerance_flag_welds_a_far_soup(tmp_path, sphere):
    """``--weld-tolerance`` reaches the loader: refused in one line by default, welded with it,
    and an out-of-range value is a one-line usage error."""
    from support import run_cli

    path = write(tmp_path, "far.obj", jittered_soup_obj(*sphere, 1e-6))
    refused = run_cli("segment", str(path), "-o", str(tmp_path / "a"), "-q")
    assert refused.returncode == 2 and "weld_tolerance" in refused.stderr
    welded = run_cli(
        "segment", str(path), "-o", str(tmp_path / "b"), "-q", "--weld-tolerance", "1e-5"
    )
    assert welded.returncode == 0, welded.stderr
    assert np.load(tmp_path / "b" / "labels.npy").shape == (80,)
    bad = run_cli("curvature", str(path), "-o", str(tmp_path / "c.npz"), "--weld-tolerance", "2")
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
