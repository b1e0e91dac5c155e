"""Region split (``refine/split.rs``) on the segmentation's regions that fail a residual test.

For every part and noise variant of a synthetic-format data folder: segment, fit the primitives
of the regions, call the split on the regions whose fit fails (RMS above ``--rms-factor`` x
sigma, or no primitive accepted), and score before / after with
``curvhist.evaluate.score_segmentation``. Prints one JSON object, then a markdown table.

sigma: ``injected`` (the variant's true sigma from the ground truth, floored at 0.02 mean edge)
or ``measured`` (the pooled noise of the primitive fits, ``PrimitiveSet.noise_sigma``). The
residual test always uses the injected sigma (a stand-in for the refinement's own test).

Run: ``.venv/bin/python bench/split_synthetic.py [--data DIR] [--variants noise0.15 noise0.3]
[--sigma injected|measured]``. Uses the temporary binding ``curvhist._core.split_regions``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np

import curvhist
from curvhist import _core
from curvhist.evaluate import load_ground_truth, score_segmentation
from curvhist.primitives import primitives
from curvhist.segment import segment

_REPO = Path(__file__).resolve().parents[1]
DATA = next(
    (
        base / "shared" / "data" / "synthetic"
        for base in (_REPO.parent, _REPO.parent.parent)
        if (base / "shared" / "data" / "synthetic").is_dir()
    ),
    _REPO.parent / "shared" / "data" / "synthetic",
)
SIGMA_FLOOR = 0.02  # mean edges, as in split.rs


def _variant_sigma(truth, variant: str, mean_edge: float) -> float:
    entry = truth.find_variant(variant)
    sigma = float(entry["sigma"]) if entry and entry.get("sigma") is not None else 0.0
    return max(sigma, SIGMA_FLOOR * mean_edge)


def run_mesh(path: Path, truth, variant: str, args) -> dict:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        mesh = curvhist.load(path)
    seg = segment(mesh, refine="none")  # the histogram regions, before any refinement
    labels = np.asarray(seg.labels, dtype=np.int64)
    mean_edge = mesh.mean_edge_length
    sigma = _variant_sigma(truth, variant, mean_edge)
    found = primitives(mesh, labels)
    failing = [
        p.label
        for p in found
        if not p.accepted or not np.isfinite(p.rms) or p.rms > args.rms_factor * sigma
    ]
    split_sigma = sigma if args.sigma == "injected" else float(found.noise_sigma)
    start = time.perf_counter()
    new_labels, counts = _core.split_regions(
        mesh._core, labels, np.asarray(failing, dtype=np.int64), split_sigma
    )
    seconds = time.perf_counter() - start
    if args.verbose:
        _print_regions(path.name, labels, new_labels, failing, counts, truth, found)
    before = score_segmentation(labels, truth)
    after = score_segmentation(new_labels, truth)
    return {
        "mesh": path.name,
        "faces": mesh.face_count,
        "sigma": sigma,
        "split_sigma": split_sigma,
        "regions_before": before.region_count,
        "regions_after": after.region_count,
        "failing": len(failing),
        "split": int(np.sum(counts >= 2)),
        "kept_one": int(np.sum(counts == 1)),
        "refused": int(np.sum(counts == 0)),
        "one_primitive_before": before.one_primitive_fraction,
        "one_primitive_after": after.one_primitive_fraction,
        "f1_before": before.f1,
        "f1_after": after.f1,
        "split_seconds": seconds,
    }


def _purity(mask: np.ndarray, truth) -> tuple[float, float, list]:
    """Area share of the region, its main primitive's share, and its top primitives."""
    areas = truth.face_areas[mask]
    units = np.asarray(truth.labels)[mask]
    shares = sorted(
        ((areas[units == u].sum() / areas.sum(), int(u)) for u in np.unique(units)), reverse=True
    )
    return areas.sum() / truth.face_areas.sum(), shares[0][0], shares[:3]


def _print_regions(name, labels, new_labels, failing, counts, truth, found) -> None:
    kinds = {p.label: p.type for p in found}
    for label, count in zip(failing, counts):
        mask = labels == label
        share, purity, top = _purity(mask, truth)
        parts = np.unique(new_labels[mask])
        after = [
            (int(mask[new_labels == q].sum()), _purity(new_labels == q, truth)[1]) for q in parts
        ]
        top_text = ", ".join(f"{truth_type(truth, u)}{u}:{s:.2f}" for s, u in top)
        print(
            f"# {name} region {label} ({kinds.get(label)}) {mask.sum()} faces, {100 * share:.1f}% "
            f"area, purity {purity:.2f} [{top_text}] -> {count} parts "
            + " ".join(f"{n}f/{p:.2f}" for n, p in after),
            file=sys.stderr,
        )


def truth_type(truth, unit: int) -> str:
    try:
        return str(truth.units[unit]["type"])[:3]
    except (IndexError, KeyError, TypeError):
        return "?"


def markdown(rows: list[dict]) -> str:
    lines = [
        "| mesh | failing / regions | split / kept / refused | regions after | one-primitive "
        "before -> after | F1 before -> after | split (s) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['mesh']} | {r['failing']} / {r['regions_before']} | {r['split']} / "
            f"{r['kept_one']} / {r['refused']} | {r['regions_after']} | "
            f"{r['one_primitive_before']:.3f} -> {r['one_primitive_after']:.3f} | "
            f"{r['f1_before']:.3f} -> {r['f1_after']:.3f} | {r['split_seconds']:.3f} |"
        )
    variants = sorted({r["variant"] for r in rows})
    for v in variants:
        chosen = [r for r in rows if r["variant"] == v]

        def mean(key, chosen=chosen):
            return float(np.mean([r[key] for r in chosen]))

        lines.append(
            f"| **mean {v}** | | | | **{mean('one_primitive_before'):.3f} -> "
            f"{mean('one_primitive_after'):.3f}** | **{mean('f1_before'):.3f} -> "
            f"{mean('f1_after'):.3f}** | {mean('split_seconds'):.3f} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=DATA)
    parser.add_argument("--variants", nargs="+", default=["noise0.15", "noise0.3"])
    parser.add_argument("--parts", nargs="*", default=None)
    parser.add_argument("--sigma", choices=("injected", "measured"), default="injected")
    parser.add_argument("--rms-factor", type=float, default=2.0)
    parser.add_argument("--verbose", action="store_true", help="per-region purities on stderr")
    args = parser.parse_args()
    parts = args.parts or sorted(p.name[: -len(".gt.json")] for p in args.data.glob("*.gt.json"))
    rows = []
    for part in parts:
        truth = load_ground_truth(args.data / f"{part}.gt.json")
        for variant in args.variants:
            path = args.data / f"{part}.{variant}.ply"
            if not path.exists():
                continue
            row = run_mesh(path, truth, variant, args)
            row["variant"] = variant
            rows.append(row)
    print(json.dumps({"options": vars(args) | {"data": str(args.data)}, "rows": rows}, indent=1))
    print(markdown(rows))


if __name__ == "__main__":
    main()
