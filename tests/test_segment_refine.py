"""Fit-verified refinement through the Python API and the CLI (refine="fit" / "none")."""

from __future__ import annotations

import numpy as np
import pytest

import curvhist
from curvhist.cli import main


def _sliver_box() -> curvhist.Mesh:
    """A closed box 100 x 100 x 20 whose top and bottom are fans of 2 x 40 long slivers."""
    n = 40
    xs = np.linspace(0.0, 100.0, n + 1)
    vertices, faces = [], []

    def add(p):
        vertices.append(p)
        return len(vertices) - 1

    rows = {}
    for z in (0.0, 20.0):
        for y in (0.0, 100.0):
            rows[(z, y)] = [add((x, y, z)) for x in xs]
    for z, flip in ((20.0, False), (0.0, True)):
        a, b = rows[(z, 0.0)], rows[(z, 100.0)]
        for j in range(n):
            tris = [(a[j], a[j + 1], b[j + 1]), (a[j], b[j + 1], b[j])]
            faces += [(t[0], t[2], t[1]) if flip else t for t in tris]
    for y, flip in ((0.0, False), (100.0, True)):
        lo, hi = rows[(0.0, y)], rows[(20.0, y)]
        for j in range(n):
            tris = [(lo[j], lo[j + 1], hi[j + 1]), (lo[j], hi[j + 1], hi[j])]
            faces += [(t[0], t[2], t[1]) if flip else t for t in tris]
    for j, flip in ((0, True), (n, False)):
        q = [
            rows[(0.0, 0.0)][j],
            rows[(0.0, 100.0)][j],
            rows[(20.0, 100.0)][j],
            rows[(20.0, 0.0)][j],
        ]
        tris = [(q[0], q[1], q[2]), (q[0], q[2], q[3])]
        faces += [(t[0], t[2], t[1]) if flip else t for t in tris]
    return curvhist.Mesh(np.array(vertices, float), np.array(faces, np.int64))


def test_refined_sliver_box_has_one_region_per_plane():
    mesh = _sliver_box()
    seg = curvhist.segment(mesh)
    assert seg.region_count == 6
    assert seg.region_types == ["plane"] * 6
    assert np.isfinite(seg.noise_sigma) and seg.noise_sigma > 0


def test_refine_none_is_the_histogram_segmentation():
    mesh = _sliver_box()
    seg = curvhist.segment(mesh, refine="none")
    assert seg.region_types is None
    assert seg.options["refine"] == "none"


def test_unknown_refine_is_a_clear_error():
    with pytest.raises(ValueError, match="refine"):
        curvhist.segment(_sliver_box(), refine="graphcut")


def test_cli_refine_option(tmp_path, capsys):
    path = tmp_path / "box.ply"
    mesh = _sliver_box()
    import trimesh

    trimesh.Trimesh(mesh.vertices, mesh.faces, process=False).export(path)
    for mode in ("none", "fit"):
        out = tmp_path / mode
        assert main(["segment", str(path), "-o", str(out), "--refine", mode, "-q"]) == 0
        assert (out / "labels.npy").exists()
    assert main(["segment", str(path), "-o", str(tmp_path / "x"), "--refine", "bad"]) == 2


def _shared_mesh(name: str, variant: str):
    import warnings

    from curvhist.evaluate import load_ground_truth
    from support import shared_path

    truth = load_ground_truth(shared_path("synthetic", f"{name}.gt.json"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        mesh = curvhist.load(shared_path("synthetic", f"{name}.{variant}.ply"))
    return mesh, truth


def test_very_noisy_part_is_segmented_on_bilateral_normals():
    # At noise 0.3 of an edge the scale rule asks for 4 rings: the mesh is segmented on
    # bilaterally filtered normals (without: one-primitive share 0.54 on the bracket; with: 0.76).
    from curvhist.evaluate import score_segmentation

    mesh, truth = _shared_mesh("bracket", "noise0.3")
    seg = curvhist.segment(mesh)
    assert seg.options["normal_filter"] == "bilateral"
    score = score_segmentation(seg.labels, truth)
    assert score.one_primitive_fraction >= 0.7, score.one_primitive_fraction


def test_bilateral_normals_stay_off_below_four_rings():
    mesh, _ = _shared_mesh("bracket", "noise0.05")
    seg = curvhist.segment(mesh)
    assert seg.rings < 4 and seg.options["normal_filter"] == "none"
    assert np.array_equal(seg.labels, curvhist.segment(mesh, normal_filter="none").labels)


def test_unknown_normal_filter_is_a_clear_error():
    with pytest.raises(ValueError, match="normal_filter"):
        curvhist.segment(_sliver_box(), normal_filter="gaussian")
