"""Shared fixtures: analytic meshes built in code, and the optional ../shared data."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared" / "data"
SAMPLE = REPO / "data" / "samples" / "flat_target.ply"


def shared_path(*parts: str) -> Path:
    """A path under ../shared/data, or skip the test when that data is not present."""
    path = SHARED.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"shared data not present: {path}")
    return path


def parametric_grid(
    surface,
    nu: int,
    nv: int,
    *,
    periodic_u: bool,
    periodic_v: bool,
    jitter: float = 0.0,
    random_diagonals: bool = False,
    seed: int = 0,
):
    """Triangulate ``surface(u, v) -> (..., 3)`` over [0, 1)^2 on an nu x nv grid.

    ``jitter`` moves each grid point by up to that fraction of a cell in parameter space (the
    point stays exactly on the surface); ``random_diagonals`` splits each quad along a random
    diagonal, as irregular scans are. Faces are wound so that the normal is du x dv.
    """
    rng = np.random.default_rng(seed)
    u_count, v_count = nu + (0 if periodic_u else 1), nv + (0 if periodic_v else 1)
    u, v = np.meshgrid(np.arange(u_count) / nu, np.arange(v_count) / nv, indexing="ij")
    if jitter:
        u = u + rng.uniform(-jitter, jitter, u.shape) / nu
        v = v + rng.uniform(-jitter, jitter, v.shape) / nv
        if not periodic_u:
            u[0], u[-1] = 0.0, 1.0
        if not periodic_v:
            v[:, 0], v[:, -1] = 0.0, 1.0
    vertices = surface(u.ravel(), v.ravel())

    def index(i, j):
        return (i % u_count) * v_count + (j % v_count)

    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    i, j = i.ravel(), j.ravel()
    a, b, c, d = index(i, j), index(i + 1, j), index(i + 1, j + 1), index(i, j + 1)
    flip = rng.random(len(a)) < 0.5 if random_diagonals else np.zeros(len(a), bool)
    first = np.where(flip[:, None], np.stack([a, b, d], 1), np.stack([a, b, c], 1))
    second = np.where(flip[:, None], np.stack([b, c, d], 1), np.stack([a, c, d], 1))
    return vertices, np.concatenate([first, second]).astype(np.int64)


def sphere_surface(radius: float):
    def surface(u, v):
        theta = np.pi * (0.02 + 0.96 * v)  # stay clear of the poles
        phi = 2 * np.pi * u
        return radius * np.stack(
            [np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], axis=1
        )

    return surface


def cylinder_surface(radius: float, height: float):
    def surface(u, v):
        phi = 2 * np.pi * u
        return np.stack([radius * np.cos(phi), radius * np.sin(phi), height * v], axis=1)

    return surface


def torus_surface(major: float, minor: float):
    def surface(u, v):
        phi, theta = 2 * np.pi * u, 2 * np.pi * v
        ring = major + minor * np.cos(theta)
        return np.stack([ring * np.cos(phi), ring * np.sin(phi), minor * np.sin(theta)], axis=1)

    return surface


def plane_surface(size: float):
    def surface(u, v):
        return np.stack([size * u, size * v, np.zeros_like(u)], axis=1)

    return surface


def icosphere(radius: float = 10.0, subdivisions: int = 4):
    """Closed near-uniform sphere, outward faces."""
    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
    return np.asarray(sphere.vertices, float), np.asarray(sphere.faces, np.int64)


@pytest.fixture
def sample_mesh_path() -> Path:
    return SAMPLE
