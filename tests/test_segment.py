"""Segmentation (paper Sec. 4.1) on parts built in code whose per-face primitives are known."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import curvhist
from curvhist import _core
from curvhist.cli import main
from curvhist.evaluate import GroundTruth, score_segmentation
from curvhist.segment import segment

# ---- parts built in code: (vertices, faces, primitive id per face) ---------------------------


def _grid(origin, du, dv, nu, nv):
    """Planar quad grid origin + i du / nu + j dv / nv, two triangles a quad (normal du x dv)."""
    i, j = np.meshgrid(np.arange(nu + 1), np.arange(nv + 1), indexing="ij")
    points = (
        np.asarray(origin, float)
        + (i.ravel() / nu)[:, None] * np.asarray(du, float)
        + (j.ravel() / nv)[:, None] * np.asarray(dv, float)
    )
    a = (np.arange(nu)[:, None] * (nv + 1) + np.arange(nv)[None, :]).ravel()
    b, c, d = a + (nv + 1), a + (nv + 2), a + 1
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    return points, faces


def _assemble(patches):
    """Concatenate (points, faces, label) patches, weld equal vertices and orient outward."""
    vertices, faces, labels, offset = [], [], [], 0
    for points, patch_faces, label in patches:
        vertices.append(np.round(points, 12))
        faces.append(patch_faces + offset)
        labels.append(np.full(len(patch_faces), label))
        offset += len(points)
    _mesh, v, f, _report, _vertex_map, origin = _core.repair_mesh(
        np.ascontiguousarray(np.concatenate(vertices)),
        np.ascontiguousarray(np.concatenate(faces), np.int64),
        True,
        True,
    )
    return v, f, np.concatenate(labels)[origin.astype(np.int64)]


def box(size=(10.0, 8.0, 6.0), step=0.4):
    """An axis-aligned box: six planar sides, sharp 90-degree edges."""
    n = [max(2, round(s / step)) for s in size]
    patches = []
    for axis in range(3):
        u, v = [a for a in range(3) if a != axis]
        du, dv = np.zeros(3), np.zeros(3)
        du[u], dv[v] = size[u], size[v]
        for side in (0, 1):
            origin = np.zeros(3)
            origin[axis] = side * size[axis]
            points, faces = _grid(origin, du, dv, n[u], n[v])
            patches.append((points, faces, 2 * axis + side))
    return _assemble(patches)


def _ring_strip(ring_a, ring_b, layers):
    """Faces between two closed rings of equal length, with ``layers`` interpolated rows."""
    n = len(ring_a)
    t = np.linspace(0.0, 1.0, layers + 1)
    points = np.concatenate([(1 - s) * ring_a + s * ring_b for s in t])
    rows = np.arange(layers)[:, None] * n
    k = np.arange(n)[None, :]
    a, b = (rows + k).ravel(), (rows + (k + 1) % n).ravel()
    c, d = b + n, a + n
    return points, np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])


def plate_with_hole(width=12.0, height=4.0, radius=2.5, around=96, step=0.4):
    """A square plate with a through hole: top, bottom, four outer sides, the hole's cylinder."""
    theta = 2 * np.pi * np.arange(around) / around  # around % 8 == 0: corners are vertices
    half = width / 2
    direction = np.stack([np.cos(theta), np.sin(theta)], 1)
    square = direction * (half / np.abs(direction).max(axis=1))[:, None]
    circle = radius * direction

    def lift(xy, z):
        return np.column_stack([xy, np.full(len(xy), z)])

    radial = max(2, round((half - radius) / step))
    vertical = max(2, round(height / step))
    patches = []
    for z, label in ((0.0, 0), (height, 1)):
        points, faces = _ring_strip(lift(circle, z), lift(square, z), radial)
        patches.append((points, faces, label))
    hole_points, hole_faces = _ring_strip(lift(circle, 0.0), lift(circle, height), vertical)
    patches.append((hole_points, hole_faces, 2))
    wall_points, wall_faces = _ring_strip(lift(square, 0.0), lift(square, height), vertical)
    centre = wall_points[wall_faces].mean(axis=1)
    x, y = centre[:, 0], centre[:, 1]
    side = np.where(np.abs(x) >= np.abs(y), np.where(x > 0, 0, 1), np.where(y > 0, 2, 3))
    for s in range(4):
        patches.append((wall_points, wall_faces[side == s], 3 + s))
    return _assemble(patches)


