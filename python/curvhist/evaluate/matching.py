"""Matching predicted regions to ground-truth units: the region x unit contingency table of
shared areas and the maximum-IoU one-to-one (Hungarian) matching."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .ground_truth import GroundTruth

SLACK = 1e-12  # relative slack on ">=" thresholds, so that an exact 95 % is not lost to rounding


@dataclass
class Contingency:
    """Non-zero cells of the region x unit area table, sorted by (region, unit): built once
    from the face pairs (``np.unique`` on combined keys + ``np.bincount``)."""

    region_labels: np.ndarray  # (R,) distinct predicted labels
    region_areas: np.ndarray  # (R,)
    unit_areas: np.ndarray  # (U,)
    rows: np.ndarray  # (nnz,) region index
    cols: np.ndarray  # (nnz,) unit index
    overlap: np.ndarray  # (nnz,) shared area
    total_area: float
    unassigned_area: float


def contingency(labels: np.ndarray, gt: GroundTruth, areas: np.ndarray) -> Contingency:
    assigned = labels >= 0
    region_labels, region_of = np.unique(labels[assigned], return_inverse=True)
    region_of = region_of.reshape(-1)
    region_areas = np.bincount(region_of, areas[assigned], minlength=len(region_labels))
    units = len(gt.units)
    inside = gt.labels >= 0
    unit_areas = np.bincount(gt.labels[inside], areas[inside], minlength=units)
    both = gt.labels[assigned] >= 0
    keys = region_of[both] * max(units, 1) + gt.labels[assigned][both]
    cells, cell_of = np.unique(keys, return_inverse=True)
    overlap = np.bincount(cell_of.reshape(-1), areas[assigned][both], minlength=len(cells))
    rows, cols = np.divmod(cells, max(units, 1))
    return Contingency(
        region_labels,
        region_areas,
        unit_areas,
        rows,
        cols,
        overlap,
        float(areas.sum()),
        float(areas[~assigned].sum()),
    )


def at_least(value: np.ndarray, fraction: float, of: np.ndarray) -> np.ndarray:
    """``value >= fraction * of``, with :data:`SLACK` for rounding."""
    return value >= fraction * of * (1.0 - SLACK)


def hungarian(
    table: Contingency, iou: np.ndarray, dense_limit: int = 4_000_000
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Maximum-total-IoU one-to-one matching; returns (region index, unit index, IoU).

    Only each unit's ``U`` best regions can be in an optimal matching (the others can always
    be swapped for a free better one), so at most ``U^2`` candidate regions remain. Up to
    ``dense_limit`` candidate x unit cells, scipy's ``linear_sum_assignment`` solves the dense
    problem; above (e.g. one region per face), the sparse ``min_weight_full_bipartite_matching``
    on the non-zero cells, with a private dummy region of IoU 0 per unit so that a full
    matching of the units exists, and cost ``2 - IoU`` (never 0, which sparse storage drops).
    Both are exact.
    """
    # scipy imports here, on first use: importing it costs the command line 0.3 s.
    from scipy.optimize import linear_sum_assignment
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import min_weight_full_bipartite_matching

    empty = np.zeros(0, np.int64)
    if len(iou) == 0:
        return empty, empty, np.zeros(0)
    unit_total = len(table.unit_areas)
    order = np.lexsort((-iou, table.cols))
    sorted_cols = table.cols[order]
    starts = np.searchsorted(sorted_cols, sorted_cols, side="left")
    keep = order[np.arange(len(order)) - starts < unit_total]
    candidates, row_in = np.unique(table.rows[keep], return_inverse=True)
    row_in = row_in.reshape(-1)
    if len(candidates) * unit_total <= dense_limit:
        dense = np.zeros((len(candidates), unit_total))
        dense[row_in, table.cols[keep]] = iou[keep]
        rows, cols = linear_sum_assignment(dense, maximize=True)
        values = dense[rows, cols]
        positive = values > 0
        return candidates[rows[positive]], cols[positive].astype(np.int64), values[positive]
    dummies = np.arange(unit_total)
    cost = coo_matrix(
        (
            np.concatenate([2.0 - iou[keep], np.full(unit_total, 2.0)]),
            (
                np.concatenate([table.cols[keep], dummies]),
                np.concatenate([row_in, len(candidates) + dummies]),
            ),
        ),
        shape=(unit_total, len(candidates) + unit_total),
    ).tocsr()
    units, columns = min_weight_full_bipartite_matching(cost)
    real = columns < len(candidates)
    units, columns = units[real], columns[real]
    values = 2.0 - np.asarray(cost[units, columns]).reshape(-1)
    positive = values > 0
    return candidates[columns[positive]], units[positive].astype(np.int64), values[positive]
