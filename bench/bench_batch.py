"""Throughput of ``curvhist batch`` on Dask: parts per minute with 1 and 2 local workers, the
engine's overhead per part against a plain loop in one process, peak memory per worker, and a
projection of the throughput on more workers.

The parts are noisy tori (``bench_pipeline.noisy_torus``, noise 0.05 mean edge lengths, one
seed per part) of ``--min``..``--max`` triangles, spread evenly, written as binary PLY. Each
part runs what ``curvhist analyze`` writes (report.json, report.html, curvature.npz,
histograms.png, labels.npy, segments.ply) through :func:`curvhist.batching.process_part`, in:

* ``loop``: a plain loop in one interpreter (started once, warmed up like a worker) with
  ``RAYON_NUM_THREADS`` = the cores (what the worker of a one-worker LocalCluster gets);
* ``dask_1``, ``dask_2``: a LocalCluster of 1 and 2 worker processes (one Dask thread each,
  rayon threads = cores / workers, started once; their start is reported apart), timed from
  the first submission to the last row; the final summary rewrite is timed apart
  (``summary_write_seconds``: once per batch, not per part).

The machine may be shared with other work, so the three run **interleaved**: the parts are
dealt into ``--rounds`` rounds (every round spans the sizes), and each round runs the loop,
dask_1 and dask_2 on its parts, in an order that rotates from round to round. Ratios are taken
within rounds (``overhead_share_per_round``, their median); the CPU seconds of the processes
that do the parts (``cpu_seconds_per_part``: the loop's interpreter; the workers, from their
``getrusage``) depend much less on the load than wall times do, and their ratio
(``cpu_overhead_share``) shows work the engine adds inside the worker. The load average is
recorded at the start and end.

``overhead_per_part`` = (wall of dask_1 - wall of the loop) / parts, also as a share of the
loop's seconds per part; ``overhead_outside_task_per_part`` = (wall of dask_1 - the worker's
seconds in the parts) / parts: scheduling, transfer and the client's hashing, without any
slowdown inside the task. Peak memory per worker is the worker process's ``ru_maxrss`` after
all rounds (``baseline_rss``: after the start and warm-up, before any part).
``data_moved_per_part``: the pickled task arguments and returned row (client <-> worker), the
mesh read (by the client to hash it, by the worker to analyse it) and the output folder
written. ``projection``: parts per minute on W workers of one dedicated core each, from the
measured CPU seconds per part of a one-core worker (dask_2's ``cpu_seconds_per_part``: on a
shared machine its wall seconds measure the load, not the part) plus the measured engine
overhead outside the task, bounded by the serial work per part in the client and the scheduler
(the client's content hash, measured, and about 1 ms per task in Dask's scheduler,
distributed's documentation).

Run (prints one JSON document)::

    .venv/bin/python bench/bench_batch.py --parts 100 --json-out bench/results/batch.json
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
PROJECTED_WORKERS = (1, 2, 4, 8, 16, 32, 64, 128, 256, 512)
OPTIONS = {"rings": 1, "html": True}
ENGINES = ("loop", "dask_1", "dask_2")


def make_parts(folder: Path, count: int, low: int, high: int, rounds: int) -> list[list[Path]]:
    """``count`` tori of ``low``..``high`` triangles dealt into ``rounds`` folders (part i to
    round i mod rounds, so that every round spans the sizes); returns the paths by round."""
    by_round: list[list[Path]] = [[] for _ in range(rounds)]
    for index, triangles in enumerate(np.linspace(low, high, count).round().astype(int)):
        round_folder = folder / f"round{index % rounds}"
        round_folder.mkdir(parents=True, exist_ok=True)
        vertices, faces, *_ = noisy_torus(int(triangles), 0.05, seed=index)
        path = round_folder / f"torus{index:03d}.ply"
        write_binary_ply(path, vertices, faces)
        by_round[index % rounds].append(path)
    return by_round


def _peak_rss() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def _cpu_seconds() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


# ---- the plain loop ---------------------------------------------------------------------------


def loop_server() -> None:
    """The loop's interpreter: warm up as a worker does, then one folder per input line."""
    from curvhist.batching.part import warm_up

    warm_up()
    print(json.dumps({"baseline_rss": _peak_rss()}), flush=True)
    for line in sys.stdin:
        command = json.loads(line)
        print(json.dumps(loop_run(Path(command["folder"]), Path(command["out"]))), flush=True)