def capsule(radius=3.0, length=8.0, around=64, step=0.3):
    """A cylinder with two hemispherical caps: tangent boundaries only."""
    theta = 2 * np.pi * np.arange(around) / around
    ring = np.column_stack([np.cos(theta), np.sin(theta), np.zeros(around)])
    vertical = max(2, round(length / step))
    side_points, side_faces = _ring_strip(radius * ring, radius * ring + [0, 0, length], vertical)
    patches = [(side_points, side_faces, 0)]
    latitudes = max(4, round(np.pi * radius / 2 / step))
    for sign, z0, label in ((-1, 0.0, 1), (1, length, 2)):
        phi = np.linspace(0, np.pi / 2, latitudes + 1)[:-1]  # leave the pole out
        rings = [radius * np.cos(p) * ring + [0, 0, z0 + sign * radius * np.sin(p)] for p in phi]
        points, faces = [], []
        for k in range(len(rings) - 1):
            p, f = _ring_strip(rings[k], rings[k + 1], 1)
            faces.append(f + sum(len(x) for x in points))
            points.append(p)
        pole = np.array([[0, 0, z0 + sign * radius]])
        last = rings[-1]
        offset = sum(len(x) for x in points)
        k = np.arange(around)
        fan = np.stack([offset + k, offset + (k + 1) % around, np.full(around, offset + around)], 1)
        points += [last, pole]
        faces.append(fan)
        patches.append((np.concatenate(points), np.concatenate(faces), label))
    return _assemble(patches)


def _truth(vertices, faces, labels):
    return GroundTruth.from_arrays(labels, vertices=vertices, faces=faces)


def _purities(labels, truth_labels):
    out = []
    for label in np.unique(labels[labels >= 0]):
        counts = np.bincount(truth_labels[labels == label])
        out.append(counts.max() / counts.sum())
    return np.array(out)


# ---- exact recovery ------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("builder", "options", "primitives", "purity"),
    [
        (box, {}, 6, 1.0),
        (plate_with_hole, {}, 7, 1.0),
        (capsule, {"curvature": "signedmax"}, 3, 1.0),
        # Tangent boundaries located by the mean curvature: to within a row of triangles
        # (the histogram stage; the fit refinement moves this tangent boundary by a row the
        # wrong way on the cylinder: purity 0.969 -> 0.939, see docs/segmentation.md).
        (capsule, {"refine": "none"}, 3, 0.95),
    ],
    ids=["box", "plate_with_hole", "capsule_signedmax", "capsule_mean"],
)
def test_finds_the_primitives(builder, options, primitives, purity):
    vertices, faces, truth = builder()
    result = segment(curvhist.Mesh(vertices, faces), **options)
    score = score_segmentation(result.labels, _truth(vertices, faces, truth))
    assert result.region_count == primitives
    assert score.f1 == 1.0
    assert score.one_primitive_fraction == 1.0
    assert np.all(_purities(result.labels, truth) >= purity)


def test_box_is_exact_at_every_scale():
    vertices, faces, truth = box()
    for rings in (1, 2, 3):
        labels = segment(curvhist.Mesh(vertices, faces), rings=rings).labels
        assert np.all(_purities(labels, truth) == 1.0), rings


def fan_capped_cylinder(radius=3.0, length=6.0, around=96, step=0.2):
    """A cylinder whose planar end caps are fans of long sliver triangles from one rim vertex
    (as STL exporters write them): no cap vertex lies off the rim, which is on the cylinder."""
    theta = 2 * np.pi * np.arange(around) / around
    ring = np.column_stack([radius * np.cos(theta), radius * np.sin(theta), np.zeros(around)])
    side_points, side_faces = _ring_strip(ring, ring + [0, 0, length], max(2, round(length / step)))
    patches = [(side_points, side_faces, 0)]
    k = np.arange(1, around - 1)
    fan = np.stack([np.zeros_like(k), k, k + 1], 1)
    patches.append((ring, fan[:, ::-1], 1))
    patches.append((ring + [0, 0, length], fan, 2))
    return _assemble(patches)


def test_sliver_caps_are_not_merged_into_the_cylinder():
    """The vertex residuals of the caps are ~0 under the cylinder (every cap vertex is on the
    rim); only their faces' normals show that they are planes. The merge used to join all
    three into one 'cylinder'."""
    vertices, faces, truth = fan_capped_cylinder()
    result = segment(curvhist.Mesh(vertices, faces))
    assert result.region_count == 3
    assert np.all(_purities(result.labels, truth) == 1.0)
    assert sorted(result.region_types) == ["cylinder", "plane", "plane"]


