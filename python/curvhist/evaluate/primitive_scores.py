"""Scores of the primitives stage against ground truth: type accuracy and confusion,
parameter errors on the matched pairs, and the noise estimate's error (README metrics)."""

from __future__ import annotations

import math

import numpy as np

from ..geometry import sorted_distinct
from ..jsonsafe import json_safe
from ..labels import as_labels
from ..primitive_types import PRIMITIVE_TYPES
from .ground_truth import GroundTruth
from .matching import SLACK
from .parameters import parameter_errors
from .segmentation import SegmentationScore, score_segmentation


def sigma_mm(value, units: str, mean_edge: float) -> float:
    value = float(value)
    if units == "mean_edge":
        return value * mean_edge
    if units in ("mm", "mesh", "absolute"):
        return value
    raise ValueError(f"noise_sigma_units must be 'mm' or 'mean_edge', got {units!r}")


def score_noise(sigma_est: float, variant: dict, mean_edge: float, *, units: str = "mm") -> dict:
    """Error of a noise estimate against a synthetic variant (README "noise").

    ``sigma_est`` is the std of the normal displacement, in mm (``units="mm"``) or in multiples
    of the clean mesh's mean edge length (``units="mean_edge"``). Returns ``sigma_est`` and
    ``sigma`` in mm, ``abs_error`` (mm), ``rel_error`` (abs / sigma; NaN for the noise-free
    variant) and ``error_over_mean_edge`` (abs / mean edge length).
    """
    estimate = sigma_mm(sigma_est, units, mean_edge)
    sigma = float(variant["sigma"])
    error = abs(estimate - sigma)
    return {
        "variant": variant.get("file"),
        "sigma_est": estimate,
        "sigma": sigma,
        "abs_error": error,
        "rel_error": error / sigma if sigma > 0 else math.nan,
        "error_over_mean_edge": error / mean_edge if mean_edge > 0 else math.nan,
    }


def _unit_sigmas(gt: GroundTruth, variant: dict) -> np.ndarray:
    """(U,) the noise sigma (mm) on each GT unit: per CAD face for striped variants."""
    sigmas = np.full(len(gt.units), float(variant["sigma"]))
    per_face = variant.get("sigma_per_primitive")
    if per_face is None or not gt.cad_faces:
        return sigmas
    per_face = np.asarray(per_face, dtype=np.float64)
    for index, unit in enumerate(gt.units):
        ids = unit.get("face_ids", [unit.get("id")])
        if any(i is None or not 0 <= int(i) < len(per_face) for i in ids):
            continue
        weights = np.array([float(gt.cad_faces[int(i)].get("area", 1.0)) for i in ids])
        values = per_face[np.asarray(ids, dtype=np.int64)]
        sigmas[index] = math.sqrt(float(np.sum(weights * values**2) / np.sum(weights)))
    return sigmas


def _summary(values: list[float]) -> dict:
    finite = np.asarray([v for v in values if v is not None and math.isfinite(v)])
    if not len(finite):
        return {"count": 0, "mean": math.nan, "median": math.nan, "max": math.nan}
    return {
        "count": int(len(finite)),
        "mean": float(finite.mean()),
        "median": float(np.median(finite)),
        "max": float(finite.max()),
    }


def _unit_points(gt: GroundTruth, units: np.ndarray) -> dict[int, np.ndarray]:
    """Clean-mesh vertices of each of ``units`` (one argsort of the faces, no face loop)."""
    if gt.vertices is None or gt.faces is None or not len(units):
        return {}
    order = np.argsort(gt.labels, kind="stable")
    bounds = np.searchsorted(gt.labels[order], [units, units + 1])
    return {
        int(u): gt.vertices[sorted_distinct(gt.faces[order[lo:hi]])]
        for u, lo, hi in zip(units, bounds[0], bounds[1])
    }


