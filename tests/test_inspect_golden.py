"""A golden part as the nominal: ``--nominal known_good/inspect.json`` (issue 11, item 2). The
known-good part is a noisy chamfered box; the scans are other noise draws of it, moved."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import trimesh

from curvhist.inspect import Tolerances, inspect_part, load_nominal
from curvhist.mesh import Mesh
from support import random_rotation, run_cli
from test_inspect import SIZE, chamfered_box, noisy

NOISE = 0.02


@pytest.fixture(scope="module")
def golden(tmp_path_factory):
    """(box, folder of the known-good part's inspection)."""
    vertices, faces, labels = chamfered_box()
    folder = tmp_path_factory.mktemp("golden")
    good = Mesh(noisy(vertices, faces, NOISE, seed=11), faces)
    inspect_part(good, out_dir=folder, scan_labels=labels)
    return (vertices, faces, labels), folder


def _tilted(vertices, degrees):
    """The x = 40 face turned ``degrees`` about z."""
    moved = vertices.copy()
    side = np.isclose(vertices[:, 0], SIZE[0])
    moved[side, 0] += (vertices[side, 1] - SIZE[1] / 2) * math.tan(math.radians(degrees))
    return moved, side


def test_golden_folder_holds_the_surface_sample(golden):
    _, folder = golden
    sheet = load_nominal(folder / "inspect.json")
    assert sorted(r.type for r in sheet.regions.values()) == ["plane"] * 7
    assert len(sheet.mesh.vertices) == len(sheet.labels) > 500
    # the golden's features are the nominals, with their values
    document = json.loads((folder / "inspect.json").read_text())
    assert len(sheet.features) == len(document["features"])


def test_a_good_scan_against_the_golden_part_passes_and_aligns(golden):
    (vertices, faces, labels), folder = golden
    rotation, shift = random_rotation(21), np.array([-30.0, 5.0, 60.0])
    scan = Mesh(noisy(vertices, faces, NOISE, seed=12) @ rotation.T + shift, faces)
    document = inspect_part(scan, load_nominal(folder / "inspect.json"), scan_labels=labels)
    assert document["verdict"] != "fail", document["failed"]
    assert document["alignment"]["rms"] == pytest.approx(NOISE, rel=0.15)
    recovered = np.asarray(document["alignment"]["transform"])[:3, :3] @ rotation
    assert math.degrees(math.acos(np.clip((np.trace(recovered) - 1) / 2, -1, 1))) < 0.05
    distances = [f for f in document["features"] if f["kind"] == "distance"]
    assert len(distances) == 3
    for feature in distances:  # against the golden's own measured thickness
        assert abs(feature["deviation"]) <= max(feature["U"], 0.005), feature
    assert not document["missing"]
    assert abs(document["surface"]["mean"]) < 0.005


def test_a_tilted_face_fails_its_angles_against_the_golden_part(golden):
    (vertices, faces, labels), folder = golden
    tilted, side = _tilted(vertices, 0.5)
    scan = Mesh(noisy(tilted, faces, NOISE, seed=13) @ random_rotation(22).T, faces)
    zones = {"perpendicularity": 10.0, "parallelism": 10.0}  # the tilt shows there too
    tolerances = Tolerances({"kinds": {"angle": 0.4} | zones})
    nominal = load_nominal(folder / "inspect.json")
    document = inspect_part(scan, nominal, tolerances, scan_labels=labels)
    failed = [f for f in document["features"] if f["decision"] == "fail"]
    assert failed and {f["kind"] for f in failed} == {"angle"}
    face = int(np.bincount(labels[np.all(side[faces], axis=1)]).argmax())
    for feature in failed:
        assert face in feature["nominal_regions"]
        assert abs(abs(feature["deviation"]) - 0.5) < 0.1


def test_cli_with_a_golden_nominal(golden, tmp_path):
    (vertices, faces, labels), folder = golden
    np.save(tmp_path / "labels.npy", labels)
    tilted, _ = _tilted(vertices, 1.5)
    scan_path = tmp_path / "scan.ply"
    trimesh.Trimesh(noisy(tilted, faces, NOISE, seed=14), faces, process=False).export(scan_path)
    args = ["inspect", str(scan_path), "--labels", str(tmp_path / "labels.npy"), "-q"]
    failing = run_cli(*args, "-o", str(tmp_path / "out"), "--nominal", str(folder / "inspect.json"))
    assert failing.returncode == 3, failing.stderr
    assert (tmp_path / "out" / "deviations.ply").is_file()
    lonely = tmp_path / "lonely"
    lonely.mkdir()
    (lonely / "inspect.json").write_text((folder / "inspect.json").read_text())
    bad = run_cli(*args, "-o", str(tmp_path / "b"), "--nominal", str(lonely / "inspect.json"))
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1, bad.stderr
    assert "surface_sample.npz" in bad.stderr and not (tmp_path / "b").exists()
