"""Speed of the whole segmentation, refinement included, stage by stage: a tiled noisy part at
100K, 1M and 3.4M triangles and a noisy torus of 1M triangles (one primitive: the merge's worst
case). Prints one JSON document.

Meshes: copies of ``../shared/data/synthetic/PART.VARIANT.ply`` side by side (default the
flange at noise 0.15 mean edge lengths, as ``profile_analyze.py``), and
``bench_pipeline.noisy_torus(1_000_000, 0.05)``; each written once as binary PLY.

Every run is a fresh interpreter (the child below): it loads the mesh, builds its topology
(timed apart, ``topology_s``), then runs the segmentation exactly as ``curvhist.segment(mesh)``
does (``curvhist._core.segment`` with the defaults, ``refine="fit"``; called directly for the
binding's step timers) and records its wall and CPU seconds (all threads: ``cpu_per_wall``
near 2 means both cores busy) and the refinement's step timers (``refine_seconds``: first
fits, boundary, split, merge). The proposal (curvature, scale choice, histogram recursion,
hand-back, crease cut) is the rest of the call. A second call with ``refine="none"``
(``histogram_only_s``) is the histogram segmentation alone; the crease cut's share is
estimated as the proposal minus that. ``--base PYTHON`` (another worktree's
``.venv/bin/python``) runs that build too, interleaved run by run with this one, so that both
see the same machine load; a base without the step timers reports the total only. Labels are
compared between the builds (``labels_equal``). A build whose core reports its stage clocks
(``stage_seconds``: scale, surface, root node, subtrees, hand-back, table, refinement; wall
and CPU each) gets ``stage_wall_s``, ``stage_cpu_per_wall`` and ``share`` from them instead
of the estimate above. ``peak_rss_mb``: the child's peak resident memory after the call
(the mesh and its topology included).

``--interrupt`` adds the Ctrl-C latency inside the merge on the torus: a first run measures
where the merge starts and how long it takes, then fresh runs get SIGINT at 10%, 30% and 50%
of it; ``answer_s`` is signal to ``KeyboardInterrupt`` in the child (the core returned
``Cancelled``), ``exit_s`` signal to process exit; ``interrupted`` false: the run ended
before the signal (under a changing load a run can be faster than the first).

Run::

    .venv/bin/python bench/bench_segment_speed.py --base ../wt-merge-base/.venv/bin/python \\
        --interrupt --json-out bench/results/bench_segment_speed.json
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent

CHILD = r"""
import hashlib, json, resource, sys, time, warnings
import numpy as np
import curvhist
from curvhist import _core

def cpu():
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    mesh = curvhist.load(sys.argv[1])
start, c0 = time.perf_counter(), cpu()
mesh.topology
topology_s = time.perf_counter() - start
start, c0 = time.perf_counter(), cpu()
out = _core.segment(mesh._core, refine="fit")
wall, cpu_s = time.perf_counter() - start, cpu() - c0
peak_rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
labels = np.ascontiguousarray(out["labels"], dtype=np.int64)
start = time.perf_counter()
_core.segment(mesh._core, refine="none")
histogram_only_s = time.perf_counter() - start
print(json.dumps({
    "histogram_only_s": histogram_only_s,
    "topology_s": topology_s,
    "segment_s": wall,
    "segment_cpu_s": cpu_s,
    "refine_seconds": out.get("refine_seconds"),
    "stage_seconds": out.get("stage_seconds"),
    "peak_rss_mb": peak_rss_mb,
    "regions": int(labels.max()) + 1 if len(labels) else 0,
    "merges": out.get("refine_merges"),
    "splits": out.get("refine_splits"),
    "labels_sha1": hashlib.sha1(labels.tobytes()).hexdigest(),
}))
"""


INTERRUPTED_CHILD = r"""
import json, sys, time
import curvhist
from curvhist import _core

