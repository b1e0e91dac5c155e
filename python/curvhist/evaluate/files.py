"""Scoring files: ``labels.npy`` (and ``pred.json``) against a ground-truth part."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from ..errors import MeshError
from .ground_truth import load_ground_truth, read_json, read_npy_labels
from .primitive_scores import score_primitives, sigma_mm
from .segmentation import score_segmentation


def evaluate_files(
    labels_npy: str | os.PathLike,
    gt_prefix: str | os.PathLike,
    pred_json: str | os.PathLike | None = None,
    variant: str | None = None,
    *,
    unit: str = "group",
) -> dict:
    """Score ``labels.npy`` (and ``pred.json``) against ground truth ``gt_prefix``.

    ``gt_prefix`` is anything :func:`load_ground_truth` accepts; ``variant`` names the noise
    variant the prediction was made on (``noise0.15``, ``0.15s``, a file name), default the one
    named by ``gt_prefix``. Returns a JSON-ready dict with ``ground_truth``, ``segmentation``
    (:meth:`SegmentationScore.to_dict`), and, with ``pred_json``, ``primitives``
    (:func:`score_primitives`) and ``noise``. Raises :class:`curvhist.MeshError` (a
    ValueError) for files that cannot be scored, e.g. a label count that differs from the face
    count.
    """
    gt = load_ground_truth(gt_prefix, unit=unit)
    labels = read_npy_labels(Path(labels_npy), "predicted labels")
    if len(labels) != gt.face_count:
        raise MeshError(
            f"{Path(labels_npy).name} has {len(labels)} labels but the ground-truth mesh "
            f"{gt.name} has {gt.face_count} faces"
        )
    chosen = gt.find_variant(variant)
    score = score_segmentation(labels, gt)
    result: dict[str, Any] = {
        "ground_truth": {
            "name": gt.name,
            "source": gt.source,
            "unit": gt.unit,
            "units": gt.unit_count,
            "faces": gt.face_count,
            "variant": None if chosen is None else chosen.get("file"),
        },
        "prediction": {"labels": str(labels_npy), "pred_json": None},
        "segmentation": score.to_dict(),
    }
    if pred_json is None:
        return result
    pred = read_json(Path(pred_json))
    if not isinstance(pred, dict):
        raise MeshError(f"{Path(pred_json).name}: expected a JSON object with 'regions'")
    result["prediction"]["pred_json"] = str(pred_json)
    regions = pred.get("regions", [])
    if not isinstance(regions, list) or not all(isinstance(r, dict) for r in regions):
        raise MeshError(f"{Path(pred_json).name}: 'regions' must be a list of objects")
    units = pred.get("noise_sigma_units", "mm")
    primitives = score_primitives(
        regions,
        labels,
        gt,
        score=score,
        noise_sigma=pred.get("noise_sigma"),
        noise_sigma_units=units,
        variant=chosen,
    )
    noise = primitives.pop("noise", None)
    if noise is None and pred.get("noise_sigma") is not None:
        sigma = sigma_mm(pred["noise_sigma"], units, gt.mean_edge_length)
        noise = {"sigma_est": sigma, "reason": "no ground-truth noise variant: pass --variant"}
    result["primitives"] = primitives
    result["noise"] = noise
    return result
