"""What makes ``curvhist inspect`` linear in the mesh size: one region index per labelled mesh
(region vertices, ring depths) instead of whole-mesh passes per region, the Monte Carlo
uncertainty evaluated on all its draws at once, point-to-triangle distances by plain array
arithmetic in chunks. Each must give what the per-region, per-draw and trimesh computations
gave."""

from __future__ import annotations

import numpy as np
import pytest

from curvhist.inspect.fit import least_squares_fit
from curvhist.inspect.measure import RegionMeasure, _pair_function
from curvhist.inspect.regions import MAX_DEPTH, RegionIndex, sorted_unique
from support import rng
from test_inspect_fit import cylinder_set, plane_set


def grid(columns: int, rows: int):
    """(vertices, faces) of a flat grid of unit squares, two triangles each."""
    x, y = np.meshgrid(np.arange(columns + 1), np.arange(rows + 1), indexing="ij")
    vertices = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], 1).astype(float)
    index = np.arange(x.size).reshape(x.shape)
    a, b = index[:-1, :-1].ravel(), index[1:, :-1].ravel()
    c, d = index[1:, 1:].ravel(), index[:-1, 1:].ravel()
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    return vertices, faces


def reference_interior(faces, labels, label, rings):
    """The region's interior by whole-mesh set operations, ring after ring (what inspect did
    per region before the index)."""
    inside = labels == label
    ids = set(faces[inside].ravel().tolist())
    excluded = set(faces[~inside].ravel().tolist())
    own = faces[inside]
    kept, done = sorted(ids), 0
    for _ in range(rings):
        interior = sorted(ids - excluded)
        if len(interior) < max(20, 0.3 * len(ids)):
            break
        kept, done = interior, done + 1
        touching = [f for f in own.tolist() if excluded.intersection(f)]
        excluded |= {v for f in touching for v in f}
    return np.array(kept, np.int64), done


def test_ring_depth_of_a_grid_split_in_two_counts_columns_from_the_border():
    vertices, faces = grid(12, 5)
    column = np.round(vertices[faces].mean(axis=1)[:, 0] - 0.5).astype(int)
    labels = (column >= 5).astype(np.int64)  # the border is the vertex column x = 5
    index = RegionIndex(faces, labels, len(vertices))
    expected = np.minimum(np.abs(vertices[:, 0] - 5), MAX_DEPTH).astype(int)
    np.testing.assert_array_equal(index.depth, expected)
    np.testing.assert_array_equal(index.vertices(0), np.flatnonzero(vertices[:, 0] <= 5))


@pytest.mark.parametrize("seed", range(4))
def test_interior_matches_the_per_region_set_computation(seed):
    vertices, faces = grid(30, 20)
    centres = vertices[faces].mean(axis=1)
    seeds = rng(seed).uniform(0, 30, (7, 2))
    nearest = np.argmin(((centres[:, None, :2] - seeds[None]) ** 2).sum(-1), axis=1)
    labels = nearest.astype(np.int64)
    labels[rng(seed + 9).random(len(labels)) < 0.02] = -1  # a few unlabelled faces
    index = RegionIndex(faces, labels, len(vertices))
    for label in range(7):
        for rings in range(4):
            kept, done = index.interior(label, rings)
            want, want_done = reference_interior(faces, labels, label, rings)
            assert done == want_done
            np.testing.assert_array_equal(kept, want)
        np.testing.assert_array_equal(index.faces_of(label), np.flatnonzero(labels == label))


def test_sorted_unique_is_numpy_unique():
    values = rng(3).integers(-50, 10**9, 5000)
    np.testing.assert_array_equal(sorted_unique(values), np.unique(values))
    assert sorted_unique(np.zeros(0, int)).size == 0


def _region(label, kind, points, truth) -> RegionMeasure:
    fit = least_squares_fit(kind, points, truth)
    # a wide covariance so that the draws move the geometry visibly
    fit.cov = fit.cov + 1e-4 * np.eye(len(fit.theta))
    span = float(np.ptp(points, axis=0).max())
    return RegionMeasure(label, kind, fit, 1.0 + label, points, span, span, 0.0, {})


PAIRS = {
    ("plane", "plane"): ("angle", "perpendicularity", "parallelism", "distance"),
    ("cylinder", "cylinder"): ("angle", "coaxiality", "distance"),
    ("plane", "cylinder"): ("angle", "perpendicularity", "distance"),
}


@pytest.mark.parametrize("types", list(PAIRS))
def test_batched_pair_functions_equal_the_per_draw_values(types):
    sets = {"plane": plane_set, "cylinder": cylinder_set}
    a = _region(0, types[0], *sets[types[0]](1))
    b = _region(1, types[1], *sets[types[1]](2))
    draws = [
        rng(5 + i).multivariate_normal(r.fit.theta, r.fit.cov, 16) for i, r in enumerate((a, b))
    ]
    for kind in PAIRS[types]:
        function = _pair_function(kind, a, b)[0]
        batch = function(a.fit.params_at(draws[0]), b.fit.params_at(draws[1]))
        assert np.shape(batch) == (16,)
        single = [
            float(function(a.fit.params_at(draws[0][i]), b.fit.params_at(draws[1][i])))
            for i in range(16)
        ]
        np.testing.assert_allclose(batch, single, rtol=1e-12, atol=1e-12)
        assert np.std(single) > 0  # the draws do move the value


