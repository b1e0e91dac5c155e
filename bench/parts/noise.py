"""Scan-noise variants of a clean mesh, as in ``shared/data/synthetic/README.md``.

Every vertex moves along its area-weighted vertex normal: Gaussian with sigma = s x mean edge
length, or "striped" structured-light-like noise (banded per-vertex std plus a coherent ripple
along a fringe direction) with the same RMS. Seeded generators make every variant
reproducible bit for bit.
"""

from __future__ import annotations

import numpy as np

GAUSSIAN_LEVELS = (0.0, 0.05, 0.15, 0.3)
STRIPED_LEVEL = 0.15
#: Fringe period of the striped variant, in mean edge lengths (as in the shared set).
STRIPE_PERIOD_EDGES = 12.0
STRIPED_MODEL = (
    "d_i = N(0, sig_i^2) + 0.5*sigma*sin(2*pi*x/period+0.7), sig_i ~ 0.25+1.5*sin^2(pi*x/period)"
    " rescaled so RMS(total)=sigma, x = p . stripe_direction"
)


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit vertex normals, each the area-weighted mean of its faces' normals."""
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    weighted = np.cross(b - a, c - a)  # length = twice the face area
    normals = np.zeros_like(vertices)
    for i in range(3):
        np.add.at(normals, faces[:, i], weighted)
    return normals / np.linalg.norm(normals, axis=1)[:, None]


def gaussian(vertices, normals, sigma: float, seed) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return vertices + rng.normal(0.0, 1.0, len(vertices))[:, None] * sigma * normals


def striped(vertices, normals, sigma: float, mean_edge: float, seed) -> tuple[np.ndarray, dict]:
    """Striped variant and its description (direction, period, per-vertex std)."""
    rng = np.random.default_rng(seed)
    direction = rng.normal(size=3)
    direction /= np.linalg.norm(direction)
    period = STRIPE_PERIOD_EDGES * mean_edge
    x = vertices @ direction
    ripple = 0.5 * sigma * np.sin(2 * np.pi * x / period + 0.7)
    band = 0.25 + 1.5 * np.sin(np.pi * x / period) ** 2
    # Scale the random part so the RMS over vertices of the total std is sigma.
    scale = np.sqrt(max(sigma**2 - np.mean(ripple**2), 0.0) / np.mean(band**2))
    random_std = scale * band
    displacement = rng.normal(size=len(vertices)) * random_std + ripple
    info = {
        "stripe_direction": direction.tolist(),
        "stripe_period": float(period),
        "vertex_std": np.sqrt(random_std**2 + ripple**2),
    }
    return vertices + displacement[:, None] * normals, info


def variants(vertices, faces, mean_edge: float, part_seed: int):
    """Yield (name, noisy vertices, variant json entry without per-primitive sigma, vertex std)."""
    normals = vertex_normals(vertices, faces)
    for k, s in enumerate(GAUSSIAN_LEVELS):
        sigma = s * mean_edge
        seed = [part_seed, k]
        moved = vertices.copy() if s == 0 else gaussian(vertices, normals, sigma, seed)
        entry = {"kind": "gaussian_normal", "s": s, "sigma": sigma, "sigma_over_mean_edge": s}
        yield f"noise{s}", moved, {**entry, "seed": seed}, None
    sigma = STRIPED_LEVEL * mean_edge
    seed = [part_seed, 99]
    moved, info = striped(vertices, normals, sigma, mean_edge, seed)
    entry = {
        "kind": "striped_normal",
        "s": STRIPED_LEVEL,
        "sigma": sigma,
        "sigma_over_mean_edge": STRIPED_LEVEL,
        "sigma_definition": "RMS over vertices of the normal displacement std "
        "(random part + coherent ripple)",
        "stripe_direction": info["stripe_direction"],
        "stripe_period": info["stripe_period"],
        "model": STRIPED_MODEL,
        "seed": seed,
    }
    yield f"noise{STRIPED_LEVEL}s", moved, entry, info["vertex_std"]