def score_primitives(
    pred_regions: list[dict],
    pred_labels,
    gt: GroundTruth,
    *,
    score: SegmentationScore | None = None,
    noise_sigma: float | None = None,
    noise_sigma_units: str = "mm",
    variant: dict | None = None,
) -> dict:
    """Type accuracy, confusion matrix, parameter and noise errors (README metrics).

    ``pred_regions`` are the ``regions`` of ``pred.json``: dicts with ``label`` (the region's
    value in ``pred_labels``), ``type``, ``params`` (README names) and optionally
    ``noise_sigma``. Types and parameters are judged on the Hungarian pairs of
    :func:`score_segmentation` (``score``, computed if not given) with IoU >= its threshold:

    * ``type_accuracy``: share of those pairs whose predicted type equals the GT type; a region
      missing from ``pred_regions`` has type ``"none"``;
    * ``confusion``: counts, ``rows`` = GT types, ``columns`` = predicted types (+ "none");
    * ``parameter_errors``: per type, for pairs of the right type, ``count`` and per error
      (see :func:`parameter_errors`) ``mean``/``median``/``max``; ``pairs`` lists each pair
      with its errors or the ``reason`` they could not be computed;
    * ``noise`` (when ``noise_sigma`` and ``variant`` are given): :func:`score_noise`;
      ``region_noise``: |sigma_est - sigma| (mm) of the regions' own ``noise_sigma`` against the
      sigma on their matched unit (per CAD face for the striped variant).
    """
    labels = as_labels(pred_labels, what="predicted labels")
    if score is None:
        score = score_segmentation(labels, gt)
    by_label = _regions_by_label(pred_regions)
    hit = score.matched_iou >= score.settings["iou_threshold"] * (1.0 - SLACK)
    pairs_rows, pairs_units = score.matched_regions[hit], score.matched_units[hit]
    points = _unit_points(gt, pairs_units)
    columns = [*PRIMITIVE_TYPES, "none"]
    confusion = np.zeros((len(PRIMITIVE_TYPES), len(columns)), np.int64)
    errors: dict[str, dict[str, list[float]]] = {}
    pairs = []
    sigmas = _unit_sigmas(gt, variant) if variant is not None else None
    region_noise = []
    for label, unit_index, iou in zip(pairs_rows, pairs_units, score.matched_iou[hit]):
        truth = gt.units[int(unit_index)]
        region = by_label.get(int(label), {})
        kind = str(region.get("type", "none")).lower()
        kind = kind if kind in columns else "other"
        confusion[PRIMITIVE_TYPES.index(truth["type"]), columns.index(kind)] += 1
        pair = {"region": int(label), "unit": truth["id"], "iou": float(iou)}
        pair.update(gt_type=truth["type"], type=kind)
        if kind == truth["type"]:
            pair.update(_pair_errors(kind, region, truth, points.get(int(unit_index))))
            for name, value in pair.get("errors", {}).items():
                errors.setdefault(kind, {}).setdefault(name, []).append(value)
        if sigmas is not None and region.get("noise_sigma") is not None:
            units = region.get("noise_sigma_units", noise_sigma_units)
            estimate = sigma_mm(region["noise_sigma"], units, gt.mean_edge_length)
            region_noise.append(abs(estimate - sigmas[int(unit_index)]))
        pairs.append(pair)
    correct = sum(pair["type"] == pair["gt_type"] for pair in pairs)
    result = {
        "matched_pairs": len(pairs),
        "typed_regions": len(by_label),
        "type_accuracy": correct / len(pairs) if pairs else math.nan,
        "confusion": {
            "rows": list(PRIMITIVE_TYPES),
            "columns": columns,
            "matrix": confusion.tolist(),
        },
        "parameter_errors": _error_summaries(errors),
        "pairs": pairs,
    }
    if noise_sigma is not None and variant is not None:
        result["noise"] = score_noise(
            noise_sigma, variant, gt.mean_edge_length, units=noise_sigma_units
        )
    if region_noise:
        result["region_noise"] = {"abs_error": _summary(region_noise)}
    return json_safe(result)


def _regions_by_label(pred_regions: list[dict]) -> dict[int, dict]:
    """The ``pred.json`` regions by label; each must have one, and no label twice."""
    by_label: dict[int, dict] = {}
    for region in pred_regions:
        if "label" not in region:
            raise ValueError("a pred.json region has no 'label'")
        label = int(region["label"])
        if label in by_label:
            raise ValueError(f"pred.json lists region label {label} twice")
        by_label[label] = region
    return by_label


def _pair_errors(kind: str, region: dict, truth: dict, points) -> dict:
    """``{"errors": ...}`` of a pair of the right type, or ``{"reason": ...}`` why not."""
    try:
        found = parameter_errors(kind, dict(region.get("params", {})), truth["params"], points)
    except (KeyError, TypeError, ValueError) as error:
        return {"reason": f"parameters not comparable: {error}"}
    return {"errors": found}


def _error_summaries(errors: dict[str, dict[str, list[float]]]) -> dict:
    """Per type: the pair ``count`` and per error name its mean, median and max."""
    return {
        kind: {
            "count": len(next(iter(values.values()))),
            **{name: _summary(v) for name, v in values.items()},
        }
        for kind, values in errors.items()
    }
