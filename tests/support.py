"""What the tests share: paths, the optional ../shared data, one random generator, analytic
mesh builders, the command line in a subprocess, strict JSON and the report schema, and
stand-ins for the stages the report renders.

Every random number comes from :func:`rng` (numpy's PCG64 with a fixed seed), so a failure
reproduces.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from curvhist.pipeline import PipelineResult, label_regions
from curvhist.primitive_types import type_or_other

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared" / "data"
SAMPLE = REPO / "data" / "samples" / "flat_target.ply"
SIDECAR = SAMPLE.with_name("flat_target.segments.json")


def shared_path(*parts: str) -> Path:
    """A path under ../shared/data, or skip the test when that data is not present."""
    path = SHARED.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"shared data not present: {path}")
    return path


def rng(seed: int = 0) -> np.random.Generator:
    """The tests' one random generator (PCG64), seeded."""
    return np.random.default_rng(seed)


def random_rotation(seed: int) -> np.ndarray:
    """A random proper rotation (3, 3), from the QR decomposition of a Gaussian matrix."""
    q, _ = np.linalg.qr(rng(seed).normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


# ---- analytic meshes --------------------------------------------------------------------------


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
    generator = rng(seed)
    u_count, v_count = nu + (0 if periodic_u else 1), nv + (0 if periodic_v else 1)
    u, v = np.meshgrid(np.arange(u_count) / nu, np.arange(v_count) / nv, indexing="ij")
    if jitter:
        u = u + generator.uniform(-jitter, jitter, u.shape) / nu
        v = v + generator.uniform(-jitter, jitter, v.shape) / nv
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
    flip = generator.random(len(a)) < 0.5 if random_diagonals else np.zeros(len(a), bool)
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


# ---- the command line, JSON and the report schema ---------------------------------------------


def run_cli(*args: str, **kwargs) -> subprocess.CompletedProcess:
    """``curvhist ARGS`` in a fresh interpreter (what a user's shell sees)."""
    return subprocess.run(
        [sys.executable, "-m", "curvhist.cli", *args],
        capture_output=True,
        text=True,
        timeout=300,
        **kwargs,
    )


def strict_json(path: Path) -> dict:
    """Parse refusing NaN and Infinity, which are not JSON."""

    def refuse(name):
        raise ValueError(f"non-JSON constant {name} in {path}")

    return json.loads(path.read_text(), parse_constant=refuse)


def validate_report(document: dict) -> None:
    """Check ``document`` against ``report.schema.json`` (skip without jsonschema)."""
    jsonschema = pytest.importorskip("jsonschema")
    from curvhist.report import load_schema

    jsonschema.Draft202012Validator.check_schema(load_schema())
    jsonschema.Draft202012Validator(load_schema()).validate(document)


# ---- stand-ins for the stages the report renders ------------------------------------------------
# The report takes the segmentation, primitives and quality as optional inputs; these build them
# from the ground truth of a labelled mesh (PLY face property ``segment``) and primitives from
# its ``.segments.json`` sidecar, with the keys of ``primitives.json``. Only shapes matter here.


SIDECAR_SKIP = {"id", "type", "type_code", "n_triangles", "coefficients"}


def primitives_from_sidecar(path: Path) -> list[dict]:
    segments = json.loads(Path(path).read_text())["segments"]
    primitives = []
    for k, segment in enumerate(segments):
        primitives.append(
            {
                "label": int(segment["id"]),
                "type": type_or_other(segment["type"]),
                "params": {key: v for key, v in segment.items() if key not in SIDECAR_SKIP},
                "rms": 0.001 * (1 + k % 5),
                "inlier_share": 0.9 + 0.01 * (k % 10),
                "tolerances": {"kmin": [-0.05, 0.05], "kmax": [-0.05, 0.05 + 0.01 * k]},
                "noise_sigma": float("nan") if k == 0 else 0.002,
                "quality_coefficient": 0.01 + 0.001 * (k % 7),
            }
        )
    return primitives


def attach_ground_truth(analysis: PipelineResult, sidecar: Path | None) -> PipelineResult:
    """Regions from the mesh's ``segment`` face property, primitives from ``sidecar``, and a
    quality verdict."""
    labels = analysis.mesh.face_attributes["segment"]
    analysis.segmentation = label_regions(analysis.mesh, labels, source="ground truth")
    if sidecar is not None:
        analysis.primitives = primitives_from_sidecar(sidecar)
    analysis.quality = {
        "verdict": "good",
        "bandwidth": 0.01,
        "sigma_mean": 0.014,
        "noise_sigma": 0.002,
        "mixture_sigmas": [0.012, 0.015],
    }
    return analysis


def sector_labels(vertices: np.ndarray, faces: np.ndarray, count: int) -> np.ndarray:
    """Regions cut as angular sectors around the z axis (for meshes without ground truth)."""
    centroid = vertices[faces].mean(axis=1)
    angle = np.arctan2(centroid[:, 1], centroid[:, 0])
    return np.minimum(((angle + np.pi) / (2 * np.pi) * count).astype(np.int32), count - 1)


def absmax_segmentation(result: PipelineResult, thresholds: list[float]):
    """A segmentation of the sample's ground-truth regions that says it thresholded the absmax
    curvature (not one of the report's four histograms) at ``thresholds``."""
    curv = result.curvature
    labels = result.mesh.face_attributes["segment"]

    class AbsmaxSegmentation:
        regions = label_regions(result.mesh, labels).regions
        options = {"curvature": "absmax"}
        tree = [{"id": 0, "depth": 0, "thresholds": list(thresholds)}]
        values = np.maximum(np.abs(curv.normalized("kmin")), np.abs(curv.normalized("kmax")))

    AbsmaxSegmentation.labels = labels
    return AbsmaxSegmentation()
