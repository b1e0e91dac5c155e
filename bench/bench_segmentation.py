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
import os
import platform
import statistics
import time
import warnings
from pathlib import Path

import numpy as np

import curvhist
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


def median_seconds(work, runs: int) -> tuple[float, object]:
    """Median wall time of ``runs`` calls and the last result."""
    times, result = [], None
    for _ in range(runs):
        start = time.perf_counter()
        result = work()
        times.append(time.perf_counter() - start)
    return statistics.median(times), result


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
    print(
        json.dumps(
            {
                "mesh": f"{args.part}.{args.variant} repeated",
                "machine": {
                    "cpu": _cpu(),
                    "cores": os.cpu_count(),
                    "rayon_threads": os.environ.get("RAYON_NUM_THREADS", "default (all cores)"),
                    "python": platform.python_version(),
                    "load_average_at_start": os.getloadavg(),
                },
                "runs_per_figure": args.runs,
                "note": "segment_* include the curvature (twice when the scale is chosen: one "
                "ring to measure the noise, then the chosen rings); topology is built once "
                "before and not included.",
                "rows": rows,
            },
            indent=1,
        )
    )


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


if __name__ == "__main__":
    main()
