"""Throughput of ``curvhist batch`` on Dask: parts per minute with 1 and 2 local workers, the
engine's overhead per part against a plain loop in one process, peak memory per worker, and a
projection of the throughput on more workers.

The parts are noisy tori (``bench_pipeline.noisy_torus``, noise 0.05 mean edge lengths, one
seed per part) of ``--min``..``--max`` triangles, spread evenly, written as binary PLY. Each
part runs what ``curvhist analyze`` writes (report.json, report.html, curvature.npz,
histograms.png, labels.npy, segments.ply) through :func:`curvhist.batching.process_part`, in:

* ``loop``: a plain loop in one fresh interpreter with ``RAYON_NUM_THREADS`` = the cores (what
  one worker of a one-worker LocalCluster gets);
* ``dask_1``, ``dask_2``: a LocalCluster of 1 and 2 worker processes (one Dask thread each,
  rayon threads = cores / workers), timed from the first submission to the last row (the
  cluster's start is reported apart, as ``cluster_start_seconds``).

``overhead_per_part`` = (wall of dask_1 - wall of the loop) / parts, also as a share of the
loop's seconds per part; ``overhead_outside_task_per_part`` = (wall of dask_1 - the worker's
seconds in the parts) / parts: scheduling, transfer and hashing, without any slowdown inside
the task. Peak memory per worker is the worker process's ``ru_maxrss`` after the
batch (``baseline_rss``: before any part). ``data_moved_per_part``: the pickled task arguments
and returned row (client <-> worker), the mesh file read and the output folder written (file
system). ``projection``: parts per minute (and the output bandwidth they need) on W workers
of one core each, from the measured single-core seconds per part (dask_2's mean worker time)
plus the measured engine overhead, bounded by Dask's scheduler (about 1 ms per task,
distributed's documentation).

The machine may be shared: the load average at the start and end is recorded, and figures
taken under load are slower and noisier than on an idle machine.

Run (prints one JSON document)::

    .venv/bin/python bench/bench_batch.py --parts 20 --json-out bench/results/batch.json
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from _common import add_json_out, emit, machine_info
from bench_pipeline import noisy_torus, write_binary_ply

SCHEDULER_SECONDS_PER_TASK = 0.001  # distributed's documentation: "about 1ms of overhead"
PROJECTED_WORKERS = (1, 2, 4, 8, 16, 32, 64, 128, 256)


def make_parts(folder: Path, count: int, low: int, high: int) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for index, triangles in enumerate(np.linspace(low, high, count).round().astype(int)):
        vertices, faces, *_ = noisy_torus(int(triangles), 0.05, seed=index)
        path = folder / f"torus{index:03d}.ply"
        write_binary_ply(path, vertices, faces)
        paths.append(path)
    return paths


def _peak_rss() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def loop_child(folder: Path, out: Path) -> dict:
    """The plain loop, in this (fresh) interpreter."""
    from curvhist.batching import process_part
    from curvhist.batching.inputs import content_hash, expand_inputs, part_folder_name

    began = time.perf_counter()
    rows = []
    for path in expand_inputs([folder]):
        digest = content_hash(path)
        target = out / "parts" / part_folder_name(path, digest)
        rows.append(process_part(str(path), digest, str(target), {"rings": 1, "html": True}))
    wall = time.perf_counter() - began
    return {"wall": wall, "rows": rows, "peak_rss": _peak_rss()}


def run_loop(folder: Path, out: Path) -> dict:
    env = {**os.environ, "RAYON_NUM_THREADS": str(os.cpu_count() or 1)}
    done = subprocess.run(
        [sys.executable, __file__, "--loop-child", str(folder), str(out)],
        capture_output=True,
        text=True,
        env=env,
        check=True,
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def run_dask(folder: Path, out: Path, workers: int) -> dict:
    from curvhist.batching.engine import Batch, dask_client, run_batch

    began = time.perf_counter()
    with dask_client(workers) as client:
        started = time.perf_counter()
        baseline = client.run(_peak_rss)
        batch = Batch(client, out, {"rings": 1, "html": True})
        run_batch(batch, [folder])
        wall = time.perf_counter() - started
        peaks = client.run(_peak_rss)
    rows = batch.finished_rows()
    return {
        "workers": workers,
        "cluster_start_seconds": started - began,
        "wall": wall,
        "rows": rows,
        "baseline_rss": sorted(baseline.values()),
        "peak_rss": sorted(peaks.values()),
    }


def _folder_bytes(folder: Path) -> int:
    return sum(p.stat().st_size for p in folder.rglob("*") if p.is_file())


def data_moved(rows: list[dict], paths: list[Path]) -> dict:
    row = rows[0]
    arguments = (row["file"], row["content_hash"], row["output"], {"rings": 1, "html": True})
    return {
        "task_arguments_bytes": len(pickle.dumps(arguments)),
        "row_bytes_mean": statistics.mean(len(pickle.dumps(r)) for r in rows),
        "mesh_read_bytes_mean": statistics.mean(p.stat().st_size for p in paths),
        "output_written_bytes_mean": statistics.mean(
            _folder_bytes(Path(r["output"])) for r in rows
        ),
    }


def projection(seconds_per_part: float, overhead: float, written_bytes: float) -> list[dict]:
    per_part = seconds_per_part + max(overhead, 0.0)
    table = []
    for workers in PROJECTED_WORKERS:
        rate = workers / per_part
        bound = 1.0 / SCHEDULER_SECONDS_PER_TASK
        table.append(
            {
                "workers": workers,
                "parts_per_minute": round(60 * min(rate, bound), 1),
                "scheduler_busy_share": round(rate * SCHEDULER_SECONDS_PER_TASK, 4),
                "output_written_MB_per_second": round(min(rate, bound) * written_bytes / 1e6, 1),
            }
        )
    return table


def summarise(name: str, run: dict, parts: int) -> dict:
    rows = run["rows"]
    ok = sum(r["status"] == "ok" for r in rows)
    entry = {
        "parts": parts,
        "ok": ok,
        "wall_seconds": round(run["wall"], 2),
        "parts_per_minute": round(60 * parts / run["wall"], 2),
        "worker_seconds_per_part_mean": round(statistics.mean(r["time_total"] for r in rows), 3),
        "peak_rss_per_worker_bytes": run["peak_rss"],
    }
    if "baseline_rss" in run:
        entry["baseline_rss_per_worker_bytes"] = run["baseline_rss"]
        entry["cluster_start_seconds"] = round(run["cluster_start_seconds"], 2)
    return {name: entry}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--parts", type=int, default=20)
    parser.add_argument("--min", type=int, default=50_000, dest="low")
    parser.add_argument("--max", type=int, default=150_000, dest="high")
    parser.add_argument("--loop-child", nargs=2, type=Path, help=argparse.SUPPRESS)
    add_json_out(parser)
    args = parser.parse_args(argv)
    if args.loop_child:
        print(json.dumps(loop_child(*args.loop_child)))
        return 0
    info = machine_info()
    work = Path(tempfile.mkdtemp(prefix="curvhist-bench-batch-"))
    try:
        paths = make_parts(work / "in", args.parts, args.low, args.high)
        loop = run_loop(work / "in", work / "loop")
        dask_1 = run_dask(work / "in", work / "dask1", 1)
        dask_2 = run_dask(work / "in", work / "dask2", 2)
        moved = data_moved(dask_2["rows"], paths)
    finally:
        results = {}
        shutil.rmtree(work, ignore_errors=True)
    for name, run in (("loop", loop), ("dask_1", dask_1), ("dask_2", dask_2)):
        results.update(summarise(name, run, args.parts))
    overhead = (dask_1["wall"] - loop["wall"]) / args.parts
    single_core = statistics.mean(r["time_total"] for r in dask_2["rows"])
    document = {
        "machine": info,
        "load_average_at_end": [round(x, 2) for x in os.getloadavg()],
        "parts": args.parts,
        "triangles": [args.low, args.high],
        "results": results,
        "overhead_per_part_seconds": round(overhead, 3),
        "overhead_share_of_loop_part": round(overhead / (loop["wall"] / args.parts), 4),
        "overhead_outside_task_per_part_seconds": round(
            (dask_1["wall"] - sum(r["time_total"] for r in dask_1["rows"])) / args.parts, 3
        ),
        "data_moved_per_part": moved,
        "projection": projection(single_core, overhead, moved["output_written_bytes_mean"]),
    }
    emit(document, args.json_out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
