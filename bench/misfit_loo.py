"""Leave-one-part-out choice of ``max_misfit_ratio`` (the free-form rule of
``primitives/acceptance.rs``) from the regions ``bench/misfit_collect.py`` wrote.

A region is re-decided offline for every candidate ratio L: its type before the rule
(the fitted type when only the rule rejected it), unless a plane, becomes ``other`` when
its residual correlation is above 1/2 and ``misfit_ratio`` (trimmed residual variance over
the mesh's vertex noise variance) is above L. For each part left out, the L with the best
type accuracy on the other parts (ties: the strictest) is applied to it. Prints JSON (per L
and noise level, and the leave-one-part-out result) and a markdown table on stderr; real
meshes (``variant`` "real") are counted apart.

Run: ``.venv/bin/python bench/misfit_loo.py bench/results/misfit_regions.json``
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

VARIANTS = ("noise0.0", "noise0.05", "noise0.15", "noise0.3", "noise0.15s")
CANDIDATES = (0.25, 0.5, 1, 1.5, 2, 3, 4, 6, 8, 12, 16, math.inf)
STRUCTURED_CORRELATION = 0.5
MIN_INLIER_SHARE = 0.8  # the core's default: a fit rejected by the rule alone passed it
FREE_FORM_SCANS = ("scan/bunny.ply", "scan/fertility.ply")


def type_before_rule(region: dict) -> str:
    """The region's type without the misfit rule."""
    if region["type"] == "other" and region["fitted_type"] != "other":
        share = region["inlier_share"]
        if share is not None and share == share and share >= MIN_INLIER_SHARE:
            return region["fitted_type"]
    return region["type"]


def decide(region: dict, limit: float) -> str:
    kind = type_before_rule(region)
    ratio = region["misfit_ratio"]
    if kind in ("other", "plane") or ratio is None or ratio != ratio:
        return kind
    structured = region["residual_correlation"] > STRUCTURED_CORRELATION
    return "other" if structured and ratio > limit else kind


def accuracy(rows: list[dict], limit: float) -> tuple[int, int]:
    pairs = [(decide(r, limit), r["gt_type"]) for row in rows for r in row["regions"]]
    scored = [(k, t) for k, t in pairs if t is not None]
    return sum(k == t for k, t in scored), len(scored)


def share(rows: list[dict], limit: float) -> float:
    right, total = accuracy(rows, limit)
    return right / total if total else math.nan


def per_variant(rows: list[dict], limit: float) -> dict:
    return {v: share([r for r in rows if r["variant"] == v], limit) for v in VARIANTS}


def real_counts(rows: list[dict], limit: float) -> dict:
    scans = [r for r in rows if r["part"] in FREE_FORM_SCANS]
    # CAD meshes; the screwdriver's handle is a free form (MANIFEST), counted apart.
    cad = [
        r
        for r in rows
        if r["part"].startswith(("cad/", "labelled_mesh/")) and "screwdriver" not in r["part"]
    ]
    return {
        "free_form_scans_other": sum(
            decide(x, limit) == "other" for r in scans for x in r["regions"]
        ),
        "free_form_scans_regions": sum(len(r["regions"]) for r in scans),
        "cad_turned_other": sum(
            decide(x, limit) == "other" and type_before_rule(x) != "other"
            for r in cad
            for x in r["regions"]
        ),
    }


def leave_one_part_out(rows: list[dict]) -> tuple[dict, dict]:
    """Per part the chosen limit, and the pooled accuracy per variant of the parts left out."""
    parts = sorted({r["part"] for r in rows})
    chosen, right, total = {}, dict.fromkeys(VARIANTS, 0), dict.fromkeys(VARIANTS, 0)
    for part in parts:
        train = [r for r in rows if r["part"] != part]
        best = max(CANDIDATES, key=lambda c: (accuracy(train, c)[0], -CANDIDATES.index(c)))
        chosen[part] = best
        for v in VARIANTS:
            a, n = accuracy([r for r in rows if r["part"] == part and r["variant"] == v], best)
            right[v] += a
            total[v] += n
    return chosen, {v: right[v] / total[v] if total[v] else math.nan for v in VARIANTS}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("regions", type=Path)
    args = parser.parse_args()
    rows = json.loads(args.regions.read_text())
    synthetic = [r for r in rows if r["variant"] != "real"]
    real = [r for r in rows if r["variant"] == "real"]
    table = [
        {"limit": c, "accuracy": per_variant(synthetic, c), **real_counts(real, c)}
        for c in CANDIDATES
    ]
    chosen, loo = leave_one_part_out(synthetic)
    print(json.dumps({"candidates": table, "chosen": chosen, "leave_one_part_out": loo}))
    print(
        "| ratio | " + " | ".join(VARIANTS) + " | scans other | CAD turned other |", file=sys.stderr
    )
    print("|---" * (len(VARIANTS) + 3) + "|", file=sys.stderr)
    for row in table:
        cells = " | ".join(f"{row['accuracy'][v]:.3f}" for v in VARIANTS)
        scans = f"{row['free_form_scans_other']} / {row['free_form_scans_regions']}"
        print(
            f"| {row['limit']:g} | {cells} | {scans} | {row['cad_turned_other']} |", file=sys.stderr
        )
    cells = " | ".join(f"{loo[v]:.3f}" for v in VARIANTS)
    print(f"| leave-one-part-out | {cells} | | |", file=sys.stderr)
    print(f"chosen: {chosen}", file=sys.stderr)


if __name__ == "__main__":
    main()
