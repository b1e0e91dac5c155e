"""How fast ``curvhist analyze`` answers Ctrl-C, stage by stage, on a noisy torus.

The mesh is :func:`bench_pipeline.noisy_torus` (1M triangles by default, noise 0.05 mean edge
lengths) written as binary PLY. ``curvhist analyze`` runs in a child interpreter whose
pipeline stopwatch announces each stage on standard output (the one change to the command,
made by :data:`DRIVER`); a first run without a signal measures the stages. Then, for every
stage and every fraction of its measured length in ``--fractions``, a fresh run gets SIGINT
that far into the stage, and the script records

* ``latency``: seconds from the signal to the child's exit,
* the stage that was running when the signal was sent,
* whether the child said one line, ``curvhist: interrupted``, exited 130 and left no output
  folder (nor a staging folder beside it): outcome "interrupted"; or, the signal coming after
  the output folder was swapped in (which ends the run), exited 0 with the whole folder:
  "finished"; anything else is "undefined". Latencies are of the interrupted runs.

Run (prints one JSON document)::

    .venv/bin/python bench/bench_cancel.py --triangles 1m --json-out bench/results/cancel.json

The test ``tests/test_cli_conventions.py::test_ctrl_c_in_every_stage_of_analyze`` uses
:func:`interrupt` on a smaller torus.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import add_json_out, emit, machine_info
from bench_pipeline import noisy_torus, parse_size, write_binary_ply

#: The child: ``curvhist analyze ARGS`` with each pipeline stage announced on stdout as
#: ``stage NAME`` (a stage run twice is announced twice).
DRIVER = """
import sys
import curvhist.pipeline as pipeline
from curvhist.cli import main

timed = pipeline._Stopwatch.run

def announced(self, stage, function, *args, **kwargs):
    print("stage", stage, flush=True)
    return timed(self, stage, function, *args, **kwargs)

pipeline._Stopwatch.run = announced
sys.argv = ["curvhist", *sys.argv[1:]]
sys.exit(main())  # as the console script calls it
"""


def write_torus(path: Path, triangles: int, seed: int = 0) -> Path:
    """A noisy torus of about ``triangles`` faces as binary PLY at ``path``."""
    vertices, faces = noisy_torus(triangles, 0.05, seed=seed)[:2]
    write_binary_ply(path, vertices, faces)
    return path


def _start(mesh: Path, out: Path, extra: tuple[str, ...]) -> subprocess.Popen:
    command = [sys.executable, "-c", DRIVER, "analyze", str(mesh), "-o", str(out), "-q", *extra]
    return subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, bufsize=1
    )


def stage_times(mesh: Path, folder: Path, extra: tuple[str, ...] = ()) -> list[tuple[str, float]]:
    """One uninterrupted run: ``[(stage, seconds from its start to the next stage's)]`` (the
    last stage runs to the child's exit, report writing included)."""
    out = folder / "full"
    marks = []
    with _start(mesh, out, extra) as child:
        for line in child.stdout:
            if line.startswith("stage "):
                marks.append((line.split()[1], time.perf_counter()))
        child.wait()
        end = time.perf_counter()
        if child.returncode != 0:
            raise RuntimeError(f"analyze failed: {child.stderr.read()}")
    return [
        (name, (marks[i + 1][1] if i + 1 < len(marks) else end) - at)
        for i, (name, at) in enumerate(marks)
    ]


def interrupt(
    mesh: Path, out: Path, occurrence: int, delay: float, extra: tuple[str, ...] = ()
) -> dict:
    """Run analyze, send SIGINT ``delay`` seconds after the ``occurrence``-th stage
    announcement (0-based, counting every stage), and describe the answer."""
    with _start(mesh, out, extra) as child:
        return _answer(child, out, occurrence, delay)


def _answer(child: subprocess.Popen, out: Path, occurrence: int, delay: float) -> dict:
    try:
        seen = []
        for line in child.stdout:
            if line.startswith("stage "):
                seen.append(line.split()[1])
                if len(seen) == occurrence + 1:
                    break
        else:
            child.wait(timeout=60)
            return {"stage": None, "finished_before_signal": True}
        time.sleep(delay)
        sent = time.perf_counter()
        child.send_signal(signal.SIGINT)
        rest = child.stdout.read()
        child.wait(timeout=120)
        latency = time.perf_counter() - sent
        stderr = child.stderr.read()
    finally:
        child.kill()
        child.wait()
    seen += [line.split()[1] for line in rest.splitlines() if line.startswith("stage ")]
    leftovers = sorted(p.name for p in out.parent.iterdir())  # out has a folder of its own
    answer = {
        "stage": seen[occurrence],
        "delay": round(delay, 3),
        "latency": round(latency, 3),
        "returncode": child.returncode,
        "stderr": stderr.strip(),
        "leftovers": leftovers,
    }
    return {**answer, "outcome": outcome(answer, out)}


def outcome(answer: dict, out: Path) -> str:
    """'interrupted' (exit 130, the one line, nothing left), 'finished' (exit 0 with the whole
    folder: the signal came after the swap, which ends the run) or 'undefined'."""
    if answer["returncode"] == 130:
        clean = answer["stderr"] == "curvhist: interrupted" and answer["leftovers"] == []
        return "interrupted" if clean else "undefined"
    if answer["returncode"] == 0 and answer["leftovers"] == [out.name]:
        marker = out / ".curvhist"
        files = json.loads(marker.read_text())["files"] if marker.exists() else None
        if files is not None and sorted(files + [marker.name]) == sorted(os.listdir(out)):
            return "finished"
    return "undefined"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--triangles", type=parse_size, default=1_000_000)
    parser.add_argument("--fractions", default="0.1,0.5,0.9")
    parser.add_argument("--min-stage", type=float, default=0.05, help="skip shorter stages")
    add_json_out(parser)
    args = parser.parse_args(argv)
    fractions = [float(f) for f in args.fractions.split(",")]
    machine = machine_info()  # the load when the runs start
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        mesh = write_torus(folder / "torus.ply", args.triangles)
        stages = stage_times(mesh, folder)
        runs = []
        for occurrence, (_, seconds) in enumerate(stages):
            if seconds < args.min_stage:
                continue
            for fraction in fractions:
                out = folder / f"run{len(runs)}" / "out"
                out.parent.mkdir()
                run = interrupt(mesh, out, occurrence, fraction * seconds)
                run.update(fraction=fraction, stage_seconds=round(seconds, 3))
                runs.append(run)
                print(run, file=sys.stderr, flush=True)
    latencies = [r["latency"] for r in runs if r.get("outcome") == "interrupted"]
    outcomes = [r.get("outcome", "finished before the signal") for r in runs]
    emit(
        {
            "benchmark": "cancel",
            "machine": machine,
            "triangles": args.triangles,
            "stages": [{"stage": n, "seconds": round(s, 3)} for n, s in stages],
            "runs": runs,
            "outcomes": {name: outcomes.count(name) for name in sorted(set(outcomes))},
            "latency_median": round(statistics.median(latencies), 3),
            "latency_max": max(latencies),
            "load_average_at_end": [round(x, 2) for x in os.getloadavg()],
        },
        args.json_out,
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