def loop_run(folder: Path, out: Path) -> dict:
    """Hash and process every part of ``folder``, one after the other, in this interpreter."""
    from curvhist.batching import process_part
    from curvhist.batching.inputs import content_hash, expand_inputs, part_folder_name

    cpu, began, hashing = _cpu_seconds(), time.perf_counter(), 0.0
    rows = []
    for path in expand_inputs([folder]):
        start = time.perf_counter()
        digest = content_hash(path)
        hashing += time.perf_counter() - start
        target = out / "parts" / part_folder_name(path, digest)
        rows.append(process_part(str(path), digest, str(target), OPTIONS))
    return {
        "wall": time.perf_counter() - began,
        "cpu": _cpu_seconds() - cpu,
        "hash_seconds": hashing,
        "rows": rows,
        "peak_rss": _peak_rss(),
    }


class LoopRunner:
    def __init__(self):
        env = {**os.environ, "RAYON_NUM_THREADS": str(os.cpu_count() or 1)}
        command = [sys.executable, __file__, "--loop-server"]
        self.process = subprocess.Popen(
            command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env
        )
        self.baseline_rss = [json.loads(self.process.stdout.readline())["baseline_rss"]]

    def run(self, folder: Path, out: Path) -> dict:
        self.process.stdin.write(json.dumps({"folder": str(folder), "out": str(out)}) + "\n")
        self.process.stdin.flush()
        result = json.loads(self.process.stdout.readline())
        self.peak_rss = [result["peak_rss"]]
        return result

    def close(self) -> None:
        self.process.stdin.close()
        self.process.wait(timeout=60)


# ---- the engine -------------------------------------------------------------------------------


class DaskRunner:
    def __init__(self, workers: int):
        from curvhist.batching.engine import dask_client

        began = time.perf_counter()
        self.context = dask_client(workers)
        self.client = self.context.__enter__()
        self.start_seconds = time.perf_counter() - began
        self.workers = workers
        self.baseline_rss = sorted(self.client.run(_peak_rss).values())
        self.config = self.client.run(_worker_settings)

    def run(self, folder: Path, out: Path) -> dict:
        from curvhist.batching.engine import Batch
        from curvhist.batching.inputs import expand_inputs

        cpu = sum(self.client.run(_cpu_seconds).values())
        began = time.perf_counter()
        batch = Batch(self.client, out, OPTIONS)
        for path in expand_inputs([folder]):
            batch.submit(path)
        while batch.pending:
            batch.collect(0.2)
            batch.write(force=False)
        wall = time.perf_counter() - began
        batch.write()
        summary = time.perf_counter() - began - wall
        self.peak_rss = sorted(self.client.run(_peak_rss).values())
        return {
            "wall": wall,
            "cpu": sum(self.client.run(_cpu_seconds).values()) - cpu,
            "summary_write_seconds": summary,
            "rows": batch.finished_rows(),
        }

    def close(self) -> None:
        self.context.__exit__(None, None, None)


def _worker_settings() -> dict:
    import dask

    return {
        "profile": dask.config.get("distributed.worker.profile.enabled"),
        "RAYON_NUM_THREADS": os.environ.get("RAYON_NUM_THREADS"),
        "MALLOC_TRIM_THRESHOLD_": os.environ.get("MALLOC_TRIM_THRESHOLD_"),
    }


# ---- figures ----------------------------------------------------------------------------------


def _folder_bytes(folder: Path) -> int:
    return sum(p.stat().st_size for p in folder.rglob("*") if p.is_file())


def data_moved(rows: list[dict]) -> dict:
    row = rows[0]
    arguments = (row["file"], row["content_hash"], row["output"], OPTIONS)
    return {
        "task_arguments_bytes": len(pickle.dumps(arguments)),
        "row_bytes_mean": statistics.mean(len(pickle.dumps(r)) for r in rows),
        "mesh_read_bytes_mean": statistics.mean(Path(r["file"]).stat().st_size for r in rows),
        "output_written_bytes_mean": statistics.mean(
            _folder_bytes(Path(r["output"])) for r in rows
        ),
    }


def projection(seconds_per_part: float, overhead: float, serial: float, moved: dict) -> list:
    """Parts per minute on W single-core workers: W / (part + overhead), at most 1 / serial
    (the client's and the scheduler's seconds per part, which do not spread over workers)."""
    per_part = seconds_per_part + max(overhead, 0.0)
    table = []
    for workers in PROJECTED_WORKERS:
        rate = min(workers / per_part, 1.0 / serial)
        table.append(
            {
                "workers": workers,
                "parts_per_minute": round(60 * rate, 1),
                "client_and_scheduler_busy_share": round(rate * serial, 3),
                "mesh_read_MB_per_second": round(2 * rate * moved["mesh_read_bytes_mean"] / 1e6, 1),
                "output_written_MB_per_second": round(
                    rate * moved["output_written_bytes_mean"] / 1e6, 1
                ),
            }
        )
    return table


