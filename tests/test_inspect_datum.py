"""3-2-1 datum alignment on a generated part with a known pose: the chamfered box, its x = 40
face tilted and its top dented, moved by a known rigid motion; the datums (the z = 0, y = 0
and x = 0 faces) put it back to the noise's precision."""

from __future__ import annotations

import math

import numpy as np
import pytest

from curvhist.errors import MeshError
from curvhist.inspect import Tolerances, inspect_part
from curvhist.inspect.datum import datum_translation
from curvhist.mesh import Mesh
from support import random_rotation
from test_inspect import SIZE, chamfered_box, noisy


def _label_of(vertices, faces, labels, axis, value):
    on = np.all(np.isclose(vertices[faces][:, :, axis], value), axis=1)
    return int(np.bincount(labels[on]).argmax())


@pytest.fixture(scope="module")
def moved_part():
    vertices, faces, labels = chamfered_box()
    changed = vertices.copy()
    side = np.isclose(vertices[:, 0], SIZE[0])
    changed[side, 0] += (vertices[side, 1] - SIZE[1] / 2) * math.tan(math.radians(1.0))
    top = np.isclose(vertices[:, 2], SIZE[2])
    changed[top, 2] += 0.3 * np.exp(-(((vertices[top, 0] - 15) / 8) ** 2))
    rotation, shift = random_rotation(31), np.array([12.0, -70.0, 33.0])
    scan = Mesh(noisy(changed, faces, 0.01, seed=32) @ rotation.T + shift, faces)
    return vertices, faces, labels, scan, rotation, shift


def _pose_error(transform, rotation, shift):
    """(degrees, mm) between a scan-to-nominal transform and the inverse of the motion."""
    transform = np.asarray(transform)
    turned = transform[:3, :3] @ rotation
    angle = math.degrees(math.acos(np.clip((np.trace(turned) - 1) / 2, -1, 1)))
    origin = transform[:3, :3] @ shift + transform[:3, 3]  # where the nominal origin lands
    return angle, float(np.linalg.norm(origin))


def test_automatic_datums_recover_the_known_pose(moved_part):
    vertices, faces, labels, scan, rotation, shift = moved_part
    document = inspect_part(scan, Mesh(vertices, faces), scan_labels=labels, nominal_labels=labels)
    datums = document["datum_alignment"]
    expected = [_label_of(vertices, faces, labels, axis, 0.0) for axis in (2, 1, 0)]
    assert [d["nominal_region"] for d in datums["datums"]] == expected
    assert [d["name"] for d in datums["datums"]] == ["A", "B", "C"]
    assert datums["source"] == "automatic"
    angle, offset = _pose_error(datums["transform"], rotation, shift)
    assert angle < 0.01 and offset < 0.01, (angle, offset)
    # the datum frame sits on the datum faces: their deviations are noise only, where the
    # best fit shares the tilt and the dent among all faces
    assert abs(datums["mean"]) < 0.05


def test_named_datums_from_the_tolerance_file(moved_part):
    vertices, faces, labels, scan, rotation, shift = moved_part
    named = [_label_of(vertices, faces, labels, axis, 0.0) for axis in (0, 2, 1)]
    tolerances = Tolerances({"datums": {"A": f"N{named[0]}", "B": f"N{named[1]}", "C": named[2]}})
    document = inspect_part(
        scan, Mesh(vertices, faces), tolerances, scan_labels=labels, nominal_labels=labels
    )
    datums = document["datum_alignment"]
    assert datums["source"] == "tolerance file"
    assert [d["nominal_region"] for d in datums["datums"]] == named
    angle, offset = _pose_error(datums["transform"], rotation, shift)
    assert angle < 0.01 and offset < 0.01, (angle, offset)


def test_sequential_translation_keeps_what_earlier_datums_fixed():
    # A: z = 1; B: a plane at 45 deg in x-z (only its x part is free): x + z = 3 -> x = 2;
    # C: an axis along z through (5, 7): fixes y = 7 (x is taken)
    rows_a, rows_b = np.array([[0.0, 0, 1]]), np.array([[1.0, 0, 1]]) / math.sqrt(2)
    rows_c = np.array([[1.0, 0, 0], [0, 1.0, 0]])
    t = datum_translation(
        [(rows_a, np.array([1.0])), (rows_b, np.array([3 / math.sqrt(2)])), (rows_c, [5.0, 7.0])]
    )
    assert np.allclose(t, [2.0, 7.0, 1.0])


@pytest.mark.parametrize("table", [{"D": "N1"}, {"A": "plane"}])
def test_bad_datum_tables_are_refused(table):
    with pytest.raises(MeshError, match="datums"):
        Tolerances({"datums": table})
