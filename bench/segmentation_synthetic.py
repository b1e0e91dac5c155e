"""Segmentation of every part and noise variant of the synthetic set, scored against ground truth.

Prints one JSON object (per mesh: region count, GT primitive count, one-primitive share, F1,
mean IoU, over/under-segmentation, rings chosen, time) and then a markdown table.

Run: ``.venv/bin/python bench/segmentation_synthetic.py [--data DIR] [--set key=value ...]``
(``--set`` passes options to :func:`curvhist.segment`, e.g. ``--set curvature=mean``).
"""

from __future__ import annotations

import argparse
import json
import time
import warnings
from pathlib import Path

import numpy as np

import curvhist
from _common import machine_info, shared_data
from curvhist.evaluate import load_ground_truth, score_segmentation
from curvhist.segment import segment

#: ../shared/data/synthetic beside the repository (or beside its worktree folder).
DATA = shared_data("synthetic")
PARTS = ("bracket", "flange", "pocket_block", "stepped_shaft")
VARIANTS = ("noise0.0", "noise0.05", "noise0.15", "noise0.3", "noise0.15s")


def _parse_value(text: str):
    for convert in (int, float):
        try:
            return convert(text)
        except ValueError:
            pass
    return {"true": True, "false": False, "none": None}.get(text.lower(), text)


def run(data: Path, options: dict, parts=PARTS, variants=VARIANTS) -> dict:
    rows = []
    for part in parts:
        truth = load_ground_truth(data / f"{part}.gt.json")
        for variant in variants:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                mesh = curvhist.load(data / f"{part}.{variant}.ply")
            if mesh.face_origin is not None or mesh.face_count != truth.face_count:
                raise SystemExit(f"{part}.{variant}: repair changed the faces; labels misalign")
            start = time.perf_counter()
            seg = segment(mesh, **options)
            seconds = time.perf_counter() - start
            score = score_segmentation(seg.labels, truth)
            rows.append(
                {
                    "part": part,
                    "variant": variant,
                    "faces": mesh.face_count,
                    "regions": score.region_count,
                    "regions_all": score.region_count_all,
                    "primitives": score.gt_count,
                    "one_primitive": score.one_primitive_fraction,
                    "f1": score.f1,
                    "mean_iou": score.mean_iou,
                    "precision": score.precision,
                    "recall": score.recall,
                    "over": score.over_segmented,
                    "under": score.under_segmented,
                    "rings": seg.rings,
                    "noise_one_ring_h": seg.noise_one_ring,
                    "depth": max(node["depth"] for node in seg.tree),
                    "seconds": seconds,
                }
            )
    means = {}
    for variant in variants:
        chosen = [r for r in rows if r["variant"] == variant]
        means[variant] = {
            key: float(np.mean([r[key] for r in chosen]))
            for key in ("one_primitive", "f1", "mean_iou", "seconds")
        }
    return {
        "machine": machine_info(),
        "options": options,
        "rows": rows,
        "means": means,
    }


def markdown(result: dict) -> str:
    lines = [
        "| part | noise | regions / primitives | one-primitive | F1 | mean IoU | over | under "
        "| rings | time (s) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in result["rows"]:
        lines.append(
            f"| {r['part']} | {r['variant'][5:]} | {r['regions']} / {r['primitives']} "
            f"| {r['one_primitive']:.3f} | {r['f1']:.3f} | {r['mean_iou']:.3f} | {r['over']} "
            f"| {r['under']} | {r['rings']} | {r['seconds']:.2f} |"
        )
    for variant, m in result["means"].items():
        lines.append(
            f"| **mean** | {variant[5:]} | | **{m['one_primitive']:.3f}** | **{m['f1']:.3f}** "
            f"| {m['mean_iou']:.3f} | | | | {m['seconds']:.2f} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=DATA)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--parts", nargs="*", default=list(PARTS))
    parser.add_argument("--variants", nargs="*", default=list(VARIANTS))
    parser.add_argument("--table-only", action="store_true")
    args = parser.parse_args()
    options = {}
    for item in args.set:
        key, _, value = item.partition("=")
        options[key] = _parse_value(value)
    result = run(args.data, options, args.parts, args.variants)
    if not args.table_only:
        print(json.dumps(result, indent=1))
    print(markdown(result))


if __name__ == "__main__":
    main()
