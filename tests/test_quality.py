"""Quality measures (Tables 4a/4b, eq. 10-11) and the noise sigma."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import curvhist
from curvhist.cli import main
from curvhist.histogram import Mixture
from curvhist.io import write_ply
from curvhist.quality import mixture_quality, quality, verdict
from support import icosphere, parametric_grid, plane_surface, rng


@pytest.mark.parametrize(
    ("sigma", "expected"),
    [
        (0.0, "good"),
        (0.0199, "good"),
        (0.02, "middle"),
        (0.0299, "middle"),
        (0.03, "bad"),
        (math.nan, "unknown"),
    ],
)
def test_verdict_bands(sigma, expected):
    assert verdict(sigma, 0.01) == expected


def test_mixture_table_and_sharp_outliers():
    mixture = Mixture(
        weights=np.array([0.5, 0.4, 0.1]),
        means=np.array([0.0, 0.2, 0.5]),
        stds=np.array([0.02, 0.03, 0.005]),
        iterations=1,
        converged=True,
        log_likelihood=0.0,
    )
    table = mixture_quality(mixture)
    assert table["outlier"] == [False, False, True]
    assert table["mean"] == pytest.approx(0.055 / 3)
    assert table["weighted_mean"] == pytest.approx(0.0225)
    assert table["weighted_mean_without_outliers"] == pytest.approx(0.022 / 0.9)
    assert math.isnan(mixture_quality(None)["mean"])


def _noisy(vertices, faces, sigma_edges, seed):
    mesh = curvhist.Mesh(vertices, faces)
    sigma = sigma_edges * mesh.mean_edge_length
    normals = mesh.vertex_normals("area")
    noise = rng(seed).normal(0, sigma, len(vertices))
    return curvhist.Mesh(vertices + normals * noise[:, None], faces), sigma


def test_noise_sigma_of_two_regions():
    """Sphere + plane as two regions, noise 0.15 mean edge: the pooled noise is within 10 % in
    at least 4 of 5 seeds, and noisier meshes get worse verdicts."""
    vs, fs = icosphere(10.0, 3)
    vp, fp = parametric_grid(plane_surface(30.0), 30, 30, periodic_u=False, periodic_v=False)
    vertices = np.concatenate([vs, vp + np.array([0, 0, -20.0])])
    faces = np.concatenate([fs, fp + len(vs)])
    labels = np.concatenate([np.zeros(len(fs), np.int64), np.ones(len(fp), np.int64)])
    good = 0
    for seed in range(5):
        mesh, sigma = _noisy(vertices, faces, 0.15, seed)
        q = quality(mesh, labels)
        good += abs(q.noise_sigma - sigma) <= 0.1 * sigma
        assert q.regions["count"] == 2
        assert [p.type for p in q.primitives] == ["sphere", "plane"]
    assert good >= 4
    clean = quality(curvhist.Mesh(vertices, faces), labels)
    noisy = quality(_noisy(vertices, faces, 0.3, 0)[0], labels)
    assert clean.regions["weighted_sigma_mean"] < noisy.regions["weighted_sigma_mean"]
    assert clean.noise_sigma < 1e-9
    order = ["good", "middle", "bad"]
    assert order.index(clean.verdict) <= order.index(noisy.verdict)


def test_quality_coefficient_follows_eq_11():
    vs, fs = icosphere(10.0, 3)
    mesh, _ = _noisy(vs, fs, 0.1, 0)
    q = quality(mesh)
    sphere = q.primitives[0]
    assert sphere.type == "sphere"
    assert sphere.quality == pytest.approx(sphere.sigma_mean)


def test_cli_quality_json(tmp_path, capsys):
    v, f = icosphere(5.0, 3)
    write_ply(tmp_path / "s.ply", v, f)
    assert main(["quality", str(tmp_path / "s.ply"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["verdict"] in ("good", "middle", "bad")
    assert out["region_table"][0]["type"] == "sphere"
    assert main(["quality", str(tmp_path / "missing.ply")]) == 2
