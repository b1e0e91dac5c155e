"""Segmentation of every mesh in ../shared/data/real (cad, labelled_mesh, scan): region count,
rings chosen, time, and for labelled meshes the scores against their B-rep faces. Prints JSON
and a markdown table; with ``--render DIR`` also writes one PNG per mesh (faces coloured by
region, matplotlib, two views).

Run: ``.venv/bin/python bench/segmentation_real.py [--render out/real]``
"""

from __future__ import annotations

import argparse
import json
import time
import warnings
from pathlib import Path

import curvhist
from _common import shared_data
from curvhist.evaluate import load_ground_truth, score_segmentation
from curvhist.report.style import label_colours
from curvhist.segment import segment

REAL = shared_data("real")
FOLDERS = ("cad", "labelled_mesh", "scan")


def render(mesh, labels, path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    colours = label_colours(labels) / 255.0
    triangles = mesh.vertices[mesh.faces]
    lo, hi = mesh.vertices.min(0), mesh.vertices.max(0)
    centre, half = (lo + hi) / 2, (hi - lo).max() / 2
    figure = plt.figure(figsize=(10, 5), dpi=110)
    for k, (elevation, azimuth) in enumerate(((25, 35), (-30, 215))):
        axes = figure.add_subplot(1, 2, k + 1, projection="3d")
        axes.add_collection3d(
            Poly3DCollection(triangles, facecolors=colours, edgecolors="none", linewidths=0)
        )
        for setter, c in zip((axes.set_xlim, axes.set_ylim, axes.set_zlim), centre):
            setter(c - half, c + half)
        axes.view_init(elevation, azimuth)
        axes.set_axis_off()
    figure.suptitle(title, fontsize=9)
    figure.tight_layout()
    figure.savefig(path)
    plt.close(figure)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=REAL)
    parser.add_argument("--render", type=Path, metavar="DIR")
    args = parser.parse_args()
    rows = []
    for folder in FOLDERS:
        for path in sorted((args.data / folder).glob("*.ply")):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                mesh = curvhist.load(path)
            start = time.perf_counter()
            result = segment(mesh)
            seconds = time.perf_counter() - start
            row = {
                "mesh": f"{folder}/{path.name}",
                "faces": mesh.face_count,
                "regions": result.region_count,
                "rings": result.rings,
                "noise_one_ring_h": round(result.noise_one_ring, 2),
                "seconds": round(seconds, 3),
            }
            if folder == "labelled_mesh" and mesh.face_origin is None:
                truth = load_ground_truth(path)
                score = score_segmentation(result.labels, truth)
                row.update(
                    gt_segments=score.gt_count,
                    gt_segments_over_0_1pct=score.gt_count_min_area,
                    regions_over_0_1pct=score.region_count,
                    one_primitive=round(score.one_primitive_fraction, 3),
                    f1=round(score.f1, 3),
                    mean_iou=round(score.mean_iou, 3),
                )
            rows.append(row)
            print(json.dumps(row), flush=True)
            if args.render:
                args.render.mkdir(parents=True, exist_ok=True)
                title = f"{row['mesh']}: {row['regions']} regions, rings {row['rings']}"
                render(mesh, result.labels, args.render / f"{path.stem}.png", title)
    print("| mesh | faces | regions | rings | one-primitive | F1 | mean IoU | time (s) |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        scored = "one_primitive" in r
        print(
            f"| {r['mesh']} | {r['faces']} | {r['regions']} | {r['rings']} "
            f"| {r['one_primitive'] if scored else ''} | {r['f1'] if scored else ''} "
            f"| {r['mean_iou'] if scored else ''} | {r['seconds']} |"
        )


if __name__ == "__main__":
    main()
