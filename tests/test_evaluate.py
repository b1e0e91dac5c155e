"""Segmentation, primitive and noise scores (README "Prediction format and metrics")."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from curvhist import evaluate
from curvhist.cli import main
from curvhist.evaluate import GroundTruth, load_ground_truth, score_primitives, score_segmentation
from curvhist.io import write_ply
from support import (
    REPO,
    cylinder_surface,
    parametric_grid,
    plane_surface,
    rng,
    shared_path,
    sphere_surface,
    torus_surface,
)

# Four GT units of 1000, 1000, 600 and 400 faces of area 1 (3000 in all: one face = 0.033 %).
SIZES = (1000, 1000, 600, 400)


def unit_faces(gt: GroundTruth, unit: int) -> np.ndarray:
    return np.flatnonzero(gt.labels == unit)


@pytest.fixture
def gt() -> GroundTruth:
    labels = np.repeat(np.arange(len(SIZES)), SIZES)
    labels = labels[rng(0).permutation(len(labels))]  # face order is free
    return GroundTruth.from_arrays(labels, face_areas=np.ones(len(labels)))


# ---- segmentation ---------------------------------------------------------------------------


def assert_perfect(score):
    assert score.one_primitive_fraction == 1.0 and score.one_primitive_count == len(SIZES)
    assert score.region_count == score.gt_count == score.gt_count_min_area == len(SIZES)
    assert score.mean_iou == pytest.approx(1.0)
    assert score.precision == score.recall == score.f1 == 1.0
    assert score.correct_detections == len(SIZES)
    assert (score.over_segmented, score.under_segmented, score.missed, score.noise) == (0, 0, 0, 0)
    assert score.unassigned_area_fraction == 0.0


def test_perfect_labels_score_one_everywhere(gt):
    score = score_segmentation(gt.labels, gt)
    assert_perfect(score)
    assert sorted(score.matched_units.tolist()) == [0, 1, 2, 3]
    assert np.allclose(score.matched_iou, 1.0)


def test_relabelled_perfect_labels_still_score_one(gt):
    ids = np.array([17, 5, 2**40, 0])  # arbitrary, non-contiguous, large
    score = score_segmentation(ids[gt.labels], gt)
    assert_perfect(score)
    assert set(score.matched_regions.tolist()) == set(ids.tolist())
    assert_perfect(score_segmentation(ids[gt.labels].astype(np.uint64), gt))


def test_merging_two_units_is_one_under_segmentation(gt):
    pred = gt.labels.copy()
    pred[pred == 3] = 2  # 600 + 400 faces in one region: IoU 0.6 with unit 2, 0.4 with unit 3
    score = score_segmentation(pred, gt)
    assert score.under_segmented == 1 and score.over_segmented == 0
    assert score.region_count == 3 and score.gt_count == 4
    assert score.one_primitive_fraction == pytest.approx(2 / 3)  # the merged region is 60/40
    assert score.precision == 1.0 and score.recall == 0.75
    assert score.f1 == pytest.approx(2 * 0.75 / 1.75) and score.f1 < 1.0
    assert score.mean_iou == pytest.approx((2 + 0.6) / 4)  # unit 3 is unmatched
    assert score.correct_detections == 2 and score.missed == 0


def test_splitting_a_unit_in_halves_is_one_over_segmentation(gt):
    pred = gt.labels.copy()
    pred[unit_faces(gt, 0)[:500]] = 9
    score = score_segmentation(pred, gt)
    assert score.over_segmented == 1 and score.under_segmented == 0
    assert score.region_count == 5 and score.one_primitive_fraction == 1.0  # both halves pure
    assert score.recall == 1.0  # one half still reaches IoU 0.5
    assert score.precision == pytest.approx(4 / 5) and score.f1 < 1.0
    assert score.mean_iou == pytest.approx((0.5 + 3) / 4)
    assert score.correct_detections == 3 and score.noise == 0


def test_a_correct_detection_plus_a_sliver_is_not_over_segmented(gt):
    # Hoover's order: unit 0 covered to 95 % by one region is a correct detection, even though
    # the 5 % remainder is a second region lying inside it.
    pred = gt.labels.copy()
    pred[unit_faces(gt, 0)[:50]] = 9
    score = score_segmentation(pred, gt)
    assert score.over_segmented == 0 and score.correct_detections == 4
    assert score.noise == 1  # the 50-face piece (1.7 % of the area) belongs to no instance


def test_tiny_regions_are_ignored_by_one_primitive_and_precision(gt):
    pred = gt.labels.copy()
    pred[unit_faces(gt, 0)[:1]] = 7  # two faces = 0.067 % of the area, half in unit 0 ...
    pred[unit_faces(gt, 1)[:1]] = 7  # ... half in unit 1: not one primitive, but ignored
    score = score_segmentation(pred, gt)
    assert score.region_count == 4 and score.region_count_all == 5
    assert score.one_primitive_fraction == 1.0 and score.precision == 1.0
    assert score.noise == 0 and score.f1 == 1.0


def test_the_region_size_floor_is_inclusive_at_one_tenth_of_a_percent(gt):
    pred = gt.labels.copy()
    pred[unit_faces(gt, 0)[:2]] = 7  # exactly 3 faces of 3000 = 0.1 %: counted
    pred[unit_faces(gt, 1)[:1]] = 7
    score = score_segmentation(pred, gt)
    assert score.region_count == 5
    assert score.one_primitive_fraction == pytest.approx(4 / 5)  # 2/3 in unit 0: impure
    assert score.precision == pytest.approx(4 / 5)


def test_unassigned_faces_lower_recall_and_iou_but_are_not_regions(gt):
    pred = gt.labels.copy()
    pred[unit_faces(gt, 0)[:600]] = -1  # unit 0 keeps a region of 400 faces: IoU 0.4
    score = score_segmentation(pred, gt)
    assert score.region_count == score.region_count_all == 4
    assert score.unassigned_area_fraction == pytest.approx(600 / 3000)
    assert score.recall == 0.75 and score.precision == 0.75
    assert score.mean_iou == pytest.approx((0.4 + 3) / 4)
    assert score.one_primitive_fraction == 1.0  # what is assigned is pure


def test_all_unassigned_scores_zero_without_dividing_by_zero(gt):
    score = score_segmentation(np.full(gt.face_count, -1), gt)
    assert score.region_count == 0 and score.unassigned_area_fraction == 1.0
    assert score.precision == score.recall == score.f1 == score.mean_iou == 0.0
    assert score.missed == 4
    json.dumps(score.to_dict(), allow_nan=False)


@pytest.mark.parametrize(("share", "pure"), [(0.96, True), (0.94, False)])
def test_a_region_is_one_primitive_from_95_percent_inside_one_unit(gt, share, pure):
    inside = round(1000 * share)
    pred = gt.labels.copy()
    pred[unit_faces(gt, 0)[inside:]] = -1  # region 0 keeps `inside` faces of unit 0 ...
    pred[unit_faces(gt, 1)[: 1000 - inside]] = 0  # ... plus the rest from unit 1
    score = score_segmentation(pred, gt)
    assert score.region_count == 4
    assert score.one_primitive_count == (4 if pure else 3)


def test_areas_weight_the_scores(gt):
    areas = np.ones(gt.face_count)
    areas[gt.labels == 1] = 3.0  # unit 1 now weighs three times as much per face
    pred = gt.labels.copy()
    pred[unit_faces(gt, 1)[:40]] = 0  # 40 faces of area 3 into region 0 (1000 of area 1)
    assert score_segmentation(pred, gt, face_areas=areas).one_primitive_count == 3  # 1000/1120
    assert score_segmentation(pred, gt).one_primitive_count == 4  # unit areas: 1000 / 1040


def test_bad_labels_raise_value_error(gt):
    with pytest.raises(ValueError, match="2999 predicted labels for 3000 faces"):
        score_segmentation(gt.labels[:-1], gt)
    with pytest.raises(ValueError, match="integers"):
        score_segmentation(gt.labels + 0.5, gt)
    with pytest.raises(ValueError, match="one integer per face"):
        score_segmentation(gt.labels.reshape(-1, 1), gt)


def test_one_region_per_face_uses_the_sparse_matching():
    # 200 units x 250 faces, every face its own region: 40000 candidates x 200 units exceeds
    # the dense limit, so the sparse assignment runs; each unit's best IoU is 1/250.
    labels = np.repeat(np.arange(200), 250)
    truth = GroundTruth.from_arrays(labels, face_areas=np.ones(len(labels)))
    score = score_segmentation(np.arange(len(labels)), truth)
    assert score.mean_iou == pytest.approx(1 / 250)
    assert score.region_count == 0 and score.precision == 0.0
    assert score.over_segmented == 200


def test_dense_and_sparse_matching_agree_on_random_segmentations():
    generator = rng(5)
    for _ in range(50):
        faces = int(generator.integers(50, 400))
        truth = GroundTruth.from_arrays(
            generator.integers(0, 8, faces), face_areas=generator.uniform(0.1, 1.0, faces)
        )
        pred = generator.integers(-1, 20, faces)
        table = evaluate.contingency(pred, truth, truth.face_areas)
        union = table.region_areas[table.rows] + table.unit_areas[table.cols] - table.overlap
        iou = table.overlap / union
        dense = evaluate.hungarian(table, iou)
        sparse = evaluate.hungarian(table, iou, dense_limit=0)
        assert dense[2].sum() == pytest.approx(sparse[2].sum(), abs=1e-12)


# ---- primitives -----------------------------------------------------------------------------


def cone_surface(half_angle: float):
    def surface(u, v):
        height = 1.0 + 2.0 * v
        radius = height * np.tan(half_angle)
        phi = 2 * np.pi * u
        return np.stack([radius * np.cos(phi), radius * np.sin(phi), height], axis=1)

    return surface


CONE_HALF_ANGLE = 0.5


@pytest.fixture
def shapes() -> GroundTruth:
    """Five primitives of known parameters, each moved away from the origin."""
    meshes = [
        (parametric_grid(plane_surface(4.0), 8, 8, periodic_u=False, periodic_v=False), "plane"),
        (
            parametric_grid(cylinder_surface(3.0, 5.0), 24, 6, periodic_u=True, periodic_v=False),
            "cylinder",
        ),
        (
            parametric_grid(
                cone_surface(CONE_HALF_ANGLE), 24, 6, periodic_u=True, periodic_v=False
            ),
            "cone",
        ),
        (parametric_grid(sphere_surface(2.0), 24, 12, periodic_u=True, periodic_v=False), "sphere"),
        (
            parametric_grid(torus_surface(4.0, 1.0), 24, 12, periodic_u=True, periodic_v=True),
            "torus",
        ),
    ]
    shifts = np.array([[0, 0, 1.5], [20, 0, 0], [0, 20, 0], [0, 0, 20], [20, 20, 0]], float)
    params = [
        {"normal": [0, 0, 1], "offset": 1.5, "point": [1, 1, 1.5]},
        {"axis": [0, 0, 1], "point": [20, 0, 2.5], "radius": 3.0},
        {"apex": [0, 20, 0], "axis": [0, 0, 1], "half_angle": CONE_HALF_ANGLE},
        {"center": [0, 0, 20], "radius": 2.0},
        {"center": [20, 20, 0], "axis": [0, 0, 1], "major_radius": 4.0, "minor_radius": 1.0},
    ]
    vertices, faces, labels, units, offset = [], [], [], [], 0
    for index, (((v, f), kind), shift, p) in enumerate(zip(meshes, shifts, params)):
        vertices.append(v + shift)
        faces.append(f + offset)
        labels.append(np.full(len(f), index))
        units.append({"type": kind, "params": p})
        offset += len(v)
    return GroundTruth.from_arrays(
        np.concatenate(labels),
        vertices=np.concatenate(vertices),
        faces=np.concatenate(faces),
        units=units,
        name="shapes",
    )


def exact_regions(truth: GroundTruth) -> list[dict]:
    return [
        {"label": i, "type": u["type"], "params": json.loads(json.dumps(u["params"]))}
        for i, u in enumerate(truth.units)
    ]


def errors_of(result: dict, kind: str) -> dict:
    (pair,) = [p for p in result["pairs"] if p["gt_type"] == kind]
    return pair["errors"]


def test_exact_parameters_give_zero_error(shapes):
    result = score_primitives(exact_regions(shapes), shapes.labels, shapes)
    assert result["type_accuracy"] == 1.0 and result["matched_pairs"] == 5
    matrix = np.array(result["confusion"]["matrix"])
    assert np.array_equal(matrix, np.eye(6, 7, dtype=int) * (np.arange(6) < 5)[:, None])
    for kind in evaluate.TYPES[:5]:
        found = errors_of(result, kind)
        assert len(found) >= 2
        assert all(abs(value) < 1e-9 for value in found.values()), (kind, found)
    assert set(result["parameter_errors"]) == set(evaluate.TYPES[:5])
    json.dumps(result, allow_nan=False)


def test_a_radius_perturbation_gives_the_expected_relative_error(shapes):
    regions = exact_regions(shapes)
    regions[1]["params"]["radius"] = 3.3
    regions[3]["params"]["radius"] = 1.8
    regions[4]["params"]["minor_radius"] = 1.25
    result = score_primitives(regions, shapes.labels, shapes)
    assert errors_of(result, "cylinder")["radius_rel_error"] == pytest.approx(0.1)
    assert errors_of(result, "sphere")["radius_rel_error"] == pytest.approx(0.1)
    assert errors_of(result, "torus")["minor_radius_rel_error"] == pytest.approx(0.25)
    assert errors_of(result, "torus")["major_radius_rel_error"] == pytest.approx(0.0)
    stats = result["parameter_errors"]["cylinder"]["radius_rel_error"]
    assert stats["count"] == 1 and stats["median"] == pytest.approx(0.1)


def test_an_axis_sign_flip_gives_zero_degrees(shapes):
    regions = exact_regions(shapes)
    for index in (1, 4):  # cylinder and torus axes are lines
        regions[index]["params"]["axis"] = [0, 0, -1]
    regions[0]["params"].update(normal=[0, 0, -1], offset=-1.5)  # the same plane
    result = score_primitives(regions, shapes.labels, shapes)
    assert errors_of(result, "cylinder")["axis_angle_deg"] == pytest.approx(0.0, abs=1e-9)
    assert errors_of(result, "cylinder")["axis_distance"] == pytest.approx(0.0, abs=1e-9)
    assert errors_of(result, "torus")["axis_angle_deg"] == pytest.approx(0.0, abs=1e-9)
    assert errors_of(result, "plane")["normal_angle_deg"] == pytest.approx(0.0, abs=1e-9)
    assert errors_of(result, "plane")["mean_distance"] == pytest.approx(0.0, abs=1e-9)


def test_tilts_shifts_and_cone_angles_give_their_errors(shapes):
    regions = exact_regions(shapes)
    tilt = math.radians(3.0)
    regions[1]["params"]["axis"] = [math.sin(tilt), 0, math.cos(tilt)]
    regions[0]["params"] = {"normal": [0, 0, 2], "point": [5, 5, 1.75]}  # no offset, not unit
    regions[2]["params"]["half_angle"] = CONE_HALF_ANGLE + 0.01
    regions[2]["params"]["apex"] = [0, 20, 0.5]
    regions[3]["params"]["center"] = [0, 0.3, 20.4]
    result = score_primitives(regions, shapes.labels, shapes)
    assert errors_of(result, "cylinder")["axis_angle_deg"] == pytest.approx(3.0)
    assert errors_of(result, "plane")["mean_distance"] == pytest.approx(0.25)
    cone = errors_of(result, "cone")
    assert cone["half_angle_error_deg"] == pytest.approx(math.degrees(0.01))
    assert cone["apex_distance"] == pytest.approx(0.5)
    # radius at the GT face's mean height h: (h - 0.5) tan(a + 0.01) against h tan(a)
    height = shapes.vertices[np.unique(shapes.faces[shapes.labels == 2])][:, 2].mean()
    expected = (height - 0.5) * math.tan(CONE_HALF_ANGLE + 0.01) / (height * math.tan(0.5)) - 1
    assert cone["radius_rel_error"] == pytest.approx(abs(expected))
    assert errors_of(result, "sphere")["center_distance"] == pytest.approx(0.5)


def test_wrong_types_and_missing_parameters_are_reported_not_raised(shapes):
    regions = exact_regions(shapes)
    regions[1]["type"] = "sphere"  # a cylinder called a sphere
    del regions[2]["params"]["apex"]  # a cone without apex
    del regions[3]  # no entry for the sphere region
    result = score_primitives(regions, shapes.labels, shapes)
    assert result["type_accuracy"] == pytest.approx(3 / 5)
    confusion = result["confusion"]
    rows, columns = confusion["rows"], confusion["columns"]
    matrix = np.array(confusion["matrix"])
    assert matrix[rows.index("cylinder"), columns.index("sphere")] == 1
    assert matrix[rows.index("sphere"), columns.index("none")] == 1
    (cone,) = [p for p in result["pairs"] if p["gt_type"] == "cone"]
    assert "apex" in cone["reason"] and "errors" not in cone
    assert "cylinder" not in result["parameter_errors"]


def test_noise_error_in_mm_and_in_mean_edges():
    variant = {"file": "part.noise0.2.ply", "sigma": 0.2}
    mm = evaluate.score_noise(0.25, variant, 0.5)
    assert mm["abs_error"] == pytest.approx(0.05) and mm["rel_error"] == pytest.approx(0.25)
    assert mm["error_over_mean_edge"] == pytest.approx(0.1)
    edges = evaluate.score_noise(0.5, variant, 0.5, units="mean_edge")  # 0.5 x 0.5 mm
    assert edges["sigma_est"] == pytest.approx(0.25) and edges["abs_error"] == pytest.approx(0.05)
    clean = evaluate.score_noise(0.01, {"sigma": 0.0}, 0.5)
    assert clean["abs_error"] == pytest.approx(0.01) and math.isnan(clean["rel_error"])
    with pytest.raises(ValueError, match="noise_sigma_units"):
        evaluate.score_noise(0.1, variant, 0.5, units="inch")


def test_region_noise_uses_the_per_face_sigma_of_striped_variants(gt):
    gt.units[0]["face_ids"] = [0, 1]  # unit 0 = CAD faces 0 and 1 of equal area
    for index in (1, 2, 3):
        gt.units[index]["face_ids"] = [index + 1]
    gt.cad_faces = [{"area": 1.0}] * 5
    variant = {"sigma": 0.2, "sigma_per_primitive": [0.1, 0.3, 0.2, 0.2, 0.2]}
    regions = [{"label": 0, "type": "other", "noise_sigma": math.sqrt(0.05)}]
    result = score_primitives(regions, gt.labels, gt, noise_sigma=0.2, variant=variant)
    assert result["region_noise"]["abs_error"]["max"] == pytest.approx(0.0, abs=1e-12)
    assert result["noise"]["abs_error"] == pytest.approx(0.0)


# ---- files and the command line -------------------------------------------------------------


def write_synthetic(folder, name="part"):
    """A part in the benchmark's format: 3 CAD faces, CAD faces 1 and 2 forming group 1."""
    vertices, faces = parametric_grid(plane_surface(3.0), 6, 6, periodic_u=False, periodic_v=False)
    cad = np.zeros(len(faces), np.int32)
    cad[24:48], cad[48:] = 1, 2
    write_ply(folder / f"{name}.ply", vertices, faces)
    np.save(folder / f"{name}.labels.npy", cad)
    plane = {"normal": [0.0, 0.0, 1.0], "offset": 0.0, "point": [0.0, 0.0, 0.0]}
    info = {
        "name": name,
        "mesh_file": f"{name}.ply",
        "labels_file": f"{name}.labels.npy",
        "mesh": {"faces": len(faces), "mean_edge_length": 0.5},
        "primitives": [
            {"id": i, "type": "plane", "params": plane, "group": min(i, 1), "area": 1.0}
            for i in range(3)
        ],
        "groups": [
            {"group": 0, "type": "plane", "params": plane, "face_ids": [0]},
            {"group": 1, "type": "plane", "params": plane, "face_ids": [1, 2]},
        ],
        "variants": [
            {"file": f"{name}.noise0.0.ply", "sigma": 0.0},
            {"file": f"{name}.noise0.1.ply", "sigma": 0.05},
        ],
    }
    (folder / f"{name}.gt.json").write_text(json.dumps(info))
    return cad


