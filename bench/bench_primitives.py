"""Speed of primitive detection + fitting + quality on a ~1M-triangle mesh, printed as JSON.

Wall time and CPU time (all threads) are both reported: the machine may be shared.

The mesh is 20 translated copies of the synthetic ``stepped_shaft.noise0.15`` part (49388 faces
each, 987760 in all) with its ground-truth groups as regions (400 regions of realistic sizes).
Curvature (rings 3) is computed once beforehand and timed separately; the budget of issue 4
(1 s on 2 cores) is for detection, fitting and quality.

    .venv/bin/python bench/bench_primitives.py [--copies 20] [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import curvhist
from _common import add_json_out, emit, machine_info, shared_data
from curvhist.evaluate import load_ground_truth
from curvhist.histogram import histogram
from curvhist.primitives import primitives
from curvhist.quality import mixture_quality

DATA = shared_data("synthetic")


def build(copies: int):
    path = f"{DATA}/stepped_shaft.noise0.15.ply"
    gt = load_ground_truth(path)
    part = curvhist.load(path)
    size = part.vertices.max(axis=0) - part.vertices.min(axis=0)
    vertices, faces, labels = [], [], []
    for i in range(copies):
        vertices.append(
            part.vertices + np.array([0.0, (i % 5) * 1.5 * size[1], (i // 5) * 1.5 * size[2]])
        )
        faces.append(part.faces + i * part.vertex_count)
        labels.append(gt.labels + i * 1000)
    return curvhist.Mesh(np.concatenate(vertices), np.concatenate(faces)), np.concatenate(labels)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--copies", type=int, default=20)
    parser.add_argument("--repeat", type=int, default=3)
    add_json_out(parser, "--json-out", "--out")
    args = parser.parse_args()
    mesh, labels = build(args.copies)
    start = time.perf_counter()
    _ = mesh.topology
    topology_s = time.perf_counter() - start
    start = time.perf_counter()
    curv = curvhist.curvature(mesh, rings=3)
    curvature_s = time.perf_counter() - start
    runs = []
    for _ in range(args.repeat):
        start, cpu = time.perf_counter(), time.process_time()
        found = primitives(mesh, labels, curv=curv)
        detect_s = time.perf_counter() - start
        start = time.perf_counter()
        hist = histogram(curv.normalized("mean"))
        table_a = mixture_quality(hist.mixture)
        quality_s = time.perf_counter() - start
        cpu_s = time.process_time() - cpu
        runs.append(
            {
                "detect_fit_s": detect_s,
                "quality_s": quality_s,
                "total_s": detect_s + quality_s,
                "cpu_s": cpu_s,
                "load_average_1min": os.getloadavg()[0],
            }
        )
    best = min(runs, key=lambda r: r["total_s"])
    # The machine is shared: wall time depends on the other load. CPU time (all threads) over
    # the cores is what the run takes on an idle machine with perfect scaling.
    cpus = os.cpu_count() or 1
    result = {
        "benchmark": "bench_primitives",
        "machine": machine_info(),
        "faces": mesh.face_count,
        "vertices": mesh.vertex_count,
        "regions": len(found),
        "extracted": found.extracted,
        "mixture_components": len(table_a["stds"]),
        "topology_s": topology_s,
        "curvature_rings3_s": curvature_s,
        "runs": runs,
        "best": best,
        "budget_s": 1.0,
        "within_budget": best["total_s"] <= 1.0,
        "cpu_s_over_cores": min(r["cpu_s"] for r in runs) / cpus,
    }
    emit(result, args.json_out)


if __name__ == "__main__":
    main()
