"""Collect, for every part and noise variant, the regions the pipeline types and their
residual-structure statistics, with the ground-truth type of each matched region: the input
of ``bench/misfit_loo.py`` (which chooses the misfit threshold by leave-one-part-out).

Run: ``.venv/bin/python bench/misfit_collect.py --generated /work/devparts --real
--out bench/results/misfit_regions.json`` (the 4 shared parts, the generated ones, and with
``--real`` the meshes of ``../shared/data/real``, without ground truth).
"""

from __future__ import annotations

import argparse
import json
import warnings
from pathlib import Path

import curvhist
from _common import shared_data
from curvhist import _core
from curvhist.evaluate import load_ground_truth, score_primitives, score_segmentation

SHARED_PARTS = ("bracket", "flange", "pocket_block", "stepped_shaft")
VARIANTS = ("noise0.0", "noise0.05", "noise0.15", "noise0.3", "noise0.15s")
KEYS = (
    "label",
    "type",
    "fitted_type",
    "accepted",
    "inlier_share",
    "misfit_ratio",
    "residual_correlation",
    "residual_mean_square",
    "face_count",
    "vertex_count",
    "noise_sigma",
    "mesh_noise_sigma",
    "candidates",
)


def collect(path: Path, truth: bool = True) -> dict:
    """The raw region dicts of one pipeline run on ``path`` and their ground-truth pairs."""
    captured = {}
    detect = _core.detect_primitives

    def capture(*args, **kwargs):
        regions, summary = detect(*args, **kwargs)
        captured["regions"] = regions
        return regions, summary

    gt = load_ground_truth(path) if truth else None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the real meshes' repairs
        mesh = curvhist.load(path)
    segmentation = curvhist.segment(mesh)
    _core.detect_primitives = capture
    try:
        found = curvhist.primitives(mesh, segmentation)
    finally:
        _core.detect_primitives = detect
    gt_type = {}
    if gt is not None:
        score = score_segmentation(segmentation.labels, gt)
        scored = score_primitives([p.to_dict() for p in found], found.labels, gt, score=score)
        gt_type = {p["region"]: p["gt_type"] for p in scored["pairs"]}
    regions = []
    for r in captured["regions"]:
        row = {k: r[k] for k in KEYS}
        row["gt_type"] = gt_type.get(int(r["label"]))
        regions.append(row)
    return {"mean_edge": mesh.mean_edge_length, "regions": regions}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--generated", type=Path, help="folder of generated parts")
    parser.add_argument("--real", action="store_true", help="also ../shared/data/real")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    sources = [(shared_data("synthetic"), part) for part in SHARED_PARTS]
    if args.generated:
        names = sorted(p.name.split(".")[0] for p in args.generated.glob("*.gt.json"))
        sources += [(args.generated, name) for name in names]
    rows = []
    for folder, part in sources:
        for variant in VARIANTS:
            row = collect(folder / f"{part}.{variant}.ply")
            row.update(part=part, variant=variant)
            rows.append(row)
            print(part, variant, len(row["regions"]), flush=True)
    if args.real:
        real = shared_data("real")
        for folder in ("cad", "labelled_mesh", "scan"):
            for path in sorted((real / folder).glob("*.ply")):
                row = collect(path, truth=False)
                row.update(part=f"{folder}/{path.name}", variant="real")
                rows.append(row)
                print(row["part"], len(row["regions"]), flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(rows))


if __name__ == "__main__":
    main()