def test_synthetic_ground_truth_is_scored_per_group_by_default(tmp_path):
    cad = write_synthetic(tmp_path)
    truth = load_ground_truth(tmp_path / "part")
    assert truth.unit == "group" and truth.unit_count == 2 and truth.variant is None
    assert np.array_equal(truth.labels, np.minimum(cad, 1))
    assert truth.face_areas.sum() == pytest.approx(9.0) and truth.mean_edge_length == 0.5
    split = score_segmentation(cad, truth)  # the CAD faces split group 1 in two
    assert split.over_segmented == 1 and split.one_primitive_fraction == 1.0
    per_face = load_ground_truth(tmp_path / "part.gt.json", unit="cad_face")
    assert per_face.unit_count == 3 and score_segmentation(cad, per_face).f1 == 1.0
    noisy = load_ground_truth(tmp_path / "part.noise0.1.ply")
    assert noisy.variant["sigma"] == 0.05 and noisy.unit_count == 2
    assert load_ground_truth(tmp_path / "part.labels.npy").unit_count == 2
    with pytest.raises(ValueError, match="unknown variant"):
        noisy.find_variant("noise0.7")
    with pytest.raises(ValueError, match="no ground truth"):
        load_ground_truth(tmp_path / "other")


def test_labelled_mesh_ground_truth_with_occ_field_names(tmp_path):
    vertices, faces = parametric_grid(plane_surface(2.0), 4, 4, periodic_u=False, periodic_v=False)
    segment = (np.arange(len(faces)) >= 16).astype(np.int32)
    primitive = np.where(segment == 0, 0, 5).astype(np.int32)
    write_ply(
        tmp_path / "mesh.ply",
        vertices,
        faces,
        face_properties={"segment": segment, "primitive": primitive},
    )
    segments = [
        {"id": 0, "type": "Plane", "type_code": 0, "location": [0, 0, 0], "normal": [0, 0, 2]},
        {"id": 1, "type": "BSpline", "type_code": 5},
    ]
    (tmp_path / "mesh.segments.json").write_text(json.dumps({"segments": segments}))
    truth = load_ground_truth(tmp_path / "mesh.ply")
    assert truth.unit == "segment" and [u["type"] for u in truth.units] == ["plane", "other"]
    assert truth.units[0]["params"] == {"normal": [0, 0, 1], "offset": 0.0, "point": [0, 0, 0]}
    assert truth.mean_edge_length == pytest.approx((4 * 0.5 + 0.5 * math.sqrt(2)) / 5, rel=0.1)
    score = score_segmentation(segment, truth)
    assert score.f1 == 1.0 and score.mean_iou == 1.0


