"""A STEP file as the nominal of ``curvhist inspect`` (the optional extra ``curvhist[step]``):
a box with a through hole made with OpenCASCADE, written as STEP, read back as exact
primitives; a noisy, moved tessellation of it inspected against it. Skipped without
``cadquery-ocp``; without it a STEP nominal is one line of error."""

from __future__ import annotations

import numpy as np
import pytest

from curvhist.errors import MeshError
from support import random_rotation, rng

SIZE = (40.0, 30.0, 20.0)
HOLE = (20.0, 15.0, 6.0)  # centre x, y and radius of the hole along z


def _write_step(path) -> None:
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Cut
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox, BRepPrimAPI_MakeCylinder
    from OCP.gp import gp_Ax2, gp_Dir, gp_Pnt
    from OCP.STEPControl import STEPControl_AsIs, STEPControl_Writer

    box = BRepPrimAPI_MakeBox(*SIZE).Shape()
    axis = gp_Ax2(gp_Pnt(HOLE[0], HOLE[1], -1.0), gp_Dir(0, 0, 1))
    hole = BRepPrimAPI_MakeCylinder(axis, HOLE[2], SIZE[2] + 2).Shape()
    writer = STEPControl_Writer()
    writer.Transfer(BRepAlgoAPI_Cut(box, hole).Shape(), STEPControl_AsIs)
    writer.Write(str(path))


@pytest.fixture(scope="module")
def step_file(tmp_path_factory):
    pytest.importorskip("OCP", reason="the optional extra curvhist[step] (cadquery-ocp)")
    path = tmp_path_factory.mktemp("step") / "holed_box.step"
    _write_step(path)
    return path


def test_a_step_nominal_has_the_exact_primitives(step_file):
    from curvhist.inspect.step import read_step

    sheet = read_step(step_file, max_edge=2.0)
    types = sorted(r.type for r in sheet.regions.values())
    assert types.count("plane") == 6 and types.count("cylinder") >= 1
    diameters = [f for f in sheet.features if f["kind"] == "diameter"]
    assert diameters and all(abs(f["measured"] - 2 * HOLE[2]) < 1e-9 for f in diameters)
    assert all(f["U"] == 0.0 for f in diameters)
    distances = sorted(f["measured"] for f in sheet.features if f["kind"] == "distance")
    for size in SIZE:  # the thicknesses between parallel faces, exactly
        assert min(abs(d - size) for d in distances) < 1e-9
    for region in sheet.regions.values():  # plane normals point out of the material
        if region.type == "plane":
            normal, offset = region.fit.params["normal"], region.fit.params["offset"]
            centre = np.array(SIZE) / 2
            assert normal @ centre - offset < 0


def test_a_scan_inspected_against_the_step_nominal_passes(step_file, tmp_path):
    from curvhist.inspect import inspect_part
    from curvhist.inspect.step import read_step
    from curvhist.mesh import Mesh

    nominal = read_step(step_file, max_edge=1.5)
    vertices = np.asarray(nominal.mesh.vertices, float)
    faces = np.asarray(nominal.mesh.faces)
    normals = nominal.mesh.vertex_normals()
    noisy = vertices + normals * rng(1).normal(0, 0.005, (len(vertices), 1))
    scan = Mesh(noisy @ random_rotation(3).T + [5.0, -7.0, 2.0], faces)
    document = inspect_part(scan, nominal, out_dir=tmp_path / "out")
    assert document["alignment"]["rms"] < 0.02
    assert document["verdict"] != "fail"
    judged = [r for r in document["features"] if r["decision"] in ("pass", "fail", "undecided")]
    assert any(r["kind"] == "diameter" for r in judged)


def test_without_the_extra_a_step_nominal_is_one_clear_error(tmp_path, monkeypatch):
    import sys

    from curvhist.inspect import load_nominal

    path = tmp_path / "part.step"
    path.write_text("ISO-10303-21;\nEND-ISO-10303-21;\n")
    for name in [n for n in sys.modules if n == "OCP" or n.startswith("OCP.")] + ["OCP"]:
        monkeypatch.setitem(sys.modules, name, None)  # import OCP... raises ImportError
    with pytest.raises(MeshError, match=r"curvhist\[step\]"):
        load_nominal(path)


def test_the_weld_merges_nodes_on_either_side_of_a_rounding_cell():
    """Two copies of a shared border node 0.2 tolerance apart across a cell edge of the
    rounding grid the weld once used (it kept them apart: a crack along the face border);
    the core's weld merges them and keeps the faces' labels. No OpenCASCADE needed."""
    from curvhist.inspect.step import weld

    share = 1e-7
    square = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    diagonal = float(np.linalg.norm(np.ptp(square, axis=0)))
    cell_edge = (0.4 + 1e4) * share * diagonal  # 0.1 cell from a cell edge of the grid
    shared = np.array([cell_edge, 0.5, 0.0])
    nudged = shared + [0.2 * share * diagonal, 0, 0]
    points = np.vstack([square, shared, nudged])
    corners = np.array([[0, 1, 4], [1, 2, 4], [2, 3, 5], [3, 0, 5]])
    labels = np.array([7, 7, 9, 9])
    welded, faces, kept = weld(points, corners, labels, share)
    assert len(welded) == 5
    assert faces.max() == 4 and sorted(kept) == [7, 7, 9, 9]
