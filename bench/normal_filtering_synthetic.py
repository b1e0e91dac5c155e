"""Bilateral normal filtering as the curvature input, against the wider rings used today.

Issue 9 asks to measure feature-preserving normal filtering (Zheng et al. 2011, bilateral
normal filtering: face normals filtered with spatial and range Gaussian weights over the faces
sharing a vertex, then vertices moved to fit them) at noise 0.15 and 0.3 against wider rings.
The filter is ``curvhist_core::normal_filter`` (bench only: no pipeline stage uses it).

Parts: the synthetic set (``../shared/data/synthetic``) and, when present, the generated
development parts (``/work/devparts``), same format and ground truth. Ground truth and the
error measure are those of ``bench/curvature_accuracy_synthetic.py``: ``|k_est - k_true| x e /
h`` with e the mean edge length of the noisy mesh and h = 0.01, kmin and kmax pooled, on the
vertices whose faces are all in one primitive group and at least ``ring`` graph rings from
another group (1: next to the edges, where wide rings blur; 2: the curvature bench's
selection).

Configurations (each at rings 1, 2, 3 of the eq. 3 estimator; baseline also 4, 5):

* ``baseline``: today's estimator, Max-weighted vertex normals of the noisy mesh;
* ``normals``: noisy positions, vertex normals from the filtered face normals (area-weighted);
* ``mesh``: positions updated by the filter, Max normals of the updated mesh;
* ``mesh+normals``: positions updated, vertex normals from the filtered face normals.

Filter settings: range width sigma_r in {0.2, 0.35, 0.5} (Zheng et al. recommend 0.2-0.6),
5 or 20 normal passes, 10 vertex passes, spatial width one mean centroid spacing. Each family
(baseline rings; each filtered configuration's settings and rings) is scored in-sample (best
setting on all parts) and leave-one-part-out (the setting chosen on the other parts, scored on
the part left out), per noise level.

Segmentation (``mesh`` configuration only: the segmentation computes its own normals from the
mesh): ``curvhist.segment`` with default options on the filtered mesh, F1@0.5 and one-primitive
share, against the noisy mesh.

Run (JSON to stdout, markdown to stderr)::

    .venv/bin/python bench/normal_filtering_synthetic.py \\
        --json-out bench/results/normal_filtering_synthetic.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np

import curvature_accuracy_synthetic as accuracy
import curvhist
from _common import add_json_out, emit, machine_info, shared_data
from curvhist import _core
from curvhist.evaluate import load_ground_truth, score_segmentation

SYNTHETIC = shared_data("synthetic")
DEVPARTS = Path("/work/devparts")
NOISES = ("noise0.15", "noise0.3")
SIGMA_RANGE = (0.2, 0.35, 0.5)
NORMAL_PASSES = (5, 20)
VERTEX_PASSES = 10
FILTER_RINGS = (1, 2, 3)
BASELINE_RINGS = (1, 2, 3, 4, 5)
SELECTIONS = (1, 2)


def parts_in(folder: Path) -> list[tuple[str, Path]]:
    if not folder.is_dir():
        return []
    return [(p.name[: -len(".gt.json")], folder) for p in sorted(folder.glob("*.gt.json"))]


def errors(kmin, kmax, truth: dict, edge: float) -> dict:
    """Per-selection median and p90 of the pooled kmin/kmax errors, in h."""
    out = {}
    for ring in SELECTIONS:
        select = truth["pure"] & (truth["distance"] >= ring)
        pooled = np.concatenate(
            [
                np.abs(kmin[select] - truth["kmin"][select]),
                np.abs(kmax[select] - truth["kmax"][select]),
            ]
        ) * (edge / accuracy.H)
        pooled = pooled[np.isfinite(pooled)]
        out[f">={ring}"] = {
            "median": float(np.median(pooled)),
            "p90": float(np.percentile(pooled, 90)),
        }
    return out


def measure_mesh(mesh, truth: dict, gt_path: Path) -> dict:
    """Every configuration on one noisy mesh: errors, and segmentation scores."""
    edge = mesh.mean_edge_length
    rows = {}
    for rings in BASELINE_RINGS:
        curv = curvhist.curvature(mesh, rings=rings, normals="max")
        rows[f"baseline rings={rings}"] = errors(curv.kmin, curv.kmax, truth, edge)
    seg_truth = load_ground_truth(gt_path)
    base_seg = curvhist.segment(mesh)
    base_score = score_segmentation(base_seg.labels, seg_truth)
    segmentation = {
        "baseline": {
            "f1": base_score.f1,
            "one_primitive": base_score.one_primitive_fraction,
            "rings": base_seg.rings,
        }
    }
    filter_seconds = []
    for sigma_r in SIGMA_RANGE:
        for passes in NORMAL_PASSES:
            setting = f"sr={sigma_r} n={passes}"
            start = time.perf_counter()
            filtered = _core.bilateral_filter(mesh._core, sigma_r, 1.0, passes, VERTEX_PASSES)
            filter_seconds.append(time.perf_counter() - start)
            moved = curvhist.Mesh(filtered["vertices"], mesh.faces)
            normals = np.ascontiguousarray(filtered["vertex_normals"])
            for rings in FILTER_RINGS:
                got = _core.curvature_from_normals(mesh._core, normals, rings)
                key = f"normals {setting} rings={rings}"
                rows[key] = errors(got["kmin"], got["kmax"], truth, edge)
                curv = curvhist.curvature(moved, rings=rings, normals="max")
                rows[f"mesh {setting} rings={rings}"] = errors(curv.kmin, curv.kmax, truth, edge)
                got = _core.curvature_from_normals(moved._core, normals, rings)
                rows[f"mesh+normals {setting} rings={rings}"] = errors(
                    got["kmin"], got["kmax"], truth, edge
                )
            seg = curvhist.segment(moved)
            score = score_segmentation(seg.labels, seg_truth)
            segmentation[f"mesh {setting}"] = {
                "f1": score.f1,
                "one_primitive": score.one_primitive_fraction,
                "rings": seg.rings,
            }
    return {
        "errors": rows,
        "segmentation": segmentation,
        "filter_seconds_median": float(np.median(filter_seconds)),
        "faces": mesh.face_count,
    }


def family(config: str) -> str:
    return config.split(" ")[0]


def choose(results: dict, parts: list[str], noise: str, fam: str, selection: str) -> str:
    """The configuration of a family with the lowest mean p90 over `parts`."""
    configs = [c for c in results[parts[0], noise]["errors"] if family(c) == fam]

    def mean_p90(config: str) -> float:
        figures = [results[p, noise]["errors"][config][selection]["p90"] for p in parts]
        return float(np.mean(figures))

    return min(configs, key=mean_p90)


def summarize(results: dict, parts: list[str]) -> dict:
    """In-sample best and leave-one-part-out figures per family, noise and selection."""
    families = ("baseline", "normals", "mesh", "mesh+normals")
    summary = {}
    for noise in NOISES:
        for ring in SELECTIONS:
            selection = f">={ring}"
            for fam in families:
                best = choose(results, parts, noise, fam, selection)
                in_sample = [results[p, noise]["errors"][best][selection] for p in parts]
                loo, chosen = [], []
                for left_out in parts:
                    others = [p for p in parts if p != left_out]
                    config = choose(results, others, noise, fam, selection)
                    chosen.append(config)
                    loo.append(results[left_out, noise]["errors"][config][selection])
                summary[f"{noise} {selection} {fam}"] = {
                    "in_sample_best": best,
                    "in_sample_median": float(np.mean([e["median"] for e in in_sample])),
                    "in_sample_p90": float(np.mean([e["p90"] for e in in_sample])),
                    "loo_median": float(np.mean([e["median"] for e in loo])),
                    "loo_p90": float(np.mean([e["p90"] for e in loo])),
                    "loo_chosen": sorted(set(chosen)),
                }
    return summary


def segmentation_summary(results: dict, parts: list[str]) -> dict:
    out = {}
    for noise in NOISES:
        configs = results[parts[0], noise]["segmentation"].keys()
        for config in configs:
            rows = [results[p, noise]["segmentation"][config] for p in parts]
            out[f"{noise} {config}"] = {
                "f1": float(np.mean([r["f1"] for r in rows])),
                "one_primitive": float(np.mean([r["one_primitive"] for r in rows])),
                "rings": [r["rings"] for r in rows],
            }
    return out


def segmentation_loo(results: dict, parts: list[str]) -> dict:
    """F1 of the filtered-mesh segmentation, filter setting chosen on the other parts (by mean
    F1), on the part left out; the baseline beside it."""
    out = {}
    for noise in NOISES:
        settings = [c for c in results[parts[0], noise]["segmentation"] if c != "baseline"]
        f1 = {c: {p: results[p, noise]["segmentation"][c]["f1"] for p in parts} for c in settings}
        loo, chosen = [], []
        for left_out in parts:
            others = [p for p in parts if p != left_out]
            best = max(settings, key=lambda c: np.mean([f1[c][p] for p in others]))
            chosen.append(best)
            loo.append(f1[best][left_out])
        baseline = [results[p, noise]["segmentation"]["baseline"]["f1"] for p in parts]
        out[noise] = {
            "baseline_f1": float(np.mean(baseline)),
            "filtered_loo_f1": float(np.mean(loo)),
            "loo_chosen": sorted(set(chosen)),
            "parts_better": int(sum(a > b for a, b in zip(loo, baseline))),
            "parts_worse": int(sum(a < b for a, b in zip(loo, baseline))),
        }
    return out


def markdown(summary: dict, segmentation: dict, loo: dict) -> str:
    lines = [
        "| noise | vertices | family | in-sample best | median | p90 | LOO median | LOO p90 |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for key, s in summary.items():
        noise, selection, fam = key.split(" ")
        lines.append(
            f"| {noise} | {selection} rings | {fam} | {s['in_sample_best']} | "
            f"{s['in_sample_median']:.2f} | {s['in_sample_p90']:.2f} | {s['loo_median']:.2f} | "
            f"{s['loo_p90']:.2f} |"
        )
    lines += ["", "| noise | segmentation input | F1@0.5 | one-primitive |", "|---|---|---|---|"]
    for key, s in segmentation.items():
        noise, config = key.split(" ", 1)
        lines.append(f"| {noise} | {config} | {s['f1']:.3f} | {s['one_primitive']:.3f} |")
    lines += ["", "| noise | baseline F1 | filtered F1 (LOO) | chosen | better / worse |"]
    lines.append("|---|---|---|---|---|")
    for noise, s in loo.items():
        lines.append(
            f"| {noise} | {s['baseline_f1']:.3f} | {s['filtered_loo_f1']:.3f} | "
            f"{', '.join(s['loo_chosen'])} | {s['parts_better']} / {s['parts_worse']} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    global NOISES, SIGMA_RANGE, NORMAL_PASSES
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--no-devparts", action="store_true", help="synthetic set only")
    add_json_out(parser)
    parser.add_argument(
        "--summarize", type=Path, help="recompute the summaries of a JSON this script wrote"
    )
    parser.add_argument(
        "--noises", nargs="+", default=list(NOISES), help=f"variants (default {NOISES})"
    )
    parser.add_argument(
        "--setting",
        nargs=2,
        type=float,
        metavar=("SIGMA_R", "PASSES"),
        help="one filter setting instead of the grid",
    )
    args = parser.parse_args(argv)
    NOISES = tuple(args.noises)
    if args.setting:
        SIGMA_RANGE, NORMAL_PASSES = (args.setting[0],), (int(args.setting[1]),)
    if args.summarize:
        document = json.loads(args.summarize.read_text())
        results = {tuple(k.split(" ")): v for k, v in document["per_mesh"].items()}
        parts = document["parts"]
        document["summary"] = summarize(results, parts)
        document["segmentation"] = segmentation_summary(results, parts)
        document["segmentation_loo"] = segmentation_loo(results, parts)
        emit(document, args.json_out, indent=1)
        loo = document["segmentation_loo"]
        print(markdown(document["summary"], document["segmentation"], loo), file=sys.stderr)
        return 0
    sources = parts_in(SYNTHETIC) + ([] if args.no_devparts else parts_in(DEVPARTS))
    if not sources:
        print(f"error: no NAME.gt.json in {SYNTHETIC}", file=sys.stderr)
        return 2
    started = time.perf_counter()
    results = {}
    for part, folder in sources:
        gt = json.loads((folder / f"{part}.gt.json").read_text())
        shape = (gt["mesh"]["vertices"], gt["mesh"]["faces"])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            clean, _ = accuracy.load_exact(curvhist, folder / f"{part}.ply", *shape)
            truth = accuracy.part_truth(part, folder, clean)
            for noise in NOISES:
                mesh, _ = accuracy.load_exact(curvhist, folder / f"{part}.{noise}.ply", *shape)
                results[part, noise] = measure_mesh(mesh, truth, folder / f"{part}.gt.json")
        print(f"{part}: done ({time.perf_counter() - started:.0f} s)", file=sys.stderr, flush=True)
    parts = [p for p, _ in sources]
    summary = summarize(results, parts)
    segmentation = segmentation_summary(results, parts)
    loo = segmentation_loo(results, parts)
    document = {
        "benchmark": "normal_filtering_synthetic",
        "machine": machine_info(),
        "parts": parts,
        "noises": list(NOISES),
        "units": "|k_est - k_true| x e / h, h = 0.01, kmin and kmax pooled; means over parts",
        "filter": {
            "sigma_range": SIGMA_RANGE,
            "normal_passes": NORMAL_PASSES,
            "vertex_passes": VERTEX_PASSES,
            "sigma_spatial": "1 mean centroid spacing",
        },
        "summary": summary,
        "segmentation": segmentation,
        "segmentation_loo": loo,
        "per_mesh": {f"{p} {n}": r for (p, n), r in results.items()},
        "seconds": round(time.perf_counter() - started, 1),
    }
    emit(document, args.json_out, indent=1, default=accuracy._json_default)
    print(markdown(summary, segmentation, loo), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