def test_the_sample_labelled_mesh_scores_one_with_its_own_labels():
    truth = load_ground_truth(REPO / "data" / "samples" / "flat_target.ply")
    assert truth.unit_count == len(truth.units) == 38
    score = score_segmentation(truth.labels, truth)
    assert score.one_primitive_fraction == score.f1 == score.mean_iou == 1.0
    assert score.gt_count_min_area == score.region_count < score.gt_count  # many tiny holes
    cone = next(u for u in truth.units if u["type"] == "cone")
    assert set(cone["params"]) == {"apex", "axis", "half_angle"}  # ABC names renamed
    result = score_primitives(exact_regions(truth), truth.labels, truth, score=score)
    assert result["type_accuracy"] == 1.0
    worst = max(
        stats["max"]
        for errors in result["parameter_errors"].values()
        for stats in errors.values()
        if isinstance(stats, dict)
    )
    assert worst < 1e-6


def run_evaluate(argv: list[str]) -> int:
    return main(["evaluate", *argv])


def test_evaluate_files_and_the_command_line(tmp_path, capsys):
    cad = write_synthetic(tmp_path)
    pred = tmp_path / "pred"
    pred.mkdir()
    np.save(pred / "labels.npy", np.minimum(cad, 1) + 10)
    regions = [
        {"label": 10, "type": "plane", "params": {"normal": [0, 0, 1], "offset": 0.1}},
        {"label": 11, "type": "cylinder", "params": {}},
    ]
    (pred / "pred.json").write_text(
        json.dumps({"regions": regions, "noise_sigma": 0.1, "noise_sigma_units": "mean_edge"})
    )
    result = evaluate.evaluate_files(
        pred / "labels.npy", tmp_path / "part", pred / "pred.json", variant="noise0.1"
    )
    assert result["segmentation"]["f1"] == 1.0
    assert result["primitives"]["type_accuracy"] == 0.5
    plane = result["primitives"]["parameter_errors"]["plane"]
    assert plane["mean_distance"]["mean"] == pytest.approx(0.1)
    assert result["noise"]["sigma_est"] == pytest.approx(0.05)  # 0.1 x mean edge 0.5
    assert result["noise"]["abs_error"] == pytest.approx(0.0)

    assert run_evaluate([str(pred), str(tmp_path / "part.noise0.1.ply"), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["ground_truth"]["variant"] == "part.noise0.1.ply"
    assert printed["noise"]["abs_error"] == pytest.approx(0.0)

    assert run_evaluate([str(pred / "labels.npy"), str(tmp_path / "part")]) == 0
    summary = capsys.readouterr().out
    assert "one-primitive 2/2 = 100.0%" in summary and "F1 1.000" in summary


def test_a_label_count_mismatch_is_a_one_line_value_error(tmp_path, capsys):
    write_synthetic(tmp_path)
    np.save(tmp_path / "labels.npy", np.zeros(5, np.int32))
    with pytest.raises(ValueError, match="has 5 labels but the ground-truth mesh part has 72"):
        evaluate.evaluate_files(tmp_path / "labels.npy", tmp_path / "part")
    with pytest.raises(ValueError, match="not a .npy file"):
        evaluate.evaluate_files(tmp_path / "part.gt.json", tmp_path / "part")
    (tmp_path / "empty").mkdir()
    assert run_evaluate([str(tmp_path / "empty"), str(tmp_path / "part")]) == 2
    error = capsys.readouterr().err
    assert "no labels.npy" in error and error.count("\n") == 1


# ---- the benchmark itself (skipped when ../shared is absent) ---------------------------------


@pytest.mark.parametrize("name", ["bracket", "flange", "pocket_block", "stepped_shaft"])
def test_benchmark_labels_score_one(name):
    prefix = shared_path("synthetic", f"{name}.gt.json").with_name(name)
    cad = np.load(f"{prefix}.labels.npy")
    per_face = load_ground_truth(prefix, unit="cad_face")
    score = score_segmentation(cad, per_face)
    assert score.one_primitive_fraction == score.f1 == 1.0
    assert score.mean_iou == pytest.approx(1.0)
    groups = load_ground_truth(prefix)
    perfect = score_segmentation(groups.labels, groups)
    assert perfect.f1 == 1.0 and perfect.mean_iou == pytest.approx(1.0)
    # raw CAD face ids against groups: still one primitive each, but a group of two CAD faces
    # (bracket: faces 20 + 21) is over-segmented
    raw = score_segmentation(cad, groups)
    split = sum(len(u["face_ids"]) > 1 for u in groups.units)
    assert raw.one_primitive_fraction == 1.0 and raw.over_segmented == split


def test_the_summary_prints_the_thresholds_the_scores_used(tmp_path):
    from curvhist.cli.summaries import format_evaluation

    cad = write_synthetic(tmp_path)
    np.save(tmp_path / "labels.npy", np.minimum(cad, 1))
    result = evaluate.evaluate_files(tmp_path / "labels.npy", tmp_path / "part")
    result["segmentation"]["settings"].update(
        min_region_fraction=0.02, purity=0.9, iou_threshold=0.7, hoover_threshold=0.85
    )
    summary = format_evaluation(result)
    assert ">= 2.0% of the area" in summary and ">= 90% of the area in one GT unit" in summary
    assert "IoU >= 0.7" in summary and "Hoover T=0.85" in summary
