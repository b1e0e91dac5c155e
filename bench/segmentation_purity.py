"""Where the one-primitive share is lost: every region below 95 % purity, and what bleeds in.

For each part and noise level, ``curvhist.segment`` (default settings, or ``--setting k=v``)
is scored region by region against the ground truth. A region's purity is the share of its
area in its main true primitive (the one-primitive criterion of
:mod:`curvhist.evaluate.segmentation` is purity >= 0.95). Every impure region is listed with
its size, its main primitive's type, and the true primitives that bleed into it: their type,
faces, area share, and how deep the bleed goes in face rows from the main primitive's faces
(row 1 = a face sharing an edge with a face of the main primitive inside the region).

Each impure region is classed:
- ``bleed``: purity >= 0.8 (a row or two across a border: the boundary step's job);
- ``mixed``: purity < 0.8 (several primitives in one region: splitting's job).
A bleeding primitive is ``owned`` when another region holds most of its area (the faces
could move there), ``orphan`` when no region has it as its main primitive (a missing region).

Prints JSON: per (part, noise) the impure regions, and per noise level the counts by class.
Run: ``.venv/bin/python bench/segmentation_purity.py [--variants noise0.05 noise0.15]
[--parts fillet_block pulley] [--generated /work/devparts] [--setting refine_smoothness=1]``.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from collections import deque
from pathlib import Path

import numpy as np

import curvhist
from curvhist.evaluate import load_ground_truth

sys.path.insert(0, str(Path(__file__).resolve().parent))
from segmentation_loo import GENERATED, discover_parts  # noqa: E402
from segmentation_synthetic import DATA  # noqa: E402

PURITY = 0.95
BLEED_PURITY = 0.8
MIN_REGION_FRACTION = 0.001


def face_neighbours(faces: np.ndarray) -> list[list[int]]:
    """Edge-adjacent faces of every face (a face list per face)."""
    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    edges.sort(axis=1)
    owner = np.tile(np.arange(len(faces)), 3)
    order = np.lexsort((edges[:, 1], edges[:, 0]))
    edges, owner = edges[order], owner[order]
    same = np.all(edges[1:] == edges[:-1], axis=1)
    neighbours: list[list[int]] = [[] for _ in range(len(faces))]
    for i in np.nonzero(same)[0]:
        a, b = int(owner[i]), int(owner[i + 1])
        neighbours[a].append(b)
        neighbours[b].append(a)
    return neighbours


def rows_from(seed_faces: np.ndarray, inside: set[int], neighbours) -> dict[int, int]:
    """Face rows (BFS hops inside ``inside``) of every reachable face from ``seed_faces``."""
    depth = {int(f): 0 for f in seed_faces}
    queue = deque(depth)
    while queue:
        f = queue.popleft()
        for g in neighbours[f]:
            if g in inside and g not in depth:
                depth[g] = depth[f] + 1
                queue.append(g)
    return depth


def impure_regions(labels, truth, neighbours) -> list[dict]:
    """Every counted region below PURITY, with what bleeds into it."""
    area, gt = truth.face_areas, truth.labels
    total = area.sum()
    main_of = {}
    regions = {}
    for r in np.unique(labels[labels >= 0]):
        faces = np.nonzero(labels == r)[0]
        units, inverse = np.unique(gt[faces], return_inverse=True)
        unit_area = np.bincount(inverse, weights=area[faces])
        regions[int(r)] = (faces, units, unit_area)
        main_of[int(r)] = int(units[np.argmax(unit_area)])
    out = []
    for r, (faces, units, unit_area) in regions.items():
        region_area = unit_area.sum()
        purity = unit_area.max() / region_area
        if region_area < MIN_REGION_FRACTION * total or purity >= PURITY:
            continue
        out.append(_describe(r, faces, units, unit_area, truth, neighbours, main_of, labels))
    return out


def _describe(r, faces, units, unit_area, truth, neighbours, main_of, labels) -> dict:
    gt, area = truth.labels, truth.face_areas
    main = main_of[r]
    region_area = unit_area.sum()
    inside = set(int(f) for f in faces)
    depth = rows_from(faces[gt[faces] == main], inside, neighbours)
    bleeds = []
    for u, a in sorted(zip(units, unit_area), key=lambda x: -x[1]):
        if u == main:
            continue
        uf = faces[gt[faces] == u]
        rows = [depth.get(int(f), -1) for f in uf]
        owners = [q for q, m in main_of.items() if m == u]
        bleeds.append(
            {
                "unit": int(u),
                "type": truth.units[u]["type"] if u >= 0 else "none",
                "faces": int(len(uf)),
                "area_share": round(float(a / region_area), 4),
                "unit_share_here": round(float(a / area[gt == u].sum()), 4) if u >= 0 else None,
                "max_row": int(max(rows)),
                "row_counts": np.bincount([x for x in rows if x >= 0]).tolist()[1:],
                "unreached": int(sum(1 for x in rows if x < 0)),
                "owned_by": owners,
            }
        )
    purity = float(unit_area.max() / region_area)
    return {
        "region": r,
        "faces": int(len(faces)),
        "purity": round(purity, 4),
        "class": "bleed" if purity >= BLEED_PURITY else "mixed",
        "main_type": truth.units[main]["type"] if main >= 0 else "none",
        "main_unit": main,
        "main_faces_elsewhere": int(np.sum((gt == main) & (labels != r))),
        "bleeds": bleeds,
    }


def summarize(rows: list[dict]) -> dict:
    """Counts by class and noise level; bleed split into owned and orphan primitives."""
    out: dict[str, dict] = {}
    for row in rows:
        s = out.setdefault(
            row["variant"],
            {"regions": 0, "impure": 0, "bleed": 0, "mixed": 0, "bleed_owned": 0},
        )
        s["regions"] += row["regions"]
        for reg in row["impure"]:
            s["impure"] += 1
            s[reg["class"]] += 1
            if reg["class"] == "bleed" and all(b["owned_by"] for b in reg["bleeds"]):
                s["bleed_owned"] += 1
    return out


def parse_setting(items: list[str]) -> dict:
    setting = {}
    for item in items:
        key, value = item.split("=", 1)
        setting[key] = json.loads(value) if value[:1] in "0123456789-[{tf" else value
    return setting


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--variants", nargs="+", default=["noise0.05", "noise0.15"])
    ap.add_argument("--parts", nargs="*", default=None)
    ap.add_argument("--generated", type=Path, nargs="*", default=[GENERATED])
    ap.add_argument("--setting", nargs="*", default=[], help="segment keyword=value")
    args = ap.parse_args()
    setting = parse_setting(args.setting)
    parts = discover_parts(DATA, [g for g in args.generated if g.is_dir()])
    rows = []
    for part in parts:
        if args.parts and part["name"] not in args.parts:
            continue
        truth = load_ground_truth(part["folder"] / f"{part['name']}.gt.json")
        neighbours = face_neighbours(np.asarray(truth.faces))
        for variant in args.variants:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                mesh = curvhist.load(part["folder"] / f"{part['name']}.{variant}.ply")
            labels = np.asarray(curvhist.segment(mesh, **setting).labels)
            impure = impure_regions(labels, truth, neighbours)
            regions = int(len(np.unique(labels[labels >= 0])))
            rows.append(
                {"part": part["name"], "variant": variant, "regions": regions, "impure": impure}
            )
    print(json.dumps({"setting": setting, "summary": summarize(rows), "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
