"""``curvhist inspect`` on small generated parts: a box with one chamfered corner (seven
planes, no symmetry), its measurement sheet, a bent face, the alignment of a moved partial
scan, the files and the exit codes."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import trimesh

from curvhist.inspect import Tolerances, inspect_part, measure_part
from curvhist.inspect.align import Surface, align
from curvhist.mesh import Mesh
from support import random_rotation, rng, run_cli

SIZE = (40.0, 30.0, 20.0)
CHAMFER = 8.0


def chamfered_box(edge: float = 2.0):
    """(vertices, faces, labels): a 40 x 30 x 20 mm box with its (40, 30, 20) corner cut by a
    plane, triangulated with edges under ``edge`` mm; one label per plane (by face normal)."""
    corners = np.array(
        [[x, y, z] for x in (0, SIZE[0]) for y in (0, SIZE[1]) for z in (0, SIZE[2])]
    )
    far = np.array(SIZE)
    cut = [c for c in corners if not np.allclose(c, far)]
    cut += [far - [CHAMFER, 0, 0], far - [0, CHAMFER, 0], far - [0, 0, CHAMFER]]
    hull = trimesh.convex.convex_hull(np.array(cut, float))
    vertices, faces = trimesh.remesh.subdivide_to_size(hull.vertices, hull.faces, edge)
    normals = trimesh.Trimesh(vertices, faces, process=False).face_normals
    keys = np.round(normals, 3)
    _, labels = np.unique(keys, axis=0, return_inverse=True)
    return np.asarray(vertices), np.asarray(faces), labels.ravel().astype(np.int64)


def noisy(vertices, faces, sigma, seed=0):
    normals = trimesh.Trimesh(vertices, faces, process=False).vertex_normals
    return vertices + normals * rng(seed).normal(0, sigma, (len(vertices), 1))


@pytest.fixture(scope="module")
def box():
    return chamfered_box()


def _features(sheet, kind):
    return [f for f in sheet.features if f["kind"] == kind]


def test_sheet_of_a_noisy_box_measures_its_sizes_within_the_uncertainty(box):
    vertices, faces, labels = box
    sheet = measure_part(Mesh(noisy(vertices, faces, 0.02), faces), labels)
    assert sorted(r.type for r in sheet.regions.values()) == ["plane"] * 7
    distances = sorted(_features(sheet, "distance"), key=lambda f: f["measured"])
    assert len(distances) == 3
    for feature, true in zip(distances, sorted(SIZE)):
        assert abs(feature["measured"] - true) <= max(1.5 * feature["U"], 0.005), feature
    for feature in _features(sheet, "perpendicularity") + _features(sheet, "flatness"):
        assert feature["measured"] <= 0.03, feature
        assert 0 < feature["U"] < 0.05
    # the noise sigma is measured per region, net of the form
    for region in sheet.regions.values():
        if region.fit.count >= 100:
            assert region.noise_sigma == pytest.approx(0.02, rel=0.15)


def test_a_bent_face_shows_as_its_flatness_only(box):
    vertices, faces, labels = box
    moved = vertices.copy()
    top = np.isclose(vertices[:, 2], 0.0)  # the bottom face z = 0, bent by 0.1 mm
    x = vertices[top, 0] / SIZE[0]
    moved[top, 2] -= 0.1 * np.exp(-(((x - 0.5) / 0.15) ** 2))  # a 0.1 mm dent in the middle
    sheet = measure_part(Mesh(noisy(moved, faces, 0.01), faces), labels)
    flatness = {f["region_measures"][0].label: f["measured"] for f in _features(sheet, "flatness")}
    bottom = int(np.bincount(labels[np.all(top[faces], axis=1)]).argmax())
    assert flatness[bottom] == pytest.approx(0.1, rel=0.2)
    assert max(v for k, v in flatness.items() if k != bottom) < 0.02


def test_alignment_of_a_moved_partial_scan_needs_no_initial_pose(box):
    vertices, faces, labels = box
    nominal = Mesh(vertices, faces)
    # about 60 % of the surface, the chamfer kept (without it the box has symmetries)
    keep = vertices[faces].mean(axis=1)[:, 0] > 0.35 * SIZE[0]
    rotation, shift = random_rotation(5), np.array([25.0, -40.0, 12.0])
    scan_vertices = noisy(vertices, faces, 0.03, seed=2) @ rotation.T + shift
    used = np.unique(faces[keep])
    remap = np.full(len(vertices), -1)
    remap[used] = np.arange(len(used))
    scan = Mesh(scan_vertices[used], remap[faces[keep]])
    scan_sheet = measure_part(scan, labels[keep])
    alignment = align(scan_sheet, measure_part(nominal, labels), Surface(nominal))
    recovered = alignment.transform[:3, :3] @ rotation
    angle = math.degrees(math.acos(np.clip((np.trace(recovered) - 1) / 2, -1, 1)))
    assert angle < 0.05
    assert np.linalg.norm(alignment.apply(shift[None])[0]) < 0.05  # the origin comes back
    assert alignment.rms == pytest.approx(0.03, rel=0.1)


def test_a_turned_part_upside_down_explains_less_than_the_right_way_up():
    """A turned part's directions: its axis (sign-free) and its base and top plane normals,
    all parallel. Turned upside down, the base lands on the top: its area is explained only
    up to the top's, and no plane normal is explained by the parallel nominal axis (both
    rotations explained the same 1,400 before, and the flipped one, listed first, won)."""
    from curvhist.inspect.align import _best_explained

    z = np.array([0.0, 0.0, 1.0])
    directions = [(z, False, 1000.0), (-z, True, 300.0), (z, True, 100.0)]
    flipped = np.diag([1.0, -1.0, -1.0])  # half a turn about x: z onto -z
    ranked = _best_explained([flipped, np.eye(3)], directions, directions)
    assert ranked[0] is not flipped


def cut_into_cells(vertices, faces, labels, cell: float) -> np.ndarray:
    """The labels with every region cut into ``cell`` mm cubes: an over-segmented nominal,
    as a subdivided tessellation's segmentation gives (594 regions against the scan's 105)."""
    cells = np.floor(vertices[faces].mean(axis=1) / cell).astype(np.int64)
    keys = np.column_stack([labels, cells])
    return np.unique(keys, axis=0, return_inverse=True)[1].ravel()


@pytest.fixture(scope="module")
def over_segmented_nominal(box):
    vertices, faces, labels = box
    nominal = Mesh(vertices, faces)
    return nominal, measure_part(nominal, cut_into_cells(vertices, faces, labels, 5.0))


@pytest.mark.parametrize("pose", [0, 1, 2])
def test_an_over_segmented_nominal_aligns_from_any_pose(box, over_segmented_nominal, pose):
    """Its largest regions are pieces of the two largest faces: the rotation must come from
    directions merged over regions, not from the ten largest regions (90 degrees off)."""
    vertices, faces, labels = box
    nominal, nominal_sheet = over_segmented_nominal
    assert len(nominal_sheet.regions) > 100
    rotation, shift = random_rotation(pose), rng(pose).uniform(-100, 100, 3)
    scan = Mesh(noisy(vertices, faces, 0.03, seed=2) @ rotation.T + shift, faces)
    alignment = align(measure_part(scan, labels), nominal_sheet, Surface(nominal))
    recovered = alignment.transform[:3, :3] @ rotation
    assert math.degrees(math.acos(np.clip((np.trace(recovered) - 1) / 2, -1, 1))) < 0.05
    assert alignment.rms == pytest.approx(0.03, rel=0.1)


def test_against_a_nominal_the_scans_own_feature_list_changes_nothing(box):
    """``inspect_part`` skips the scan's own feature list when a nominal follows
    (``features=False``): the nominal's features are measured on the scan instead, so the
    document must be the same as with the list measured."""
    from curvhist.inspect import inspect_sheets

    vertices, faces, labels = box
    scan = Mesh(noisy(vertices, faces, 0.02, seed=4) @ random_rotation(3).T, faces)
    nominal = measure_part(Mesh(vertices, faces), labels, nominal=True)
    documents = [
        inspect_sheets(measure_part(scan, labels, features=listed), nominal, Tolerances())
        for listed in (True, False)
    ]
    for document in documents:
        document.pop("timings")
    assert measure_part(scan, labels, features=False).features == []
    assert json.dumps(documents[0], sort_keys=True) == json.dumps(documents[1], sort_keys=True)


def test_against_the_nominal_a_tilted_face_is_the_one_failing_angle(box, tmp_path):
    vertices, faces, labels = box
    tilted = vertices.copy()
    side = np.isclose(vertices[:, 0], SIZE[0])  # the x = 40 face, tilted 0.5 deg about z
    tilted[side, 0] += (vertices[side, 1] - SIZE[1] / 2) * math.tan(math.radians(0.5))
    rotation = random_rotation(7)
    scan = Mesh(noisy(tilted, faces, 0.01, seed=3) @ rotation.T, faces)
    tolerances = Tolerances(
        {"kinds": {"angle": 0.4, "perpendicularity": 10.0, "parallelism": 10.0}}
    )
    document = inspect_part(
        scan,
        Mesh(vertices, faces),
        tolerances,
        out_dir=tmp_path,
        scan_labels=labels,
        nominal_labels=labels,
    )
    assert document["verdict"] == "fail"
    failed = [f for f in document["features"] if f["decision"] == "fail"]
    assert failed and {f["kind"] for f in failed} == {"angle"}
    face = int(np.bincount(labels[np.all(side[faces], axis=1)]).argmax())
    for feature in failed:
        assert abs(abs(feature["deviation"]) - 0.5) < 0.1
    assert (tmp_path / "deviations.ply").is_file()
    assert np.load(tmp_path / "labels.npy").shape == (len(faces),)
    written = json.loads((tmp_path / "inspect.json").read_text())
    assert written["alignment"]["rms"] < 0.02 and len(written["alignment"]["transform"]) == 4
    assert face in {r for f in failed for r in f["nominal_regions"]}


def test_cli_exit_codes(box, tmp_path):
    vertices, faces, labels = box
    labels_path = tmp_path / "labels.npy"
    np.save(labels_path, labels)
    mesh_path = tmp_path / "box.ply"
    trimesh.Trimesh(noisy(vertices, faces, 0.01), faces, process=False).export(mesh_path)
    dented = vertices.copy()
    bottom = np.isclose(vertices[:, 2], 0.0)
    dented[bottom, 2] -= 0.3 * np.exp(-(((vertices[bottom, 0] / SIZE[0] - 0.5) / 0.15) ** 2))
    dented_path = tmp_path / "dented.ply"
    trimesh.Trimesh(noisy(dented, faces, 0.01), faces, process=False).export(dented_path)
    good = run_cli("inspect", str(mesh_path), "-o", str(tmp_path / "out"), "-q")
    assert good.returncode == 0, good.stderr
    written = json.loads((tmp_path / "out" / "inspect.json").read_text())
    assert written["verdict"] in ("pass", "undecided") and not written["failed"]
    strict = tmp_path / "tol.toml"
    strict.write_text("[kinds]\nflatness = 0.1\n")
    failing = run_cli(
        "inspect",
        str(dented_path),
        "-o",
        str(tmp_path / "f"),
        "--tolerances",
        str(strict),
        "--labels",
        str(labels_path),
    )
    assert failing.returncode == 3, failing.stderr
    strict.write_text("[kinds\n")
    bad = run_cli("inspect", str(mesh_path), "-o", str(tmp_path / "b"), "--tolerances", str(strict))
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1
    missing = run_cli("inspect", str(tmp_path / "none.ply"), "-o", str(tmp_path / "m"))
    assert missing.returncode == 2 and not (tmp_path / "m" / "inspect.json").exists()
