"""Primitive detection, fitting and noise on the synthetic set with oracle (ground-truth) labels.

For every part and noise variant: type accuracy on matched regions (final type and the
curvature-only type of the paper's rule), median radius relative error, axis angle errors,
noise estimate against the injected sigma, and the Table 3 count (fits accepted) with fixed
("mesh analysis") and adaptive (curvature analysis) tolerances. Also the type accuracy per
curvature scale (rings 1-4). Prints JSON; ``--markdown`` also writes a table.

    .venv/bin/python bench/primitives_synthetic.py --out bench/results/primitives_synthetic.json \
        --markdown bench/results/primitives_synthetic.md
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

import curvhist
from _common import add_json_out, emit, machine_info, shared_data
from curvhist.evaluate import load_ground_truth, score_primitives
from curvhist.primitives import primitives

DATA = shared_data("synthetic")
PARTS = ("bracket", "flange", "pocket_block", "stepped_shaft")
VARIANTS = ("noise0.0", "noise0.05", "noise0.15", "noise0.3", "noise0.15s")
RADIUS_KEYS = ("radius_rel_error", "major_radius_rel_error", "minor_radius_rel_error")


def _median(values):
    values = [v for v in values if v is not None and math.isfinite(v)]
    return float(np.median(values)) if values else None


def _max(values):
    values = [v for v in values if v is not None and math.isfinite(v)]
    return float(np.max(values)) if values else None


def run_one(part: str, variant: str, rings: int, mode: str, curv=None):
    path = DATA / f"{part}.{variant}.ply"
    gt = load_ground_truth(path)
    mesh = curvhist.load(path)
    if curv is None:
        curv = curvhist.curvature(mesh, rings=rings)
    start = time.perf_counter()
    found = primitives(mesh, gt.labels, curv=curv, mode=mode)
    seconds = time.perf_counter() - start
    regions = [p.to_dict() for p in found]
    score = score_primitives(
        regions, found.labels, gt, noise_sigma=found.noise_sigma, variant=gt.variant
    )
    by_label = {p.label: p for p in found}
    curvature_correct = sum(
        by_label[pair["region"]].curvature_type == pair["gt_type"] for pair in score["pairs"]
    )
    radius, axis = [], []
    for pair in score["pairs"]:
        errors = pair.get("errors", {})
        radius += [errors[k] for k in RADIUS_KEYS if k in errors]
        if "axis_angle_deg" in errors:
            axis.append(errors["axis_angle_deg"])
        if "normal_angle_deg" in errors:
            axis.append(errors["normal_angle_deg"])
    noise = score.get("noise", {})
    return {
        "part": part,
        "variant": variant,
        "rings": rings,
        "mode": mode,
        "regions": len(found),
        "matched": score["matched_pairs"],
        "type_accuracy": score["type_accuracy"],
        "curvature_type_accuracy": curvature_correct / max(score["matched_pairs"], 1),
        "extracted": found.extracted,
        "median_radius_rel_error": _median(radius),
        "max_radius_rel_error": _max(radius),
        "median_axis_error_deg": _median(axis),
        "max_axis_error_deg": _max(axis),
        "noise_sigma_est": noise.get("sigma_est"),
        "noise_sigma_true": noise.get("sigma"),
        "noise_rel_error": noise.get("rel_error"),
        "wrong": [
            {"unit": p["unit"], "gt": p["gt_type"], "found": p["type"]}
            for p in score["pairs"]
            if p["type"] != p["gt_type"]
        ],
        "seconds": seconds,
    }, curv


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_json_out(parser, "--json-out", "--out")
    parser.add_argument("--markdown", help="write a markdown table here")
    parser.add_argument("--rings", type=int, default=3, help="rings of the main runs")
    parser.add_argument("--scan-rings", default="1,2,3,4", help="rings of the type-accuracy scan")
    args = parser.parse_args()
    rows, scan = [], []
    scan_rings = [int(r) for r in args.scan_rings.split(",") if r]
    for part in PARTS:
        for variant in VARIANTS:
            curv = None
            for mode in ("adaptive", "fixed"):
                row, curv = run_one(part, variant, args.rings, mode, curv)
                rows.append(row)
            for rings in scan_rings:
                if rings == args.rings:
                    continue
                row, _ = run_one(part, variant, rings, "adaptive")
                scan.append(row)
    adaptive = [r for r in rows if r["mode"] == "adaptive"]
    summary = {}
    for variant in VARIANTS:
        chosen = [r for r in adaptive if r["variant"] == variant]
        fixed = [r for r in rows if r["mode"] == "fixed" and r["variant"] == variant]
        matched = sum(r["matched"] for r in chosen)
        summary[variant] = {
            "type_accuracy": sum(r["type_accuracy"] * r["matched"] for r in chosen) / matched,
            "curvature_type_accuracy": sum(
                r["curvature_type_accuracy"] * r["matched"] for r in chosen
            )
            / matched,
            "median_radius_rel_error": _median([r["median_radius_rel_error"] for r in chosen]),
            "worst_part_median_radius_rel_error": _max(
                [r["median_radius_rel_error"] for r in chosen]
            ),
            "median_axis_error_deg": _median([r["median_axis_error_deg"] for r in chosen]),
            "max_axis_error_deg": _max([r["max_axis_error_deg"] for r in chosen]),
            "max_noise_rel_error": _max([r["noise_rel_error"] for r in chosen]),
            "extracted_adaptive": sum(r["extracted"] for r in chosen),
            "extracted_fixed": sum(r["extracted"] for r in fixed),
            "regions": sum(r["regions"] for r in chosen),
        }
        for rings in scan_rings:
            pool = [r for r in (scan + adaptive) if r["variant"] == variant and r["rings"] == rings]
            if pool:
                m = sum(r["matched"] for r in pool)
                summary[variant][f"type_accuracy_rings{rings}"] = (
                    sum(r["type_accuracy"] * r["matched"] for r in pool) / m
                )
                summary[variant][f"curvature_type_accuracy_rings{rings}"] = (
                    sum(r["curvature_type_accuracy"] * r["matched"] for r in pool) / m
                )
    result = {
        "benchmark": "primitives_synthetic",
        "data": str(DATA),
        "labels": "oracle (ground-truth groups)",
        "machine": machine_info(),
        "rings": args.rings,
        "summary": summary,
        "runs": rows,
        "rings_scan": scan,
    }
    emit(result, args.json_out)
    if args.markdown:
        Path(args.markdown).write_text(markdown(result) + "\n")


def _fmt(value, pattern="{:.3f}"):
    return "-" if value is None else pattern.format(value)


def markdown(result: dict) -> str:
    lines = [
        f"Oracle labels, curvature rings {result['rings']}, all four parts pooled.",
        "",
        "| variant | type acc. | curvature-only type acc. | median radius rel. err. "
        "(worst part) | median / max axis err. (deg) | max noise rel. err. "
        "| extracted fixed / adaptive (of regions) |",
        "|---|---|---|---|---|---|---|",
    ]
    for variant, s in result["summary"].items():
        lines.append(
            f"| {variant} | {s['type_accuracy']:.3f} | {s['curvature_type_accuracy']:.3f} | "
            f"{_fmt(s['median_radius_rel_error'], '{:.5f}')} "
            f"({_fmt(s['worst_part_median_radius_rel_error'], '{:.5f}')}) | "
            f"{_fmt(s['median_axis_error_deg'], '{:.3f}')} / "
            f"{_fmt(s['max_axis_error_deg'], '{:.2f}')} | "
            f"{_fmt(s['max_noise_rel_error'])} | "
            f"{s['extracted_fixed']} / {s['extracted_adaptive']} ({s['regions']}) |"
        )
    rings = sorted(
        {
            int(k[len("type_accuracy_rings") :])
            for s in result["summary"].values()
            for k in s
            if k.startswith("type_accuracy_rings")
        }
    )
    if rings:
        lines += [
            "",
            "Type accuracy by curvature scale (final type / curvature-only type):",
            "",
            "| variant | " + " | ".join(f"rings {r}" for r in rings) + " |",
            "|---|" + "---|" * len(rings),
        ]
        for variant, s in result["summary"].items():
            cells = [
                f"{s.get(f'type_accuracy_rings{r}', float('nan')):.3f} / "
                f"{s.get(f'curvature_type_accuracy_rings{r}', float('nan')):.3f}"
                for r in rings
            ]
            lines.append(f"| {variant} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "Per part (adaptive):",
        "",
        "| part | variant | type acc. | median radius err. "
        "| max axis err. (deg) | noise est. / true (mm) | wrong |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in result["runs"]:
        if r["mode"] != "adaptive":
            continue
        wrong = ", ".join(f"{w['gt']}->{w['found']}" for w in r["wrong"]) or "-"
        lines.append(
            f"| {r['part']} | {r['variant']} | {r['type_accuracy']:.3f} | "
            f"{_fmt(r['median_radius_rel_error'], '{:.5f}')} | "
            f"{_fmt(r['max_axis_error_deg'], '{:.2f}')} | "
            f"{_fmt(r['noise_sigma_est'], '{:.4f}')} / {_fmt(r['noise_sigma_true'], '{:.4f}')} | "
            f"{wrong} |"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    main()
