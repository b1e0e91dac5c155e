"""The whole pipeline on the synthetic set, scored end to end against ground truth.

For every part and noise variant of ``../shared/data/synthetic``: ``curvhist.segment``, then
``curvhist.primitives`` on its regions (not on ground-truth labels), scored with
``curvhist.evaluate``: segmentation (regions vs primitives, one-primitive share, F1, mean IoU),
type accuracy on matched regions (IoU >= 0.5), median radius relative error (cylinders,
spheres, cones, tori), median and maximum axis angle error, and the noise estimate against the
injected sigma. Prints JSON; a markdown table goes to stderr.

    .venv/bin/python bench/pipeline_synthetic.py --json-out bench/results/pipeline_synthetic.json
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

import curvhist
from _common import add_json_out, emit, machine_info, shared_data
from curvhist.evaluate import load_ground_truth, score_primitives, score_segmentation

DATA = shared_data("synthetic")
PARTS = ("bracket", "flange", "pocket_block", "stepped_shaft")
VARIANTS = ("noise0.0", "noise0.05", "noise0.15", "noise0.3", "noise0.15s")
RADIUS_KEYS = ("radius_rel_error", "major_radius_rel_error", "minor_radius_rel_error")
AXIS_KEYS = ("axis_angle_deg",)


def run_one(part: str, variant: str, data: Path = DATA) -> dict:
    path = data / f"{part}.{variant}.ply"
    gt = load_ground_truth(path)
    mesh = curvhist.load(path)
    start = time.perf_counter()
    segmentation = curvhist.segment(mesh)
    found = curvhist.primitives(mesh, segmentation)
    seconds = time.perf_counter() - start
    seg_score = score_segmentation(segmentation.labels, gt)
    prim_score = score_primitives(
        [p.to_dict() for p in found],
        found.labels,
        gt,
        score=seg_score,
        noise_sigma=found.noise_sigma,
        variant=gt.variant,
    )
    pairs = prim_score["pairs"]
    radius = [
        e[k]
        for p in pairs
        for k, e in [(k, p.get("errors", {})) for k in RADIUS_KEYS]
        if p["type"] == p["gt_type"] and k in e
    ]
    axis = [
        p["errors"][k]
        for p in pairs
        for k in AXIS_KEYS
        if p["type"] == p["gt_type"] and k in p.get("errors", {})
    ]
    noise = prim_score["noise"] or {}
    return {
        "part": part,
        "variant": variant,
        "regions": seg_score.region_count,
        "primitives": seg_score.gt_count,
        "one_primitive": seg_score.one_primitive_fraction,
        "f1": seg_score.f1,
        "mean_iou": seg_score.mean_iou,
        "matched": len(pairs),
        "type_accuracy": prim_score["type_accuracy"],
        "radius_errors": radius,
        "axis_errors_deg": axis,
        "noise_rel_error": noise.get("rel_error"),
        "sigma": noise.get("sigma"),
        "sigma_est": noise.get("sigma_est"),
        "seconds": seconds,
    }


def _median(values):
    values = [v for v in values if v is not None and math.isfinite(v)]
    return float(np.median(values)) if values else None


def summarize(rows: list[dict]) -> list[dict]:
    summary = []
    for variant in VARIANTS:
        group = [r for r in rows if r["variant"] == variant]
        matched = sum(r["matched"] for r in group)
        correct = sum(
            round(r["type_accuracy"] * r["matched"])
            for r in group
            if r["type_accuracy"] is not None
        )
        radius = [e for r in group for e in r["radius_errors"]]
        axis = [e for r in group for e in r["axis_errors_deg"]]
        noise = [abs(r["noise_rel_error"]) for r in group if r["noise_rel_error"] is not None]
        summary.append(
            {
                "variant": variant,
                "one_primitive": float(np.mean([r["one_primitive"] for r in group])),
                "f1": float(np.mean([r["f1"] for r in group])),
                "type_accuracy": correct / matched if matched else None,
                "matched": matched,
                "median_radius_rel_error": _median(radius),
                "median_axis_deg": _median(axis),
                "max_axis_deg": max(axis) if axis else None,
                "max_noise_rel_error": max(noise) if noise else None,
                "seconds": float(np.mean([r["seconds"] for r in group])),
            }
        )
    return summary


def markdown(rows: list[dict], summary: list[dict]) -> str:
    def fmt(value, spec):
        return "-" if value is None else format(value, spec)

    lines = [
        "| part | noise | regions / primitives | one-prim | F1 | type acc | median radius err "
        "| median / max axis (deg) | noise err | time (s) |",
        "|---" * 10 + "|",
    ]
    for r in rows:
        lines.append(
            f"| {r['part']} | {r['variant'][5:]} | {r['regions']} / {r['primitives']} | "
            f"{r['one_primitive']:.3f} | {r['f1']:.3f} | {fmt(r['type_accuracy'], '.3f')} | "
            f"{fmt(_median(r['radius_errors']), '.2%')} | "
            f"{fmt(_median(r['axis_errors_deg']), '.2f')} / "
            f"{fmt(max(r['axis_errors_deg']) if r['axis_errors_deg'] else None, '.2f')} | "
            f"{fmt(r['noise_rel_error'], '+.1%')} | {r['seconds']:.2f} |"
        )
    for s in summary:
        lines.append(
            f"| **all** | {s['variant'][5:]} | | {s['one_primitive']:.3f} | {s['f1']:.3f} | "
            f"{fmt(s['type_accuracy'], '.3f')} ({s['matched']}) | "
            f"{fmt(s['median_radius_rel_error'], '.2%')} | {fmt(s['median_axis_deg'], '.2f')} / "
            f"{fmt(s['max_axis_deg'], '.2f')} | max {fmt(s['max_noise_rel_error'], '.1%')} | "
            f"{s['seconds']:.2f} |"
        )
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--data",
        type=Path,
        default=DATA,
        help="folder in the synthetic format (default: the shared set's 4 parts; another folder: "
        "every part with a .gt.json, e.g. the generated parts of bench/parts)",
    )
    add_json_out(parser)
    args = parser.parse_args(argv)
    data = args.data
    if not data.is_dir():
        print(f"synthetic data not found at {data} (set CURVHIST_SYNTHETIC)", file=sys.stderr)
        return 2
    parts = (
        PARTS
        if data == DATA
        else sorted(p.name[: -len(".gt.json")] for p in data.glob("*.gt.json"))
    )
    rows = [run_one(part, variant, data) for part in parts for variant in VARIANTS]
    summary = summarize(rows)
    document = {
        "benchmark": "pipeline_synthetic",
        "data": str(data),
        "machine": machine_info(),
        "rows": rows,
        "summary": summary,
    }
    emit(document, args.json_out, indent=1)
    print(markdown(rows, summary), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