def test_capsule_needs_the_secondary_curvature():
    """A sphere and a cylinder of one radius share their largest curvature 1 / r; the other
    principal curvature (1 / r against 0) separates them in the histogram stage; without it,
    the fit-verified split finds the three primitives from the one mixed region."""
    vertices, faces, truth = capsule()
    mesh = curvhist.Mesh(vertices, faces)
    histogram_only = segment(mesh, curvature="signedmax", secondary_split=False, refine="none")
    assert histogram_only.region_count == 1
    assert segment(mesh, curvature="signedmax", secondary_split=False).region_count == 3
    result = segment(mesh, curvature="signedmax", refine="none")
    assert result.region_count == 3
    assert result.tree[0]["secondary"]
    assert np.all(_purities(result.labels, truth) == 1.0)


def test_sparse_cad_box_is_its_six_sides():
    """A box of 12 triangles (an STL export): no vertex lies off a crease and no side has an
    interior, so only the crease split finds the sides; each side is one 2-triangle region."""
    size = np.array([4.0, 3.0, 2.0])
    patches = []
    for axis in range(3):
        u, v = [a for a in range(3) if a != axis]
        du, dv = np.zeros(3), np.zeros(3)
        du[u], dv[v] = size[u], size[v]
        for side in (0, 1):
            origin = np.zeros(3)
            origin[axis] = side * size[axis]
            points, faces = _grid(origin, du, dv, 1, 1)
            patches.append((points, faces, 2 * axis + side))
    vertices, faces, truth = _assemble(patches)
    mesh = curvhist.Mesh(vertices, faces)
    assert mesh.face_count == 12 and mesh.vertex_count == 8
    result = segment(mesh)
    assert result.region_count == 6
    assert result.tree[0]["creases"]
    assert np.all(_purities(result.labels, truth) == 1.0)
    assert all(len(r.neighbours) == 4 for r in result.regions)
    assert segment(mesh, crease_split=False).region_count == 1


# ---- the result's structure ----------------------------------------------------------------


@pytest.fixture(scope="module")
def plate():
    vertices, faces, truth = plate_with_hole()
    mesh = curvhist.Mesh(vertices, faces)
    return mesh, truth, segment(mesh)


def test_partition_and_region_table(plate):
    mesh, _truth_labels, result = plate
    labels = result.labels
    assert labels.dtype == np.int32 and labels.shape == (mesh.face_count,)
    assert labels.min() == 0 and labels.max() == result.region_count - 1
    assert sum(r.face_count for r in result.regions) == mesh.face_count
    assert sum(r.area for r in result.regions) == pytest.approx(mesh.face_areas().sum())
    for region in result.regions:
        assert region.face_count == np.count_nonzero(labels == region.label)
        used = np.unique(mesh.faces[labels == region.label])
        assert region.vertex_count == len(used)
        for other in region.neighbours:
            assert region.label in result.regions[other].neighbours
    # The hole touches top, bottom and no outer side.
    hole = result.regions[int(np.bincount(labels[_truth_labels == 2]).argmax())]
    assert len(hole.neighbours) == 2


def test_tree_records_thresholds_and_histograms(plate):
    _mesh, _truth_labels, result = plate
    root = result.tree[0]
    assert root["depth"] == 0 and root["parent"] is None and root["outcome"] == "split"
    assert root["thresholds"] and root["peaks"]
    leaves = [node for node in result.tree if node["region"] is not None]
    assert {node["region"] for node in leaves} <= set(range(result.region_count))
    for node in result.tree[1:]:
        assert node["id"] in result.tree[node["parent"]]["children"]
    json.dumps(result.to_dict())


def test_keep_edges_leaves_edge_faces_unassigned(plate):
    mesh, truth, result = plate
    kept = segment(mesh, keep_edges=True)
    edge = kept.labels < 0
    assert 0 < edge.sum() < 0.5 * mesh.face_count
    assert np.all(result.labels >= 0)
    # The regions' cores are pure.
    assert np.all(_purities(kept.labels, truth) == 1.0)


def test_scale_invariant(plate):
    mesh, _truth_labels, result = plate
    scaled = segment(curvhist.Mesh(mesh.vertices * 37.5 + 3.0, mesh.faces))
    assert np.array_equal(scaled.labels, result.labels)


