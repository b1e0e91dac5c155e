"""Principal curvatures on analytic surfaces: accuracy, sign, invariance, noise."""

from __future__ import annotations

import numpy as np
import pytest

import curvhist
from support import (
    cylinder_surface,
    icosphere,
    parametric_grid,
    plane_surface,
    random_rotation,
    rng,
    sphere_surface,
    torus_surface,
)

IRREGULAR = {"jitter": 0.3, "random_diagonals": True}


def interior(mesh: curvhist.Mesh) -> np.ndarray:
    """Vertices away from the boundary (two rings), where the estimate is defined."""
    boundary = mesh.boundary_vertices
    edges = mesh.faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    near = boundary.copy()
    for _ in range(2):
        touched = near[edges[:, 0]] | near[edges[:, 1]]
        near[edges[touched].ravel()] = True
    return ~near


def sphere_mesh(irregular: bool, radius: float = 10.0):
    options = IRREGULAR if irregular else {}
    vertices, faces = parametric_grid(
        sphere_surface(radius), 120, 60, periodic_u=True, periodic_v=False, **options
    )
    return curvhist.Mesh(vertices, faces[:, [0, 2, 1]])  # the grid winds inward: flip


def cylinder_mesh(irregular: bool, radius: float = 5.0):
    options = IRREGULAR if irregular else {}
    vertices, faces = parametric_grid(
        cylinder_surface(radius, 20.0), 100, 60, periodic_u=True, periodic_v=False, **options
    )
    return curvhist.Mesh(vertices, faces)


def torus_mesh(irregular: bool, major: float = 10.0, minor: float = 3.0):
    options = IRREGULAR if irregular else {}
    vertices, faces = parametric_grid(
        torus_surface(major, minor), 160, 60, periodic_u=True, periodic_v=True, **options
    )
    return curvhist.Mesh(vertices, faces)


@pytest.mark.parametrize("irregular", [False, True])
def test_sphere_principal_curvatures_are_one_over_radius(irregular):
    mesh = sphere_mesh(irregular)
    curv = curvhist.curvature(mesh)
    inside = interior(mesh)
    # A wrong sign, a missing factor or a wrong frame is off by far more than 3%.
    assert np.median(np.abs(curv.kmin[inside] - 0.1)) < 0.003
    assert np.median(np.abs(curv.kmax[inside] - 0.1)) < 0.003
    assert np.all(curv.kmin[inside] <= curv.kmax[inside])
    assert np.allclose(curv.mean, (curv.kmin + curv.kmax) / 2, equal_nan=True)
    assert np.allclose(curv.gauss, curv.kmin * curv.kmax, equal_nan=True)


def test_closed_icosphere_has_no_undefined_vertex_and_flipped_normals_flip_the_sign():
    vertices, faces = icosphere(10.0, 4)
    outward = curvhist.curvature(curvhist.Mesh(vertices, faces))
    inward = curvhist.curvature(curvhist.Mesh(vertices, faces[:, ::-1]))
    assert outward.undefined_count == 0
    assert np.allclose(np.median(outward.mean), 0.1, rtol=0.02)
    assert np.allclose(np.median(inward.mean), -0.1, rtol=0.02)


@pytest.mark.parametrize("irregular", [False, True])
def test_cylinder_has_one_zero_and_one_inverse_radius_curvature(irregular):
    mesh = cylinder_mesh(irregular)
    curv = curvhist.curvature(mesh)
    inside = interior(mesh)
    assert np.median(np.abs(curv.kmax[inside] - 0.2)) < 0.006
    assert np.median(np.abs(curv.kmin[inside])) < 0.006
    # The zero-curvature direction is the axis.
    axis_alignment = np.abs(curv.dmin[inside, 2])
    assert np.median(axis_alignment) > 0.99


@pytest.mark.parametrize("irregular", [False, True])
def test_torus_curvatures_follow_the_analytic_formula(irregular):
    major, minor = 10.0, 3.0
    mesh = torus_mesh(irregular, major, minor)
    curv = curvhist.curvature(mesh)
    x, y, z = mesh.vertices.T
    cos_theta = (np.hypot(x, y) - major) / minor
    tube = np.full(len(x), 1 / minor)  # along the tube's circle
    ring = cos_theta / (major + minor * cos_theta)  # along the big circle (negative inside)
    expected_min, expected_max = np.minimum(tube, ring), np.maximum(tube, ring)
    assert np.median(np.abs(curv.kmax - expected_max)) < 0.01
    assert np.median(np.abs(curv.kmin - expected_min)) < 0.01
    inner = cos_theta < -0.7  # the hole side is saddle-shaped: negative Gaussian curvature
    assert np.all(curv.gauss[inner] < 0)
    assert np.all(curv.gauss[cos_theta > 0.7] > 0)


