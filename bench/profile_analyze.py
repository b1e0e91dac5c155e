"""Profile of ``curvhist analyze`` from process start to last file, stage by stage, at 100K, 1M
and 3.4M triangles, beside a plain numpy 1-ring curvature of the same mesh. Prints one JSON
document.

The mesh is copies of a noisy synthetic part (``../shared/data/synthetic/PART.VARIANT.ply``,
default the flange at noise 0.15 mean edge lengths) side by side, as in
``bench_segmentation.py``, so that the work per triangle is that of a real part at every size;
it is written as binary PLY (float32, ``list uchar int``) by a separate interpreter.

Every run is a fresh interpreter started by this script: ``python -c`` of the child below,
which hooks the pipeline's and the writer's stage timers (``curvhist.pipeline._Stopwatch``,
``curvhist.report.writer._Timer``) and then calls ``curvhist.cli.main(["analyze", MESH, "-o",
DIR, "-q"])``, exactly what the ``curvhist`` command does. For every stage it records the wall
seconds, the CPU seconds of the whole process (all threads; ``cpu_per_wall`` near 2 means both
cores busy) and the peak resident memory during the stage (``VmHWM`` after resetting it through
``/proc/self/clear_refs`` at the stage start; the running peak when the kernel refuses). Stages
that overlap in threads (the writes) count the CPU of both. ``process_cpu_seconds`` is the
child's whole CPU time (``RUSAGE_CHILDREN``, user + system), the figure least changed by other
work on the machine. ``startup`` is the time from just before the process was spawned to the
first stage (interpreter start and imports); ``wall_seconds`` is spawn to exit as this script
sees it (the last file is written before the process exits) and ``peak_rss_bytes`` the
process's ``VmHWM`` over the whole run.

``--base PYTHON`` (the interpreter of another worktree's ``.venv``, e.g. the session-start
commit) runs that version too, interleaved run by run with this one so that both see the same
machine load; ratios new/base are reported per stage.

The numpy reference (``numpy_curvature``) is the textbook estimator with numpy arrays only:
area-weighted vertex normals (``np.add.at``), unique edges (one sort of an integer key per edge:
numpy 2.4.6's ``np.unique(edges, axis=0)`` took 2.6 of the reference's 4.2 s at 1M here, which
made the reference look slower than a competent numpy user's), eq. 3 samples on both
directions of every edge, per-vertex least squares of Euler's formula by ``np.bincount`` and a
batched 3x3 solve; timed in its own interpreter after the analyze runs of that size.

Run::

    .venv/bin/python bench/profile_analyze.py --sizes 100k,1m,3.4m \
        --base ../wt-perf-base/.venv/bin/python --json-out bench/results/profile_analyze.json
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent

# ---- the child: one `curvhist analyze` with hooked stage timers ----------------------------

CHILD = r"""
import json, os, sys, threading, time
T0 = float(os.environ["CURVHIST_PROFILE_T0"])
FIRST = time.time() - T0
stages = {}
lock = threading.Lock()

def status(key):
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(key):
                return int(line.split()[1]) * 1024
    return None

def reset_peak():
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False

running_peak = [0]
first_stage = [None]

def timed(name, function):
    with lock:
        if first_stage[0] is None:
            first_stage[0] = time.time() - T0
        running_peak[0] = max(running_peak[0], status("VmHWM:") or 0)
        reset = reset_peak()
    wall0, cpu0 = time.perf_counter(), time.process_time()
    try:
        return function()
    finally:
        wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
        with lock:
            peak = status("VmHWM:") or 0
            running_peak[0] = max(running_peak[0], peak)
            row = stages.setdefault(name, {"wall": 0.0, "cpu": 0.0, "peak_rss_bytes": 0})
            row["wall"] += wall
            row["cpu"] += cpu
            row["peak_rss_bytes"] = max(row["peak_rss_bytes"], peak)
            row["peak_is_per_stage"] = reset

import curvhist.pipeline as pipeline
import curvhist.report.writer as writer

original_run = pipeline._Stopwatch.run
def hooked_stopwatch(self, stage, function, *args, **kwargs):
    return timed(stage, lambda: original_run(self, stage, function, *args, **kwargs))
pipeline._Stopwatch.run = hooked_stopwatch

original_timer = writer._Timer.run
def hooked_timer(self, kind, function, *args, **kwargs):
    return timed("write_" + kind, lambda: original_timer(self, kind, function, *args, **kwargs))
writer._Timer.run = hooked_timer