mesh = curvhist.load(sys.argv[1])
mesh.topology
print("ready", flush=True)
start = time.perf_counter()
try:
    out = _core.segment(mesh._core, refine="fit")
    total = time.perf_counter() - start
    print(json.dumps({"total": total, "steps": out["refine_seconds"]}), flush=True)
except KeyboardInterrupt:
    print("interrupted", flush=True)
    sys.exit(130)
"""


def interrupt_merge(mesh: Path, log) -> dict:
    """Ctrl-C latency at 10/30/50% of the merge (see the module docstring)."""

    def start() -> subprocess.Popen:
        child = subprocess.Popen(
            [sys.executable, "-c", INTERRUPTED_CHILD, str(mesh)], stdout=subprocess.PIPE, text=True
        )
        if child.stdout.readline().strip() != "ready":
            raise RuntimeError("interrupt child did not start")
        return child

    child = start()
    first = json.loads(child.stdout.readline())
    child.wait()
    merge = first["steps"]["merge"]
    merge_start = first["total"] - merge
    runs = []
    for fraction in (0.1, 0.3, 0.5):
        log(f"[interrupt] at {fraction:.0%} of the merge")
        child = start()
        time.sleep(merge_start + fraction * merge)
        sent = time.perf_counter()
        child.send_signal(signal.SIGINT)
        said = child.stdout.readline().strip()
        answered = time.perf_counter() - sent
        child.wait()
        runs.append(
            {
                "fraction_of_merge": fraction,
                "answer_s": answered,
                "exit_s": time.perf_counter() - sent,
                "interrupted": said == "interrupted",
                "exit_code": child.returncode,
            }
        )
    return {"uninterrupted": first, "merge_start_s": merge_start, "runs": runs}


def write_tiled(source: Path, triangles: int, target: Path) -> int:
    """Copies of ``source`` side by side, at least ``triangles`` faces, as binary PLY."""
    import curvhist
    from bench_pipeline import write_binary_ply
    from bench_segmentation import repeated

    mesh = repeated(curvhist.load(source), triangles)
    write_binary_ply(target, mesh.vertices, mesh.faces)
    return int(mesh.face_count)


def write_torus(triangles: int, noise: float, target: Path) -> int:
    from bench_pipeline import noisy_torus, write_binary_ply

    vertices, faces, *_ = noisy_torus(triangles, noise)
    write_binary_ply(target, vertices, faces)
    return len(faces)


def run(python: str, mesh: Path) -> dict:
    done = subprocess.run([python, "-c", CHILD, str(mesh)], capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{python} on {mesh.name} failed:\n{done.stderr[-3000:]}")
    result = json.loads(done.stdout.strip().splitlines()[-1])
    result["cpu_per_wall"] = result["segment_cpu_s"] / result["segment_s"]
    steps = result.get("refine_seconds")
    stages = result.pop("stage_seconds", None)
    if stages:
        # The core's own stage clocks: [wall, CPU] each; the refinement split into its steps,
        # its final region table the rest of its call.
        refine_wall = stages["refine"][0]
        parts = {name: wall for name, (wall, _) in stages.items() if name != "refine"}
        parts.update(steps or {})
        parts["refine_table"] = max(refine_wall - sum((steps or {}).values()), 0.0)
        parts["outside_stages"] = result["segment_s"] - sum(w for w, _ in stages.values())
        result["stage_wall_s"] = parts
        result["stage_cpu_s"] = {name: cpu for name, (_, cpu) in stages.items()}
        result["stage_cpu_per_wall"] = {
            name: (cpu / wall if wall > 0 else None) for name, (wall, cpu) in stages.items()
        }
        result["share"] = {name: seconds / result["segment_s"] for name, seconds in parts.items()}
    elif steps:
        refine = sum(steps.values())
        result["proposal_s"] = result["segment_s"] - refine
        # The proposal of refine="fit" is the histogram-only segmentation plus its crease cut
        # of every region (and hand-back differences): estimated as the difference.
        crease = max(result["proposal_s"] - result["histogram_only_s"], 0.0)
        parts = {"histogram": result["proposal_s"] - crease, "crease_cut": crease, **steps}
        result["share"] = {name: seconds / result["segment_s"] for name, seconds in parts.items()}
    return result


def median_run(runs: list[dict]) -> dict:
    ordered = sorted(runs, key=lambda r: r["segment_s"])
    middle = dict(ordered[len(ordered) // 2])
    middle["segment_s_all"] = [round(r["segment_s"], 3) for r in runs]
    return middle


def profile(name: str, mesh: Path, triangles: int, versions: dict, runs: int, log) -> dict:
    results: dict[str, list] = {v: [] for v in versions}
    load = []
    for attempt in range(runs):
        for version, python in versions.items():
            log(f"[{name}] {version} run {attempt + 1}/{runs}")
            load.append(round(os.getloadavg()[0], 2))
            results[version].append(run(python, mesh))
    entry = {"triangles": triangles, "load_average_at_runs": load}
    for version in versions:
        entry[version] = median_run(results[version])
    if "base" in versions:
        entry["ratio_new_over_base"] = entry["new"]["segment_s"] / entry["base"]["segment_s"]
        # Under load the CPU seconds (all threads) are steadier than the wall.
        entry["cpu_ratio_new_over_base"] = (
            entry["new"]["segment_cpu_s"] / entry["base"]["segment_cpu_s"]
        )
        entry["peak_ratio_new_over_base"] = (
            entry["new"]["peak_rss_mb"] / entry["base"]["peak_rss_mb"]
        )
        entry["labels_equal"] = entry["new"]["labels_sha1"] == entry["base"]["labels_sha1"]
    return entry


def main(argv: list[str] | None = None) -> int:
    sys.path.insert(0, str(HERE))
    from _common import add_json_out, emit, machine_info, shared_data
    from bench_pipeline import parse_size

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="100k,1m,3.4m")
    parser.add_argument("--part", default="flange")
    parser.add_argument("--variant", default="noise0.15")
    parser.add_argument("--torus", default="1m", help="torus triangles ('0': no torus)")
    parser.add_argument("--torus-noise", type=float, default=0.05)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--base", help="python of another build, run interleaved")
    parser.add_argument("--interrupt", action="store_true", help="Ctrl-C latency in the merge")
    parser.add_argument("--data", default=str(shared_data("synthetic")))
    add_json_out(parser)
    args = parser.parse_args(argv)

    def log(message: str) -> None:
        print(f"{time.strftime('%H:%M:%S')} {message}", file=sys.stderr, flush=True)

    versions = {"new": sys.executable}
    if args.base:
        versions["base"] = args.base
    report = {"machine": machine_info(), "runs": args.runs, "cases": {}}
    with tempfile.TemporaryDirectory(prefix="curvhist_segspeed_") as folder:
        source = Path(args.data) / f"{args.part}.{args.variant}.ply"
        for size in [parse_size(s) for s in args.sizes.split(",") if s]:
            mesh = Path(folder) / f"{args.part}_{size}.ply"
            triangles = write_tiled(source, size, mesh)
            name = f"{args.part}.{args.variant} x{triangles}"
            report["cases"][name] = profile(name, mesh, triangles, versions, args.runs, log)
            mesh.unlink()
        torus = parse_size(args.torus)
        if torus:
            mesh = Path(folder) / "torus.ply"
            triangles = write_torus(torus, args.torus_noise, mesh)
            name = f"torus noise{args.torus_noise} x{triangles}"
            report["cases"][name] = profile(name, mesh, triangles, versions, args.runs, log)
            if args.interrupt:
                report["interrupt_merge"] = interrupt_merge(mesh, log)
    report["load_average_at_end"] = [round(x, 2) for x in os.getloadavg()]
    emit(report, args.json_out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