def test_closest_on_triangles_equals_trimesh_closest_point():
    from trimesh.triangles import closest_point

    from curvhist.inspect.align import closest_on_triangles

    generator = rng(11)
    corners = generator.normal(size=(4000, 3, 3))
    corners[:10, 2] = corners[:10, 1]  # degenerate (zero-area) triangles
    points = generator.normal(size=(4000, 3)) * 2
    normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    with np.errstate(invalid="ignore"):
        normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    got = closest_on_triangles(corners, points, normal)
    want = np.linalg.norm(points - closest_point(corners, points), axis=1)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)


def test_surface_deviations_in_chunks_equal_one_pass(monkeypatch):
    import curvhist.inspect.align as align
    from curvhist.mesh import Mesh

    vertices, faces = grid(20, 20)
    vertices[:, 2] = 0.3 * np.sin(vertices[:, 0] / 3) * np.cos(vertices[:, 1] / 4)
    surface = align.Surface(Mesh(vertices, faces))
    points = rng(2).uniform([0, 0, -1], [20, 20, 1], (3000, 3))
    whole = surface.closest(points)
    monkeypatch.setattr(align, "CLOSEST_PAIRS", 100)
    chunked = surface.closest(points)
    np.testing.assert_array_equal(whole[0], chunked[0])
    np.testing.assert_array_equal(whole[1], chunked[1])
    # the signed distance is a true surface distance: never more than to the nearest vertex
    assert np.all(np.abs(whole[0]) <= surface.tree.query(points)[0] + 1e-12)


def test_surface_closest_equals_trimesh_over_the_same_candidate_faces():
    from trimesh.triangles import closest_point

    import curvhist.inspect.align as align
    from curvhist.mesh import Mesh

    vertices, faces = grid(15, 15)
    vertices[:, 2] = np.where(vertices[:, 0] > 7, vertices[:, 0] - 7, 0.0)  # a crease
    vertices[:, :2] += rng(4).uniform(-0.2, 0.2, (len(vertices), 2))
    surface = align.Surface(Mesh(vertices, faces))
    points = rng(5).uniform([0, 0, -1], [15, 15, 9], (2000, 3))
    distance, face = surface.closest(points)
    _, nearest = surface.tree.query(points)
    want = np.full(len(points), np.inf)
    for i, (point, vertex) in enumerate(zip(points, nearest)):
        around = surface._incident[vertex]
        around = around[around >= 0]
        found = closest_point(vertices[faces[around]], np.repeat(point[None], len(around), 0))
        want[i] = np.linalg.norm(found - point, axis=1).min()
    np.testing.assert_allclose(np.abs(distance), want, rtol=1e-9, atol=1e-12)
    assert np.isin(face, surface._incident[nearest]).all()


def test_an_analysed_part_is_inspected_without_segmenting_it_again(monkeypatch):
    import importlib

    from curvhist.inspect import measure_part
    from curvhist.mesh import Mesh
    from curvhist.pipeline import analyze
    from test_inspect import chamfered_box, noisy

    vertices, faces, _ = chamfered_box()
    mesh = Mesh(noisy(vertices, faces, 0.02), faces)
    analysis = analyze(mesh)
    fresh = measure_part(mesh)

    def no_segmentation(*args, **kwargs):
        raise AssertionError("segmented again")

    monkeypatch.setattr(importlib.import_module("curvhist.segment"), "segment", no_segmentation)
    reused = measure_part(mesh, analysis=analysis)
    np.testing.assert_array_equal(reused.labels, fresh.labels)
    assert "segmentation" not in reused.timings
    assert [(f["kind"], f["measured"]) for f in reused.features] == [
        (f["kind"], f["measured"]) for f in fresh.features
    ]


def _turned_part_regions(rotation):
    """Regions of a turned part (a flange: its two faces, an outer cylinder and three bolt
    holes at irregular angles), turned by ``rotation``: only the fields alignment reads."""
    from types import SimpleNamespace

    def region(kind, area, **params):
        params = {
            k: rotation @ np.asarray(v, float) if k != "radius" else v for k, v in params.items()
        }
        fit = SimpleNamespace(params=params)
        axis = params.get("axis")
        return SimpleNamespace(type=kind, area=area, fit=fit, axis=axis)

    regions = {
        0: region("plane", 3000.0, normal=[0, 0, 1], point=[0, 0, 10]),
        1: region("plane", 2900.0, normal=[0, 0, -1], point=[0, 0, 0]),
        2: region("cylinder", 1000.0, axis=[0, 0, 1], point=[0, 0, 0], radius=60.0),
    }
    for i, degrees in enumerate((10, 80, 200)):
        angle = np.radians(degrees)
        centre = [45 * np.cos(angle), 45 * np.sin(angle), 0]
        regions[3 + i] = region("cylinder", 100.0 - i, axis=[0, 0, 1], point=centre, radius=5.5)
    for r in regions.values():
        if r.type == "plane":
            r.fit.params["offset"] = float(r.fit.params["normal"] @ r.fit.params["point"])
    return regions


def test_a_turned_part_gets_its_exact_rotation_whatever_the_sense_and_turn():
    from curvhist.inspect.align import _rotation_angle, _rotation_vector, rotation_hypotheses

    flip = _rotation_vector(np.array([np.pi, 0, 0]))
    for turn_degrees in (37.0, 151.0):
        truth = _rotation_vector(np.radians(turn_degrees) * np.array([0, 0, 1.0])) @ flip
        scan = _turned_part_regions(truth)
        nominal = _turned_part_regions(np.eye(3))
        errors = [_rotation_angle(r @ truth) for r in rotation_hypotheses(scan, nominal)]
        assert min(errors) < 1e-6  # scan-to-nominal is truth^-1