from curvhist.cli import main
mesh, out = sys.argv[1], sys.argv[2]
code = main(["analyze", mesh, "-o", out, "-q"])
done = time.time() - T0
report = json.load(open(os.path.join(out, "report.json")))
print(json.dumps({
    "exit": code,
    "interpreter_to_child_code": FIRST,
    "startup": first_stage[0],
    "done": done,
    "stages": stages,
    "report_timings": report.get("timings"),
    "regions": len(report.get("regions") or []),
    "peak_rss_bytes": max(running_peak[0], status("VmHWM:") or 0),
}))
"""

NUMPY_CHILD = r"""
import json, os, sys, time
sys.path.insert(0, sys.argv[2])
T0 = time.perf_counter()
import numpy as np
from profile_analyze import numpy_curvature, read_binary_ply
vertices, faces = read_binary_ply(sys.argv[1])
start = time.perf_counter()
kmin, kmax = numpy_curvature(vertices, faces)
print(json.dumps({"seconds": time.perf_counter() - start,
                  "finite": int(np.isfinite(kmin).sum())}))
"""


def numpy_curvature(vertices, faces):
    """Plain numpy 1-ring principal curvatures (eq. 3 samples, least squares of eq. 1)."""
    import numpy as np

    v = np.asarray(vertices, np.float64)
    f = np.asarray(faces, np.int64)
    face_normals = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    normals = np.zeros_like(v)
    for corner in range(3):
        np.add.at(normals, f[:, corner], face_normals)
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-300)
    edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    keys = np.sort(edges[:, 0] * len(v) + edges[:, 1])
    keys = keys[np.concatenate([[True], keys[1:] != keys[:-1]])]
    edges = np.stack(np.divmod(keys, len(v)), axis=1)
    i = np.concatenate([edges[:, 0], edges[:, 1]])
    j = np.concatenate([edges[:, 1], edges[:, 0]])
    d = v[j] - v[i]
    kn = np.einsum("ij,ij->i", d, normals[j] - normals[i]) / np.einsum("ij,ij->i", d, d)
    # tangent frame (u, w) of every vertex
    helper = np.where(np.abs(normals[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]])
    u = np.cross(normals, helper)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    w = np.cross(normals, u)
    x, y = np.einsum("ij,ij->i", d, u[i]), np.einsum("ij,ij->i", d, w[i])
    r2 = np.maximum(x * x + y * y, 1e-300)
    rows = np.stack([x * x / r2, 2 * x * y / r2, y * y / r2], axis=1)
    n = len(v)
    matrix = np.empty((n, 3, 3))
    rhs = np.empty((n, 3))
    for a in range(3):
        rhs[:, a] = np.bincount(i, rows[:, a] * kn, minlength=n)
        for b in range(3):
            matrix[:, a, b] = np.bincount(i, rows[:, a] * rows[:, b], minlength=n)
    matrix += np.eye(3) * 1e-12
    coefficients = np.linalg.solve(matrix, rhs[:, :, None])[:, :, 0]
    a, b, c = coefficients.T
    mean, radius = (a + c) / 2, np.sqrt(((a - c) / 2) ** 2 + b * b)
    return mean - radius, mean + radius


def read_binary_ply(path):
    """Vertices and faces of the PLY this script writes (float32, ``list uchar int``)."""
    import numpy as np

    data = Path(path).read_bytes()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode("ascii").splitlines()
    count = {line.split()[1]: int(line.split()[2]) for line in header if line.startswith("elem")}
    vertices = np.frombuffer(data, "<f4", count["vertex"] * 3, end).reshape(-1, 3)
    records = np.frombuffer(
        data, np.dtype([("n", "u1"), ("i", "<i4", 3)]), count["face"], end + vertices.nbytes
    )
    return vertices.astype(np.float64), records["i"].astype(np.int64)


# ---- the driver -----------------------------------------------------------------------------


def generate(source: Path, triangles: int, target: Path) -> dict:
    """Copies of ``source`` side by side (at least ``triangles`` faces) as binary PLY."""
    import numpy as np

    import curvhist
    from bench_pipeline import write_binary_ply
    from bench_segmentation import repeated

    mesh = repeated(curvhist.load(source), triangles)
    write_binary_ply(target, mesh.vertices, mesh.faces)
    return {
        "triangles": int(mesh.face_count),
        "vertices": int(mesh.vertex_count),
        "bytes": target.stat().st_size,
        "float32": True,
        "numpy": np.__version__,
    }


def spawn(python: str, arguments: list[str], env: dict | None = None) -> dict:
    """Run ``python arguments``; returns its last JSON line, the spawn-to-exit wall added."""
    env = dict(os.environ, **(env or {}))
    start = time.time()
    env["CURVHIST_PROFILE_T0"] = repr(start)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    done = subprocess.run([python, *arguments], capture_output=True, text=True, env=env)
    wall = time.time() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise RuntimeError(f"{python} {arguments[:2]} failed:\n{done.stderr[-3000:]}")
    result = json.loads(done.stdout.strip().splitlines()[-1])
    result["wall_seconds"] = wall
    # CPU of the whole process (all threads, user + system): less sensitive to the load than
    # the wall time, and not counted twice where stages overlap in threads.
    result["process_cpu_seconds"] = (after.ru_utime - before.ru_utime) + (
        after.ru_stime - before.ru_stime
    )
    return result


def run_analyze(python: str, mesh: Path, out: Path) -> dict:
    result = spawn(python, ["-c", CHILD, str(mesh), str(out)])
    for row in result["stages"].values():
        row["cpu_per_wall"] = row["cpu"] / row["wall"] if row["wall"] > 0 else None
    return result


def summarize(runs: list[dict], triangles: int) -> dict:
    """The run of median wall, plus the min/median/max walls and bytes per triangle."""
    ordered = sorted(runs, key=lambda r: r["wall_seconds"])
    middle = ordered[len(ordered) // 2]
    return {
        "wall_seconds": middle["wall_seconds"],
        "wall_seconds_all": [round(r["wall_seconds"], 3) for r in runs],
        "process_cpu_seconds": middle["process_cpu_seconds"],
        "process_cpu_seconds_all": [round(r["process_cpu_seconds"], 3) for r in runs],
        "startup": middle["startup"],
        "stages": middle["stages"],
        "peak_rss_bytes": max(r["peak_rss_bytes"] for r in runs),
        "peak_bytes_per_triangle": max(r["peak_rss_bytes"] for r in runs) / triangles,
        "regions": middle["regions"],
        "load_average_after": [round(x, 2) for x in os.getloadavg()],
    }


def profile_size(size: int, args, versions: dict[str, str], folder: Path, log) -> dict:
    mesh = folder / f"mesh_{size}.ply"
    log(f"[{size}] generating")
    source = Path(args.data) / f"{args.part}.{args.variant}.ply"
    generated = json.loads(
        subprocess.run(
            [sys.executable, str(Path(__file__)), "--generate", str(source), str(size), str(mesh)],
            capture_output=True,
            text=True,
            check=True,
        )
        .stdout.strip()
        .splitlines()[-1]
    )
    runs: dict[str, list] = {name: [] for name in versions}
    load = []
    for attempt in range(args.runs):
        for name, python in versions.items():
            log(f"[{size}] {name} run {attempt + 1}/{args.runs}")
            load.append(os.getloadavg()[0])
            runs[name].append(run_analyze(python, mesh, folder / f"out_{name}"))
    log(f"[{size}] numpy reference")
    numpy_runs = [
        spawn(sys.executable, ["-c", NUMPY_CHILD, str(mesh), str(HERE)])
        for _ in range(max(1, min(args.runs, 2)))
    ]
    numpy_seconds = min(r["seconds"] for r in numpy_runs)
    triangles = generated["triangles"]
    entry = {
        "mesh": generated,
        "numpy_curvature_seconds": numpy_seconds,
        "load_average_at_runs": [round(x, 2) for x in load],
    }
    for name in versions:
        entry[name] = summarize(runs[name], triangles)
        entry[name]["numpy_over_analyze"] = numpy_seconds / entry[name]["wall_seconds"]
    if "base" in versions:
        entry["ratio_new_over_base"] = {
            "wall": entry["new"]["wall_seconds"] / entry["base"]["wall_seconds"],
            "peak_rss": entry["new"]["peak_rss_bytes"] / entry["base"]["peak_rss_bytes"],
            "process_cpu": entry["new"]["process_cpu_seconds"]
            / entry["base"]["process_cpu_seconds"],
        }
    return entry


def main(argv: list[str] | None = None) -> int:
    sys.path.insert(0, str(HERE))
    from _common import add_json_out, emit, machine_info, shared_data
    from bench_pipeline import parse_size

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="100k,1m,3.4m")
    parser.add_argument("--part", default="flange")
    parser.add_argument("--variant", default="noise0.15")
    parser.add_argument("--data", default=str(shared_data("synthetic")))
    parser.add_argument("--runs", type=int, default=3, help="analyze runs per version and size")
    parser.add_argument("--base", metavar="PYTHON", help="interpreter of the version to compare")
    parser.add_argument("--generate", nargs=3, help=argparse.SUPPRESS)
    add_json_out(parser)
    args = parser.parse_args(argv)
    if args.generate:
        source, size, target = args.generate
        print(json.dumps(generate(Path(source), int(size), Path(target))))
        return 0
    versions = {"new": sys.executable}
    if args.base:
        versions = {"base": args.base, **versions}

    def log(message: str) -> None:
        print(message, file=sys.stderr, flush=True)

    document = {
        "machine": machine_info(),
        "part": f"{args.part}.{args.variant}",
        "runs": args.runs,
        "versions": versions,
        "sizes": {},
    }
    with tempfile.TemporaryDirectory(prefix="curvhist-profile-") as tmp:
        for text in args.sizes.split(","):
            size = parse_size(text)
            document["sizes"][text] = profile_size(size, args, versions, Path(tmp), log)
    sizes = document["sizes"]
    if "1m" in sizes and "3.4m" in sizes:
        document["ratio_3.4m_over_1m"] = {
            name: sizes["3.4m"][name]["wall_seconds"] / sizes["1m"][name]["wall_seconds"]
            for name in versions
        }
    document["load_average_at_end"] = [round(x, 2) for x in os.getloadavg()]
    emit(document, args.json_out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
