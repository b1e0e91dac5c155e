"""How fast the topology build answers Ctrl-C, in-process, on a mesh file (default: 1M
triangles of the noisy flange, as ``profile_analyze.py`` makes them).

For each delay in ``--fractions`` of the build's measured length, a fresh mesh is loaded, a
timer thread sends SIGINT to the process that far into ``mesh.topology`` (the core's
``Topology::try_build``, with the GIL released), and the script records the seconds from the
signal to the ``KeyboardInterrupt``. Without checks inside the build's loops the answer
waits for the end of the current phase. Prints one JSON document.

Run::

    .venv/bin/python bench/bench_topology_cancel.py --mesh /tmp/mesh_1m.ply
"""

from __future__ import annotations

import argparse
import os
import signal
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def build_seconds(load, mesh_path: str, runs: int = 3) -> float:
    best = float("inf")
    for _ in range(runs):
        mesh = load(mesh_path)
        start = time.perf_counter()
        mesh.topology  # noqa: B018 - builds it
        best = min(best, time.perf_counter() - start)
    return best


def one_interrupt(load, mesh_path: str, delay: float) -> dict:
    mesh = load(mesh_path)
    sent = []

    def send():
        sent.append(time.perf_counter())
        os.kill(os.getpid(), signal.SIGINT)

    timer = threading.Timer(delay, send)
    start = time.perf_counter()
    timer.start()
    try:
        mesh.topology  # noqa: B018
        answered, finished = time.perf_counter(), True
        timer.cancel()
    except KeyboardInterrupt:
        answered, finished = time.perf_counter(), False
    timer.join()
    latency = answered - sent[0] if sent and not finished else None
    return {
        "delay": delay,
        "finished_first": finished,
        "latency": latency,
        "build_wall": answered - start,
    }


def main(argv: list[str] | None = None) -> int:
    sys.path.insert(0, str(HERE))
    from _common import add_json_out, emit, machine_info, shared_data

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mesh", help="mesh file (default: 1M triangles of the flange)")
    parser.add_argument("--fractions", default="0.2,0.4,0.6,0.8")
    parser.add_argument("--repeats", type=int, default=2)
    add_json_out(parser)
    args = parser.parse_args(argv)

    import warnings

    import curvhist

    warnings.simplefilter("ignore")
    with tempfile.TemporaryDirectory() as tmp:
        mesh_path = args.mesh
        if mesh_path is None:
            from profile_analyze import generate

            mesh_path = str(Path(tmp) / "mesh.ply")
            source = shared_data("synthetic") / "flange.noise0.15.ply"
            generate(source, 1_000_000, Path(mesh_path))
        seconds = build_seconds(curvhist.load, mesh_path)
        runs = [
            one_interrupt(curvhist.load, mesh_path, float(f) * seconds)
            for f in args.fractions.split(",")
            for _ in range(args.repeats)
        ]
    latencies = [r["latency"] for r in runs if r["latency"] is not None]
    emit(
        {
            "machine": machine_info(),
            "mesh": mesh_path,
            "build_seconds_best": seconds,
            "runs": runs,
            "latency_median": statistics.median(latencies) if latencies else None,
            "latency_max": max(latencies) if latencies else None,
            "load_average_at_end": [round(x, 2) for x in os.getloadavg()],
        },
        args.json_out,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
