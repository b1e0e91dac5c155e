"""Curvature shared between the pipeline's stages (issue 13): while sharing is on, a scale is
computed once and handed to every stage, with results identical to separate computations."""

import numpy as np
import pytest

import curvhist
from curvhist.segment import segment


@pytest.fixture
def noisy_torus():
    rng = np.random.default_rng(3)
    nu, nv = 60, 24
    u, v = np.meshgrid(
        np.linspace(0, 2 * np.pi, nu, endpoint=False),
        np.linspace(0, 2 * np.pi, nv, endpoint=False),
        indexing="ij",
    )
    ring = 10 + 3 * np.cos(v)
    vertices = np.stack([ring * np.cos(u), ring * np.sin(u), 3 * np.sin(v)], -1).reshape(-1, 3)
    vertices += rng.normal(0, 0.02, vertices.shape)
    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    a, b = i.ravel(), j.ravel()

    def index(p, q):
        return (p % nu) * nv + (q % nv)

    faces = np.concatenate(
        [
            np.stack([index(a, b), index(a + 1, b), index(a + 1, b + 1)], 1),
            np.stack([index(a, b), index(a + 1, b + 1), index(a, b + 1)], 1),
        ]
    )
    return curvhist.Mesh(vertices, faces)


def test_a_shared_scale_is_computed_once_and_equals_a_separate_computation(noisy_torus):
    separate = curvhist.curvature(noisy_torus, rings=2)
    noisy_torus._core.share_curvature(True)
    try:
        first = curvhist.curvature(noisy_torus, rings=2)
        second = curvhist.curvature(noisy_torus, rings=2)
        other = curvhist.curvature(noisy_torus, rings=1)
    finally:
        noisy_torus._core.share_curvature(False)
    assert np.shares_memory(first.kmin, second.kmin)  # one computation
    assert not np.shares_memory(first.kmin, other.kmin)
    for name in ("kmin", "kmax", "mean", "gauss", "dmin", "dmax", "normals"):
        np.testing.assert_array_equal(getattr(first, name), getattr(separate, name))
        assert not getattr(first, name).flags.writeable
    after = curvhist.curvature(noisy_torus, rings=2)  # sharing off: computed again
    assert not np.shares_memory(after.kmin, first.kmin)
    np.testing.assert_array_equal(first.kmax, after.kmax)  # still readable after "off"


def test_segmentation_with_shared_curvature_is_unchanged(noisy_torus):
    alone = segment(noisy_torus, refine="none")
    noisy_torus._core.share_curvature(True)
    try:
        curvhist.curvature(noisy_torus, rings=1)
        shared = segment(noisy_torus, refine="none")
    finally:
        noisy_torus._core.share_curvature(False)
    np.testing.assert_array_equal(alone.labels, shared.labels)
    np.testing.assert_array_equal(alone.values, shared.values)
    assert alone.rings == shared.rings


def test_the_segmentation_takes_the_one_ring_out_of_the_shared_curvatures(noisy_torus):
    # The one ring only chooses the scale: once the segmentation has it, sharing forgets it,
    # so that it is not held beside the wider rings (a later request computes it again).
    noisy_torus._core.share_curvature(True)
    try:
        before = curvhist.curvature(noisy_torus, rings=1)
        wider = curvhist.curvature(noisy_torus, rings=3)
        segment(noisy_torus, refine="none")
        after = curvhist.curvature(noisy_torus, rings=1)
        wider_after = curvhist.curvature(noisy_torus, rings=3)
    finally:
        noisy_torus._core.share_curvature(False)
    assert not np.shares_memory(before.kmin, after.kmin)
    np.testing.assert_array_equal(before.kmin, after.kmin)
    assert np.shares_memory(wider.kmin, wider_after.kmin)  # other scales stay shared


def test_mean_only_keeps_a_copy_of_the_mean_curvature_and_drops_the_rest(noisy_torus):
    full = curvhist.curvature(noisy_torus)
    lean = full.mean_only()
    np.testing.assert_array_equal(lean.normalized("mean"), full.normalized("mean"))
    assert not np.shares_memory(lean.mean, full.mean)
    assert not lean.mean.flags.writeable
    assert all(getattr(lean, name) is None for name in ("kmin", "kmax", "dmin", "normals"))
    assert (lean.rings, lean.undefined_count) == (full.rings, full.undefined_count)


def test_the_pipeline_without_keep_curvature_gives_the_same_results(noisy_torus):
    kept = curvhist.analyze(noisy_torus, fit_primitives=False)
    seen = []
    lean = curvhist.analyze(
        noisy_torus,
        fit_primitives=False,
        keep_curvature=False,
        on_curvature_ready=lambda result: seen.append(result.curvature),
    )
    np.testing.assert_array_equal(lean.segmentation.labels, kept.segmentation.labels)
    np.testing.assert_array_equal(lean.curvature.mean, kept.curvature.mean)
    assert lean.curvature.dmin is None
    # the hook saw the full curvature (before the result let go of it)
    np.testing.assert_array_equal(seen[0].dmin, kept.curvature.dmin)
