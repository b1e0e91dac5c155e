"""Primitive detection and fitting against analytic surfaces whose answer is known."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import curvhist
from curvhist.cli import main
from curvhist.primitives import primitives
from support import (
    cylinder_surface,
    icosphere,
    parametric_grid,
    plane_surface,
    random_rotation,
    rng,
    shared_path,
    torus_surface,
)


def cone_surface(half_angle: float, h0: float, h1: float):
    def surface(u, v):
        phi = 2 * np.pi * u
        h = h0 + (h1 - h0) * v
        r = h * np.tan(half_angle)
        return np.stack([r * np.cos(phi), r * np.sin(phi), h], axis=1)

    return surface


def moved(vertices, seed: int, shift=(3.0, -2.0, 5.0)):
    return (
        vertices @ random_rotation(seed).T + np.asarray(shift),
        random_rotation(seed),
        np.asarray(shift),
    )


def with_noise(vertices, faces, sigma_edges: float, seed: int):
    mesh = curvhist.Mesh(vertices, faces)
    normals = mesh.vertex_normals("area")
    generator = rng(seed)
    sigma = sigma_edges * mesh.mean_edge_length
    return vertices + normals * generator.normal(0, sigma, len(vertices))[:, None], sigma


def one_region(vertices, faces, **options):
    mesh = curvhist.Mesh(vertices, faces)
    found = primitives(mesh, np.zeros(len(faces), np.int64), **options)
    assert len(found) == 1
    return found[0], mesh


def axis_angle_deg(a, b):
    return math.degrees(math.acos(min(1.0, abs(float(np.dot(a, b))))))


# ---- exact recovery on clean meshes (each type, moved by a rigid motion) ---------------------


def test_plane_exact():
    v, f = parametric_grid(plane_surface(20.0), 30, 30, periodic_u=False, periodic_v=False)
    v, rot, shift = moved(v, 1)
    p, _ = one_region(v, f)
    assert p.type == "plane" and p.accepted
    normal = rot @ np.array([0, 0, 1.0])
    assert axis_angle_deg(p.params["normal"], normal) < 1e-6
    assert p.params["offset"] == pytest.approx(float(np.dot(p.params["normal"], shift)), abs=1e-8)
    assert p.rms < 1e-9


def test_sphere_exact():
    v, f = icosphere(10.0, 3)
    p, _ = one_region(v + np.array([1.0, 2.0, 3.0]), f)
    assert p.type == "sphere"
    assert p.params["radius"] == pytest.approx(10.0, rel=1e-8)
    assert np.allclose(p.params["center"], [1, 2, 3], atol=1e-7)
    assert p.convex is True


def test_cylinder_exact():
    v, f = parametric_grid(cylinder_surface(5.0, 20.0), 48, 40, periodic_u=True, periodic_v=False)
    v, rot, shift = moved(v, 2)
    p, _ = one_region(v, f)
    assert p.type == "cylinder", p.type_reason
    assert p.params["radius"] == pytest.approx(5.0, rel=1e-7)
    assert axis_angle_deg(p.params["axis"], rot @ np.array([0, 0, 1.0])) < 1e-5
    # point: on the axis, nearest the centroid (the middle of the tube)
    assert np.allclose(p.params["point"], rot @ np.array([0, 0, 10.0]) + shift, atol=1e-6)


def test_cone_exact():
    half = math.radians(30)
    v, f = parametric_grid(cone_surface(half, 5.0, 15.0), 64, 30, periodic_u=True, periodic_v=False)
    v, rot, shift = moved(v, 3)
    p, _ = one_region(v, f)
    assert p.type == "cone", p.type_reason
    assert p.params["half_angle"] == pytest.approx(half, abs=1e-7)
    assert np.allclose(p.params["apex"], shift, atol=1e-6)
    axis = rot @ np.array([0, 0, 1.0])
    assert float(np.dot(p.params["axis"], axis)) > 1 - 1e-10  # from the apex into the cone


def test_torus_exact():
    v, f = parametric_grid(torus_surface(10.0, 3.0), 80, 30, periodic_u=True, periodic_v=True)
    v, rot, shift = moved(v, 4)
    p, _ = one_region(v, f)
    assert p.type == "torus", p.type_reason
    assert p.params["major_radius"] == pytest.approx(10.0, rel=1e-7)
    assert p.params["minor_radius"] == pytest.approx(3.0, rel=1e-7)
    assert np.allclose(p.params["center"], shift, atol=1e-6)
    assert axis_angle_deg(p.params["axis"], rot @ np.array([0, 0, 1.0])) < 1e-5


# ---- type detection and parameters under moderate noise (statistical) ------------------------


def _surfaces():
    half = math.radians(30)
    return {
        "plane": parametric_grid(plane_surface(20.0), 30, 30, periodic_u=False, periodic_v=False),
        "sphere": icosphere(10.0, 3),
        "cylinder": parametric_grid(
            cylinder_surface(5.0, 20.0), 48, 40, periodic_u=True, periodic_v=False
        ),
        "cone": parametric_grid(
            cone_surface(half, 5.0, 15.0), 64, 30, periodic_u=True, periodic_v=False
        ),
        "torus": parametric_grid(
            torus_surface(10.0, 3.0), 80, 30, periodic_u=True, periodic_v=True
        ),
    }


@pytest.mark.parametrize("kind", ["plane", "sphere", "cylinder", "cone", "torus"])
def test_type_under_noise(kind):
    """Noise 0.1 mean edge along the normal: at least 4 of 5 seeds give the right type, and the
    noise estimate is within 15 % of the injected sigma."""
    v, f = _surfaces()[kind]
    right, noise_ok = 0, 0
    for seed in range(5):
        noisy, sigma = with_noise(v, f, 0.1, seed)
        p, _ = one_region(noisy, f)
        right += p.type == kind
        noise_ok += abs(p.noise_sigma - sigma) <= 0.15 * sigma
    assert right >= 4
    assert noise_ok >= 4


def test_radius_under_noise():
    v, f = _surfaces()["cylinder"]
    errors = []
    for seed in range(5):
        noisy, _ = with_noise(v, f, 0.1, seed)
        p, _ = one_region(noisy, f)
        errors.append(abs(p.params["radius"] - 5.0) / 5.0)
    assert np.median(errors) < 0.01


# ---- tolerances: eq. 7-9 are those of the region's own histograms -----------------------------


def test_tolerances_follow_equations():
    v, f = _surfaces()["cylinder"]
    noisy, _ = with_noise(v, f, 0.1, 0)
    p, _ = one_region(noisy, f)
    s, t = p.stats, p.tolerances
    assert t["plane_zero"] == pytest.approx(0.5 * (s["kmin_std"] + s["kmax_std"]))
    lo = min(s["kmin_mean"] - s["kmin_std"], s["kmax_mean"] - s["kmax_std"])
    hi = max(s["kmin_mean"] + s["kmin_std"], s["kmax_mean"] + s["kmax_std"])
    assert t["sphere_interval"] == pytest.approx([lo, hi])
    assert t["cylinder_zero"] == pytest.approx(math.hypot(s["small_spread"], 0.01))
    e = curvhist.Mesh(noisy, f).mean_edge_length
    expected = min(max(3 * t["curvature_noise_sigma"], 0.02 * e), 0.5 * e)
    assert t["distance"] == pytest.approx(expected)


def test_fixed_baseline_rejects_noisy_fits_adaptive_keeps_them():
    v, f = _surfaces()["sphere"]
    noisy, _ = with_noise(v, f, 0.3, 1)
    adaptive, _ = one_region(noisy, f)
    fixed, _ = one_region(noisy, f, mode="fixed")
    assert adaptive.accepted and adaptive.type == "sphere"
    assert not fixed.accepted and fixed.type == "other"
    assert "rejected" in fixed.type_reason


# ---- degenerate regions: other with a reason, never an error -----------------------------------


def test_tiny_region_is_other():
    v, f = _surfaces()["plane"]
    labels = np.zeros(len(f), np.int64)
    labels[:3] = 7
    found = primitives(curvhist.Mesh(v, f), labels, min_faces=6)
    tiny = [p for p in found if p.label == 7][0]
    assert tiny.type == "other" and "degenerate" in tiny.type_reason
    assert tiny.params == {}


def test_collinear_region_is_other():
    line = np.array([[i, 0.0, 0.0] for i in range(10)] + [[0, 1.0, 0], [9, 1.0, 0]])
    faces = [[i, i + 1, i + 2] for i in range(8)] + [[0, 10, 1], [9, 11, 8]]
    labels = np.array([0] * 8 + [1, 1])
    found = primitives(curvhist.Mesh(line, faces), labels, min_faces=1)
    collinear = [p for p in found if p.label == 0][0]
    assert collinear.type == "other"
    assert "collinear" in collinear.type_reason or "degenerate" in collinear.type_reason


def test_unassigned_and_segmentation_object():
    v, f = _surfaces()["plane"]
    labels = np.full(len(f), -1, np.int64)
    labels[: len(f) // 2] = 4

    class Segmentation:
        pass

    seg = Segmentation()
    seg.labels = labels
    found = primitives(curvhist.Mesh(v, f), seg)
    assert [p.label for p in found] == [4]
    with pytest.raises(ValueError):
        primitives(curvhist.Mesh(v, f), labels[:-1])


def test_components_without_labels():
    v1, f1 = icosphere(5.0, 2)
    v2, f2 = icosphere(3.0, 2)
    v = np.concatenate([v1, v2 + 20.0])
    f = np.concatenate([f1, f2 + len(v1)])
    found = primitives(curvhist.Mesh(v, f))
    assert sorted(round(p.params["radius"], 6) for p in found) == [3.0, 5.0]


# ---- command line ------------------------------------------------------------------------------


def test_cli_primitives_writes_scorable_prediction(tmp_path):
    from curvhist.evaluate import load_ground_truth, score_primitives

    path = shared_path("synthetic", "pocket_block.noise0.05.ply")
    labels = shared_path("synthetic", "pocket_block.labels.npy")
    gt = load_ground_truth(path)
    np.save(tmp_path / "oracle.npy", gt.labels)
    out = tmp_path / "out"
    assert (
        main(
            [
                "primitives",
                str(path),
                "-o",
                str(out),
                "--labels",
                str(tmp_path / "oracle.npy"),
                "-q",
            ]
        )
        == 0
    )
    pred = json.loads((out / "primitives.json").read_text())
    score = score_primitives(
        pred["regions"],
        np.load(out / "labels.npy"),
        gt,
        noise_sigma=pred["noise_sigma"],
        variant=gt.variant,
    )
    assert score["type_accuracy"] >= 0.95
    assert score["noise"]["rel_error"] < 0.25
    assert labels.exists()


def test_cli_bad_labels(tmp_path, capsys):
    v, f = icosphere(5.0, 2)
    from curvhist.io import write_ply

    write_ply(tmp_path / "s.ply", v, f)
    np.save(tmp_path / "bad.npy", np.zeros(3, np.int64))
    assert (
        main(
            [
                "primitives",
                str(tmp_path / "s.ply"),
                "-o",
                str(tmp_path / "o"),
                "--labels",
                str(tmp_path / "bad.npy"),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "labels" in err
    assert not (tmp_path / "o" / "primitives.json").exists()
