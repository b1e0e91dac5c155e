"""Stand-ins for the segmentation, primitives and quality stages, built from ground truth.

The report takes those stages' results as optional inputs; until the real stages land, the
report tests feed it the ground-truth labels of a labelled mesh (PLY face property
``segment``) and primitives read from the mesh's ``.segments.json`` sidecar, with the keys of
``primitives.json``. Only the shapes matter here, not the values.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from curvhist.pipeline import Analysis, label_regions

TYPES = {"plane", "cylinder", "cone", "sphere", "torus"}
SKIP = {"id", "type", "type_code", "n_triangles", "coefficients"}


def primitives_from_sidecar(path: Path) -> list[dict]:
    segments = json.loads(Path(path).read_text())["segments"]
    primitives = []
    for k, segment in enumerate(segments):
        kind = segment["type"].lower()
        primitives.append(
            {
                "label": int(segment["id"]),
                "type": kind if kind in TYPES else "other",
                "params": {key: v for key, v in segment.items() if key not in SKIP},
                "rms": 0.001 * (1 + k % 5),
                "inlier_share": 0.9 + 0.01 * (k % 10),
                "tolerances": {"kmin": [-0.05, 0.05], "kmax": [-0.05, 0.05 + 0.01 * k]},
                "noise_sigma": float("nan") if k == 0 else 0.002,
                "quality_coefficient": 0.01 + 0.001 * (k % 7),
            }
        )
    return primitives


def attach_ground_truth(analysis: Analysis, sidecar: Path | None) -> Analysis:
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