def engine_figures(runs: list[dict], runner, parts: int) -> dict:
    rows = [row for run in runs for row in run["rows"]]
    wall = sum(run["wall"] for run in runs)
    entry = {
        "parts": parts,
        "ok": sum(r["status"] == "ok" for r in rows),
        "wall_seconds": round(wall, 2),
        "parts_per_minute": round(60 * parts / wall, 2),
        "worker_seconds_per_part_mean": round(statistics.mean(r["time_total"] for r in rows), 3),
        "cpu_seconds_per_part": round(sum(run["cpu"] for run in runs) / parts, 3),
        "peak_rss_per_worker_bytes": runner.peak_rss,
        "baseline_rss_per_worker_bytes": runner.baseline_rss,
    }
    if isinstance(runner, DaskRunner):
        entry["cluster_start_seconds"] = round(runner.start_seconds, 2)
        entry["summary_write_seconds"] = [round(run["summary_write_seconds"], 3) for run in runs]
        entry["worker_settings"] = sorted(runner.config.values(), key=str)[0]
    return entry


def overheads(runs: dict, parts: int) -> dict:
    loop, dask_1 = runs["loop"], runs["dask_1"]
    loop_wall = sum(run["wall"] for run in loop)
    dask_wall = sum(run["wall"] for run in dask_1)
    task_seconds = sum(row["time_total"] for run in dask_1 for row in run["rows"])
    per_round = [d["wall"] / max(1, len(d["rows"])) for d in dask_1]
    per_round_loop = [lp["wall"] / max(1, len(lp["rows"])) for lp in loop]
    shares = [d / lp - 1 for d, lp in zip(per_round, per_round_loop)]
    overhead = (dask_wall - loop_wall) / parts
    return {
        "overhead_per_part_seconds": round(overhead, 4),
        "overhead_share_of_loop_part": round(overhead / (loop_wall / parts), 4),
        "overhead_share_per_round": [round(s, 4) for s in shares],
        "overhead_share_median_of_rounds": round(statistics.median(shares), 4),
        "overhead_outside_task_per_part_seconds": round((dask_wall - task_seconds) / parts, 4),
        "cpu_overhead_share": round(
            sum(r["cpu"] for r in dask_1) / sum(r["cpu"] for r in loop) - 1, 4
        ),
        "client_hash_seconds_per_part": round(sum(r["hash_seconds"] for r in loop) / parts, 4),
    }


def run_rounds(by_round: list[list[Path]], work: Path) -> tuple[dict, dict]:
    runners = {"loop": LoopRunner(), "dask_1": DaskRunner(1), "dask_2": DaskRunner(2)}
    runs: dict[str, list[dict]] = {name: [] for name in ENGINES}
    try:
        for index, paths in enumerate(by_round):
            order = ENGINES[index % 3 :] + ENGINES[: index % 3]
            for name in order:
                out = work / f"{name}-round{index}"
                runs[name].append(runners[name].run(paths[0].parent, out))
                print(f"round {index} {name}: {runs[name][-1]['wall']:.1f} s", file=sys.stderr)
    finally:
        for runner in runners.values():
            runner.close()
    return runs, runners


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--parts", type=int, default=100)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--min", type=int, default=50_000, dest="low")
    parser.add_argument("--max", type=int, default=200_000, dest="high")
    parser.add_argument("--loop-server", action="store_true", help=argparse.SUPPRESS)
    add_json_out(parser)
    args = parser.parse_args(argv)
    if args.loop_server:
        loop_server()
        return 0
    info = machine_info()
    work = Path(tempfile.mkdtemp(prefix="curvhist-bench-batch-"))
    try:
        by_round = make_parts(work / "in", args.parts, args.low, args.high, args.rounds)
        runs, runners = run_rounds(by_round, work)
        moved = data_moved(runs["dask_2"][0]["rows"])
    finally:
        shutil.rmtree(work, ignore_errors=True)
    results = {name: engine_figures(runs[name], runners[name], args.parts) for name in ENGINES}
    figures = overheads(runs, args.parts)
    single_core = results["dask_2"]["cpu_seconds_per_part"]
    serial = figures["client_hash_seconds_per_part"] + SCHEDULER_SECONDS_PER_TASK
    outside = figures["overhead_outside_task_per_part_seconds"]
    document = {
        "machine": info,
        "load_average_at_end": [round(x, 2) for x in os.getloadavg()],
        "parts": args.parts,
        "rounds": args.rounds,
        "triangles": [args.low, args.high],
        "results": results,
        **figures,
        "two_worker_speedup": round(
            results["dask_2"]["parts_per_minute"] / results["dask_1"]["parts_per_minute"], 3
        ),
        "serial_seconds_per_part": round(serial, 4),
        "serial_fraction_per_part": round(serial / single_core, 5),
        "data_moved_per_part": moved,
        "projection": projection(single_core, outside, serial, moved),
    }
    emit(document, args.json_out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
