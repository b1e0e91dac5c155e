"""Segmentation scores of predicted per-face labels against ground truth, one function per
metric family: the paper's one-primitive fraction, Hungarian IoU matching (precision, recall,
F1) and Hoover et al.'s instances (README "Prediction format and metrics")."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..jsonsafe import json_safe
from ..labels import as_labels
from .ground_truth import GroundTruth
from .matching import SLACK, Contingency, at_least, contingency, hungarian

#: README defaults: regions under 0.1 % of the area ignored, >= 95 % inside one unit, IoU >= 0.5
#: for a match, Hoover tolerance T = 0.8.
MIN_REGION_FRACTION = 0.001
PURITY = 0.95
IOU_THRESHOLD = 0.5
HOOVER_THRESHOLD = 0.8


@dataclass
class SegmentationScore:
    """Scores of one predicted segmentation against ground truth (README metrics).

    Attributes
    ----------
    unit : str
        The GT unit ("group", "cad_face", "segment", "label").
    gt_count : int
        GT units with positive area (the denominator of recall and mean IoU).
    gt_count_min_area : int
        GT units with at least ``min_region_fraction`` of the total area: the like-for-like
        count to compare ``region_count`` with (real CAD meshes have many tiny faces).
    region_count : int
        Predicted regions with at least ``min_region_fraction`` (0.1 %) of the total area: the
        paper's submesh count (Table 1 "R.", Table 2 "Total").
    region_count_all : int
        All predicted regions (distinct non-negative labels), tiny ones included.
    one_primitive_count, one_primitive_fraction : int, float
        Counted regions with >= ``purity`` (95 %) of their area inside one GT unit, and their
        share of ``region_count`` (the paper's metric, Table 2 "O.P." and "in %").
    mean_iou : float
        Hungarian matching (maximum total area IoU, one region per unit) of regions to units;
        IoU averaged over the GT units, unmatched units counting 0.
    true_positives : int
        Matched pairs with IoU >= ``iou_threshold`` (0.5).
    precision, recall, f1 : float
        precision = true positives among counted regions / ``region_count``;
        recall = ``true_positives`` / ``gt_count``; F1 their harmonic mean (0 when undefined).
    correct_detections, over_segmented, under_segmented, missed, noise : int
        Hoover et al. instances at tolerance T (0.8). ``over_segmented`` counts GT units split
        into >= 2 regions each >= T inside the unit, together covering >= T of it;
        ``under_segmented`` counts regions holding >= T of each of >= 2 units which make up
        >= T of the region; ``missed`` units and ``noise`` regions (counted regions only) are in
        no instance. Correct detections (>= T both ways) take precedence.
    unassigned_area_fraction : float
        Share of the total area on faces with a negative label.
    matched_regions, matched_units, matched_iou : (M,) arrays
        The Hungarian pairs with IoU > 0: region label, unit index, IoU.
    settings : dict
        The thresholds used.
    """

    unit: str
    gt_count: int
    gt_count_min_area: int
    region_count: int
    region_count_all: int
    one_primitive_count: int
    one_primitive_fraction: float
    mean_iou: float
    true_positives: int
    precision: float
    recall: float
    f1: float
    correct_detections: int
    over_segmented: int
    under_segmented: int
    missed: int
    noise: int
    unassigned_area_fraction: float
    matched_regions: np.ndarray
    matched_units: np.ndarray
    matched_iou: np.ndarray
    settings: dict

    def to_dict(self, include_matches: bool = False) -> dict:
        """Plain-Python dict (JSON-ready); the match arrays only with ``include_matches``."""
        out = {
            name: getattr(self, name)
            for name in self.__dataclass_fields__
            if not name.startswith("matched_")
        }
        if include_matches:
            out["matches"] = [
                {"region": int(r), "unit": int(u), "iou": float(i)}
                for r, u, i in zip(self.matched_regions, self.matched_units, self.matched_iou)
            ]
        return json_safe(out)


def score_segmentation(
    pred_labels,
    gt: GroundTruth,
    *,
    face_areas=None,
    min_region_fraction: float = MIN_REGION_FRACTION,
    purity: float = PURITY,
    iou_threshold: float = IOU_THRESHOLD,
    hoover_threshold: float = HOOVER_THRESHOLD,
) -> SegmentationScore:
    """Score predicted region labels against the GT units (README "Prediction format and metrics").

    Parameters
    ----------
    pred_labels : (F,) int
        One label per face in the GT mesh's face order; equal value = same region, negative =
        unassigned. Any integer values (they need not be contiguous).
    gt : GroundTruth
    face_areas : (F,) float, optional
        Areas to weight faces with; default ``gt.face_areas`` (the clean mesh's, README).
    min_region_fraction : float, default 0.001
        Regions below this share of the total area are ignored by the one-primitive fraction,
        the region count, precision and the noise count. Raising it ignores more slivers.
    purity : float, default 0.95
        Share of a region's area that must lie in one unit for it to be "one primitive" (paper
        Table 2, README). Lowering it forgives more bleeding across edges.
    iou_threshold : float, default 0.5
        IoU from which a matched pair is a true positive.
    hoover_threshold : float in (0.5, 1], default 0.8
        Hoover et al.'s overlap tolerance T; lowering it finds more over/under-segmentations.

    Raises ValueError when the label count differs from the face count, labels are not
    integers, or the ground truth has no area.
    """
    labels = as_labels(pred_labels, what="predicted labels")
    if len(labels) != gt.face_count:
        raise ValueError(
            f"{len(labels)} predicted labels for {gt.face_count} faces of "
            f"{gt.name or 'the ground-truth mesh'}"
        )
    if not 0.5 < hoover_threshold <= 1.0:
        raise ValueError(f"hoover_threshold must be in (0.5, 1], got {hoover_threshold}")
    areas = gt.face_areas if face_areas is None else np.asarray(face_areas, dtype=np.float64)
    if areas.shape != labels.shape:
        raise ValueError(f"{len(areas)} face areas for {len(labels)} faces")
    table = contingency(labels, gt, areas)
    gt_count = int(np.count_nonzero(table.unit_areas > 0))
    if table.total_area <= 0 or gt_count == 0:
        raise ValueError(f"ground truth {gt.name or '(unnamed)'} has no labelled area")
    counted = at_least(table.region_areas, min_region_fraction, table.total_area)
    matches = _matching_scores(table, counted, iou_threshold)
    return SegmentationScore(
        unit=gt.unit,
        gt_count=gt_count,
        gt_count_min_area=int(
            np.count_nonzero(at_least(table.unit_areas, min_region_fraction, table.total_area))
        ),
        region_count_all=len(table.region_labels),
        **_one_primitive_scores(table, counted, purity),
        **{k: v for k, v in matches.items() if not k.startswith("_")},
        **_hoover_scores(table, counted, hoover_threshold),
        unassigned_area_fraction=table.unassigned_area / table.total_area,
        matched_regions=table.region_labels[matches["_rows"]],
        matched_units=matches["_cols"].astype(np.int64),
        matched_iou=matches["_iou"],
        settings={
            "min_region_fraction": min_region_fraction,
            "purity": purity,
            "iou_threshold": iou_threshold,
            "hoover_threshold": hoover_threshold,
        },
    )


def _one_primitive_scores(table: Contingency, counted: np.ndarray, purity: float) -> dict:
    """The paper's metric (Table 2): counted regions with >= ``purity`` of their area in one
    unit, their number and share of the counted regions."""
    rows, overlap, region_area = table.rows, table.overlap, table.region_areas
    best = np.zeros(len(table.region_labels))
    if len(overlap):
        starts = np.flatnonzero(np.r_[True, rows[1:] != rows[:-1]])
        best[rows[starts]] = np.maximum.reduceat(overlap, starts)
    pure = counted & at_least(best, purity, region_area) & (region_area > 0)
    region_count = int(np.count_nonzero(counted))
    one_primitive = int(np.count_nonzero(pure))
    return {
        "region_count": region_count,
        "one_primitive_count": one_primitive,
        "one_primitive_fraction": _ratio(one_primitive, region_count),
    }


def _matching_scores(table: Contingency, counted: np.ndarray, iou_threshold: float) -> dict:
    """Hungarian matching on area IoU: mean IoU over the units, true positives (IoU >=
    ``iou_threshold``), precision, recall, F1; the pairs under ``_rows``, ``_cols``, ``_iou``."""
    rows, cols, overlap = table.rows, table.cols, table.overlap
    region_area, unit_area = table.region_areas, table.unit_areas
    present = unit_area > 0
    gt_count = int(np.count_nonzero(present))
    iou = overlap / np.maximum(region_area[rows] + unit_area[cols] - overlap, 1e-300)
    match_rows, match_cols, match_iou = hungarian(table, iou)
    unit_iou = np.zeros(len(unit_area))
    unit_iou[match_cols] = match_iou
    hit = match_iou >= iou_threshold * (1.0 - SLACK)
    true_positives = int(np.count_nonzero(hit))
    precision = _ratio(np.count_nonzero(hit & counted[match_rows]), np.count_nonzero(counted))
    recall = _ratio(true_positives, gt_count)
    return {
        "mean_iou": float(unit_iou[present].sum() / gt_count),
        "true_positives": true_positives,
        "precision": precision,
        "recall": recall,
        "f1": _ratio(2 * precision * recall, precision + recall),
        "_rows": match_rows,
        "_cols": match_cols,
        "_iou": match_iou,
    }


def _hoover_scores(table: Contingency, counted: np.ndarray, t: float) -> dict:
    """Hoover et al. (1996) instances at tolerance ``t``: correct detections first, then over-
    and under-segmentations, missed units and noise regions (see :class:`SegmentationScore`)."""
    rows, cols, overlap = table.rows, table.cols, table.overlap
    region_area, unit_area = table.region_areas, table.unit_areas
    region_total, unit_total = len(region_area), len(unit_area)
    present = unit_area > 0
    in_unit = at_least(overlap, t, region_area[rows])  # region >= T inside the unit
    covers = at_least(overlap, t, unit_area[cols])  # unit >= T inside the region
    correct = in_unit & covers
    correct_region = np.zeros(region_total, bool)
    correct_unit = np.zeros(unit_total, bool)
    correct_region[rows[correct]] = True
    correct_unit[cols[correct]] = True
    pieces = np.bincount(cols[in_unit], minlength=unit_total)
    piece_area = np.bincount(cols[in_unit], overlap[in_unit], minlength=unit_total)
    over = (pieces >= 2) & at_least(piece_area, t, unit_area) & ~correct_unit & present
    parts = np.bincount(rows[covers], minlength=region_total)
    part_area = np.bincount(rows[covers], overlap[covers], minlength=region_total)
    under = (parts >= 2) & at_least(part_area, t, region_area) & ~correct_region
    over_member = np.zeros(region_total, bool)
    over_member[rows[in_unit & over[cols]]] = True
    under_member = np.zeros(unit_total, bool)
    under_member[cols[covers & under[rows]]] = True
    missed = present & ~correct_unit & ~over & ~under_member
    noise = counted & ~correct_region & ~over_member & ~under
    return {
        "correct_detections": int(np.count_nonzero(correct)),
        "over_segmented": int(np.count_nonzero(over)),
        "under_segmented": int(np.count_nonzero(under)),
        "missed": int(np.count_nonzero(missed)),
        "noise": int(np.count_nonzero(noise)),
    }


def _ratio(numerator, denominator) -> float:
    return float(numerator) / float(denominator) if denominator else 0.0
