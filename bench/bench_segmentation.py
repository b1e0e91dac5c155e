"""Speed of the whole segmentation (curvature, scale choice, recursion, hand-back) at 100K, 1M
and 3.4M triangles. Prints one JSON object.

The meshes are copies of a synthetic part (``../shared/data/synthetic/NAME.VARIANT.ply``) side by
side, each copy moved by a bounding-box diagonal, so the curvature statistics (and the work per
triangle) are those of a real part at every size. Each figure is the median of ``--runs`` runs.

Run: ``.venv/bin/python bench/bench_segmentation.py [--part flange] [--variant noise0.05]``
(set ``RAYON_NUM_THREADS`` to vary the threads).
"""

from __future__ import annotations

import argparse
import json
import time
import warnings

import numpy as np

import curvhist
from _common import emit, machine_info, median_seconds, shared_data
from curvhist.segment import segment

DATA = shared_data("synthetic")
SIZES = (100_000, 1_000_000, 3_400_000)


def repeated(mesh: curvhist.Mesh, triangles: int) -> curvhist.Mesh:
    """Copies of ``mesh`` side by side, at least ``triangles`` triangles in all."""
    copies = max(1, round(triangles / mesh.face_count))
    span = np.ptp(mesh.vertices, axis=0)
    step = 1.5 * float(np.linalg.norm(span))
    grid = int(np.ceil(np.sqrt(copies)))
    vertices, faces = [], []
    for k in range(copies):
        offset = np.array([k % grid, k // grid, 0.0]) * step
        vertices.append(mesh.vertices + offset)
        faces.append(mesh.faces + k * mesh.vertex_count)
    return curvhist.Mesh(np.concatenate(vertices), np.concatenate(faces))


def cpu_seconds(work) -> float:
    """CPU time of one call, all threads (wall time is at least this over the thread count)."""
    start = time.process_time()
    work()
    return time.process_time() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--part", default="flange")
    parser.add_argument("--variant", default="noise0.05")
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--sizes", type=int, nargs="*", default=list(SIZES))
    args = parser.parse_args()
    machine = machine_info()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        base = curvhist.load(DATA / f"{args.part}.{args.variant}.ply")
    rows = []
    for size in args.sizes:
        mesh = repeated(base, size)
        start = time.perf_counter()
        mesh.topology  # noqa: B018 - build the topology once, outside the timings
        topology_s = time.perf_counter() - start
        auto_s, auto = median_seconds(lambda m=mesh: segment(m), args.runs)
        auto_cpu = cpu_seconds(lambda m=mesh: segment(m))
        histogram_only_s, _ = median_seconds(lambda m=mesh: segment(m, refine="none"), args.runs)
        rings = auto.rings
        fixed_s, _ = median_seconds(lambda m=mesh, r=rings: segment(m, rings=r), args.runs)
        one_s, one = median_seconds(lambda m=mesh: segment(m, rings=1), args.runs)
        curv_s, _ = median_seconds(lambda m=mesh: curvhist.curvature(m, rings=1), args.runs)
        rows.append(
            {
                "triangles": mesh.face_count,
                "vertices": mesh.vertex_count,
                "copies": mesh.face_count // base.face_count,
                "topology_s": round(topology_s, 4),
                "segment_auto_s": round(auto_s, 4),
                "segment_auto_cpu_s": round(auto_cpu, 4),
                "segment_histogram_only_s": round(histogram_only_s, 4),
                "refinement_share": round(1 - histogram_only_s / auto_s, 3),
                "rings_chosen": rings,
                "segment_fixed_rings_s": round(fixed_s, 4),
                "segment_rings1_s": round(one_s, 4),
                "curvature_rings1_s": round(curv_s, 4),
                "segment_rings1_minus_curvature_s": round(one_s - curv_s, 4),
                "regions_auto": auto.region_count,
                "regions_rings1": one.region_count,
                "tree_nodes": len(auto.tree),
            }
        )
        print(json.dumps(rows[-1]), flush=True)
    emit(
        {
            "mesh": f"{args.part}.{args.variant} repeated",
            "machine": machine,
            "runs_per_figure": args.runs,
            "note": "segment_* include the curvature (twice when the scale is chosen: one "
            "ring to measure the noise, then the chosen rings); topology is built once "
            "before and not included; segment_histogram_only_s is refine='none' (no fit-verified "
            "refinement), refinement_share the share of segment_auto_s the refinement takes.",
            "rows": rows,
        },
        indent=1,
    )


if __name__ == "__main__":
    main()