def test_deterministic_across_runs_and_thread_counts(plate, tmp_path):
    mesh, _truth_labels, result = plate
    assert np.array_equal(segment(mesh).labels, result.labels)
    np.save(tmp_path / "v.npy", mesh.vertices)
    np.save(tmp_path / "f.npy", mesh.faces)
    script = (
        "import numpy as np, curvhist, sys; d = sys.argv[1]; "
        "m = curvhist.Mesh(np.load(d + '/v.npy'), np.load(d + '/f.npy')); "
        "np.save(d + '/labels.npy', curvhist.segment(m).labels)"
    )
    env = {**os.environ, "RAYON_NUM_THREADS": "1"}
    subprocess.run([sys.executable, "-c", script, str(tmp_path)], check=True, env=env)
    assert np.array_equal(np.load(tmp_path / "labels.npy"), result.labels)


# ---- bad input -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "options",
    [
        {"curvature": "gauss"},
        {"min_region_faces": 0},
        {"valley_fraction": 0.0},
        {"valley_fraction": 1.5},
        {"rings": 0},
        {"max_rings": 0},
        {"bins": 2},
        {"bandwidth": -1.0},
        {"range": (1.0, -1.0)},
        {"noise_target": 0.0},
        {"normals": "none"},
        {"refine_level": 0.5},
        {"refine_level": 0.0},
        {"refine_fit_points": 5},
        {"refine_smoothness": -1.0},
    ],
)
def test_invalid_options_raise_value_error(plate, options):
    mesh = plate[0]
    with pytest.raises(ValueError):
        segment(mesh, **options)


def test_not_a_mesh_is_a_type_error():
    with pytest.raises(TypeError, match="curvhist.Mesh"):
        segment(np.zeros((3, 3)))


def test_degenerate_mesh_gives_a_clear_error():
    vertices = np.zeros((3, 3))
    with pytest.raises(ValueError, match="edge of positive length"):
        segment(curvhist.Mesh(vertices, [[0, 1, 2]]))


def test_single_triangle_is_one_region():
    result = segment(curvhist.Mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]]))
    assert result.labels.tolist() == [0]
    assert result.regions[0].neighbours == ()


# ---- command line --------------------------------------------------------------------------


def test_cli_writes_labels_ply_and_json(plate, tmp_path, capsys):
    trimesh = pytest.importorskip("trimesh")
    mesh = plate[0]
    source = tmp_path / "plate.ply"
    curvhist.io.write_ply(source, mesh.vertices, mesh.faces)
    out = tmp_path / "out"
    assert main(["segment", str(source), "-o", str(out), "-q"]) == 0
    labels = np.load(out / "labels.npy")
    assert labels.dtype == np.int32 and len(labels) == mesh.face_count
    loaded = trimesh.load(out / "segments.ply", process=False)
    assert len(loaded.faces) == mesh.face_count
    colours = loaded.visual.face_colors[:, :3]
    for label in np.unique(labels):
        assert len(np.unique(colours[labels == label], axis=0)) == 1
    own = curvhist.load(out / "segments.ply")
    assert np.array_equal(own.face_attributes["label"], labels)
    summary = json.loads((out / "segments.json").read_text())
    assert summary["region_count"] == labels.max() + 1
    assert summary["tree"][0]["depth"] == 0


def test_cli_keep_edges(plate, tmp_path):
    mesh = plate[0]
    source = tmp_path / "plate.ply"
    curvhist.io.write_ply(source, mesh.vertices, mesh.faces)
    assert main(["segment", str(source), "-o", str(tmp_path / "o"), "-q", "--keep-edges"]) == 0
    assert (np.load(tmp_path / "o" / "labels.npy") < 0).any()


@pytest.mark.parametrize(
    "arguments",
    [["missing.ply"], ["MESH", "--rings", "0"], ["MESH", "--min-region-faces", "0"]],
)
def test_cli_bad_input_exits_2_and_writes_nothing(plate, tmp_path, capsys, arguments):
    mesh = plate[0]
    source = tmp_path / "plate.ply"
    curvhist.io.write_ply(source, mesh.vertices, mesh.faces)
    arguments = [
        str(source) if a == "MESH" else str(tmp_path / a) if a.endswith(".ply") else a
        for a in arguments
    ]
    out = tmp_path / "out"
    assert main(["segment", *arguments, "-o", str(out)]) == 2
    error = capsys.readouterr().err.strip()
    assert error.startswith("curvhist: error:") and "\n" not in error
    assert not out.exists()
