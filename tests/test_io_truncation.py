"""Files cut short at a line boundary (a copy interrupted, a download stopped), for the two
formats that state no counts: ASCII STL and OBJ (docs/loading.md, "Files cut short").

ASCII STL closes every facet and the solid with keywords, so every cut is refused and the
message says what is missing. OBJ has neither counts nor an end: a cut at a line end is a valid
OBJ. A cut in the vertex list leaves no faces (refused); a cut in the face list that leaves
vertices no face uses is warned about with the hint that the file may be cut short; a cut
that leaves every vertex used cannot be told from a whole file and loads.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import trimesh

import curvhist
from conftest import icosphere

#: The keyword each line of an ASCII STL facet starts with, and what a facet cut after that
#: line is missing next (None: the facet is complete).
NEXT_AFTER = {
    "facet": "outer",
    "outer": "vertex",
    "endloop": "endfacet",
    "endfacet": None,
}


@pytest.fixture(scope="module")
def small_sphere():
    return icosphere(10.0, 0)  # 12 vertices, 20 faces


def _lines(text: str) -> list[str]:
    return text.splitlines(keepends=True)


def _load(path):
    """(mesh or None, MeshError message or None, warning messages)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            return curvhist.load(path), None, [str(w.message) for w in caught]
        except curvhist.MeshError as error:
            return None, str(error), [str(w.message) for w in caught]


def _expected_missing(kept: list[str]) -> str | None:
    """What the facet the kept lines stop in lacks, from the last facet line kept."""
    facet_lines = [line.split()[0] for line in kept if line.strip()]
    last = facet_lines[-1]
    if last == "vertex":
        vertices_kept = facet_lines[::-1].index("outer")  # vertex lines since 'outer loop'
        return "vertex" if vertices_kept < 3 else "endloop"
    return NEXT_AFTER.get(last)


def test_an_ascii_stl_cut_at_any_line_end_is_refused_naming_what_is_missing(tmp_path, small_sphere):
    """Cut after each of its 142 lines but the last: refused, naming the line, the facet it
    stops in and the first keyword missing (before, only "without 'endsolid'")."""
    text = trimesh.Trimesh(*small_sphere, process=False).export(file_type="stl_ascii")
    lines = _lines(text)
    path = tmp_path / "cut.stl"
    for cut in range(1, len(lines)):
        kept = lines[:cut]
        path.write_text("".join(kept))
        mesh, error, _ = _load(path)
        assert mesh is None, f"cut after line {cut} loaded"
        if cut == 1:  # 'solid' alone: no facet at all
            assert "after facet 0" in error
            continue
        facets = sum(line.startswith("endfacet") for line in kept)
        missing = _expected_missing(kept)
        last_line = max(i for i, line in enumerate(kept, 1) if line.strip())
        where = f"cut.stl: the file is truncated: it ends on line {last_line} "
        if missing is None:
            assert error == where + f"after facet {facets} of its last solid, without 'endsolid'"
        else:
            inside = f"inside facet {facets + 1} (no '{missing}'), without 'endsolid'"
            assert error == where + inside


def test_an_ascii_stl_cut_inside_a_line_is_refused(tmp_path, small_sphere):
    text = trimesh.Trimesh(*small_sphere, process=False).export(file_type="stl_ascii")
    middle = text.index("vertex", len(text) // 2) + 10  # inside a vertex's numbers
    path = tmp_path / "cut.stl"
    path.write_text(text[:middle])
    mesh, error, _ = _load(path)
    assert mesh is None and "truncated" in error and "(no 'vertex')" in error


def _obj(vertices: np.ndarray, faces: np.ndarray) -> str:
    """Faces in the order a writer that emits each face once its last vertex is written
    would use (by highest corner), so a cut of the face list orphans the last vertices."""
    faces = faces[np.argsort(faces.max(axis=1), kind="stable")]
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}\n" for x, y, z in vertices]
    return "".join(lines + ["f " + " ".join(str(i + 1) for i in f) + "\n" for f in faces])


def test_an_obj_cut_at_a_line_end_is_refused_warned_or_undetectable(tmp_path):
    """Every cut of the sphere OBJ: in the vertex list, refused (no faces); in the face list,
    loaded with a warning that names the unused vertices and the possible cut exactly when
    some vertex lost all its faces, else loaded silently (a valid OBJ, nothing to detect)."""
    vertices, faces = icosphere(10.0, 1)  # 42 vertices, 80 faces
    lines = _lines(_obj(vertices, faces))
    path = tmp_path / "cut.obj"
    outcomes = {"refused": 0, "warned": 0, "silent": 0}
    for cut in range(1, len(lines)):
        kept = lines[:cut]
        path.write_text("".join(kept))
        mesh, error, warned = _load(path)
        face_lines = [line for line in kept if line.startswith("f ")]
        if not face_lines:
            assert error == "cut.obj: the file holds no faces, curvhist needs a triangle mesh"
            outcomes["refused"] += 1
            continue
        if mesh is None:  # a few faces: no shared edge or no vertex surrounded by faces
            assert "share an edge" in error or "no curvature is defined" in error, error
            outcomes["refused"] += 1
            continue
        used = {int(i) for line in face_lines for i in line.split()[1:]}
        unused = len(vertices) - len(used)
        assert mesh.face_count == len(face_lines)
        if unused:
            hint = "(an OBJ states no counts: if the file was cut short, its last faces are "
            hint += "missing)"
            assert warned == [f"cut.obj: dropped {unused} unreferenced vertices {hint}"]
            outcomes["warned"] += 1
        else:
            assert warned == []
            outcomes["silent"] += 1
    assert outcomes["warned"] > 0 and outcomes["silent"] > 0 and outcomes["refused"] >= 42


def test_an_obj_cut_inside_its_last_line(tmp_path):
    """A last line cut mid-statement: too few corners or coordinates are refused; a corner
    cut mid-number ("f 4 5 6" from "f 4 5 67") is a valid statement and loads (documented)."""
    body = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n"
    cases = {
        "f 1 2 3\nf 1 3": "at least 3 corners",
        "f 1 2 3\nv 0.5 0.5": "a vertex needs 3 coordinates",
        "f 1 2 3\nf 1 3 4\nf 2 3 4": None,  # from "f 2 3 41": an existing vertex
    }
    path = tmp_path / "cut.obj"
    for tail, refusal in cases.items():
        path.write_text(body + tail)  # no final newline: the cut
        mesh, error, _ = _load(path)
        if refusal is None:
            assert mesh is not None and mesh.face_count == 3
        else:
            assert mesh is None and refusal in error, error