def test_plane_has_zero_curvature_even_when_irregular():
    vertices, faces = parametric_grid(
        plane_surface(10.0), 40, 40, periodic_u=False, periodic_v=False, **IRREGULAR
    )
    mesh = curvhist.Mesh(vertices, faces)
    curv = curvhist.curvature(mesh)
    assert np.nanmax(np.abs(curv.kmin)) < 1e-9
    assert np.nanmax(np.abs(curv.kmax)) < 1e-9


def test_normalized_histograms_are_invariant_under_scale_rotation_and_vertex_order():
    mesh = torus_mesh(True)
    reference = curvhist.histogram(curvhist.curvature(mesh).normalized("mean"))

    scaled = curvhist.Mesh(mesh.vertices * 37.5, mesh.faces)
    rotated = curvhist.Mesh(mesh.vertices @ random_rotation(3).T + [5.0, -2.0, 1.0], mesh.faces)
    order = rng(4).permutation(mesh.vertex_count)
    inverse = np.argsort(order)
    reordered = curvhist.Mesh(mesh.vertices[order], inverse[mesh.faces])
    for variant in (scaled, rotated, reordered):
        density = curvhist.histogram(curvhist.curvature(variant).normalized("mean")).density
        assert np.allclose(density, reference.density, rtol=1e-6, atol=1e-9 * density.max())


def test_curvature_scales_inversely_with_the_mesh():
    mesh = sphere_mesh(True)
    base = curvhist.curvature(mesh)
    scaled = curvhist.curvature(curvhist.Mesh(mesh.vertices * 4.0, mesh.faces))
    assert np.allclose(scaled.kmax, base.kmax / 4.0, equal_nan=True, rtol=1e-9)


def test_wider_rings_reduce_noise_on_a_noisy_cylinder():
    mesh = cylinder_mesh(False)
    generator = rng(7)
    normals = mesh.vertex_normals()
    noisy = curvhist.Mesh(
        mesh.vertices
        + normals * generator.normal(0, 0.15 * mesh.mean_edge_length, (mesh.vertex_count, 1)),
        mesh.faces,
    )
    inside = interior(noisy)
    spread = {}
    for rings in (1, 3):
        kmax = curvhist.curvature(noisy, rings=rings).kmax[inside]
        spread[rings] = np.std(kmax)
    assert spread[3] < spread[1] / 2


def test_bad_rings_are_rejected():
    mesh = sphere_mesh(False)
    with pytest.raises(ValueError):
        curvhist.curvature(mesh, rings=0)
    with pytest.raises(ValueError):
        curvhist.curvature(mesh, normals="bogus")


DETERMINISM_SCRIPT = """
import hashlib, sys
import numpy as np
import curvhist
mesh = curvhist.load(sys.argv[1])
curv = curvhist.curvature(mesh, rings=2)
hist = curvhist.histogram(curv.normalized("mean"))
digest = hashlib.sha256()
for array in (curv.kmin, curv.kmax, curv.dmin, curv.dmax, hist.density, hist.mixture.means):
    digest.update(np.ascontiguousarray(array).tobytes())
print(digest.hexdigest())
"""


def test_results_are_bit_identical_whatever_the_thread_count(sample_mesh_path):
    import os
    import subprocess
    import sys

    digests = set()
    for threads in ("1", "2", "3"):
        env = {**os.environ, "RAYON_NUM_THREADS": threads}
        result = subprocess.run(
            [sys.executable, "-c", DETERMINISM_SCRIPT, str(sample_mesh_path)],
            capture_output=True,
            text=True,
            env=env,
            check=True,
            timeout=120,
        )
        digests.add(result.stdout.strip())
    assert len(digests) == 1


def _curvature_in_child(path: str) -> float:
    mesh = curvhist.load(path)
    return float(np.nanmedian(curvhist.curvature(mesh, rings=2).kmax))


def test_forked_workers_do_not_hang_after_the_parent_used_the_core(sample_mesh_path):
    import multiprocessing

    expected = _curvature_in_child(str(sample_mesh_path))  # starts rayon's pool in the parent
    context = multiprocessing.get_context("fork")
    with context.Pool(2) as pool:
        result = pool.apply_async(_curvature_in_child, (str(sample_mesh_path),))
        assert result.get(timeout=60) == expected
