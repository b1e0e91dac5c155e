"""Time and peak memory of every curvhist stage on torus meshes of 100K to 3.4M triangles.

Each mesh is a torus (R = 10, r = 3) triangulated on a parameter grid with jittered vertices
(up to 0.15 of a cell, so every vertex stays exactly on the torus) and a random diagonal per
quad, then moved along its exact normal by Gaussian noise of 0.05 mean edge lengths. It is
written to a temporary folder as binary PLY (float32 coordinates, ``list uchar int`` faces)
and binary STL, so both files hold the same geometry.

For each size, a fresh interpreter (so that peak memory is that size's alone) times:

* ``load``: ``curvhist.load`` of the PLY (``load_stl``: of the STL, in its own interpreter,
  welding included);
* ``topology``: first access of ``mesh.topology`` (built lazily);
* ``normals``: ``mesh.vertex_normals()``;
* ``curvature``: ``curvhist.curvature(mesh)`` with ``rings=1`` (``curvature_rings3``: ``rings=3``);
* ``histograms``: ``curvhist.histogram(curv.normalized(name), mixture=False)`` for mean, kmin,
  kmax and gauss;
* ``analysis``: peaks, valleys, moments and Gaussian mixture of those four histograms, timed
  as ``curvhist.histogram(values)`` (mixture on) minus ``curvhist._core.kde(values, ...)``,
  best of 3 each;
* ``total`` = load + topology + normals + curvature (rings 1) + histograms + analysis;
* ``trimesh_load_stl``: ``trimesh.load`` of the STL with its default processing (welding), in
  its own interpreter, for comparison.

Peak memory is ``resource.getrusage(RUSAGE_SELF).ru_maxrss`` of the measuring interpreter
(``VmHWM`` of ``/proc/self/status`` is recorded too as a cross-check), in bytes and in bytes
per triangle. The ring-1 pipeline's peak is taken before the rings-3 curvature runs. The meshes
are generated in a separate interpreter too: on Linux a child started by ``subprocess``
(vfork + exec) inherits its parent's ``ru_maxrss``, so the driver must stay small.

Run (prints one JSON document to stdout)::

    .venv/bin/python bench/bench_pipeline.py --sizes 100k,1m,3.4m \
        --json-out bench/results/pipeline.json

Set ``RAYON_NUM_THREADS`` to fix the thread count of the Rust core; it is reported.
"""

from __future__ import annotations

import argparse
import json
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from _common import add_json_out, emit, machine_info
from curvhist.geometry import mean_edge_length

TORUS_R = 10.0
TORUS_r = 3.0
CURVATURE_NAMES = ("mean", "kmin", "kmax", "gauss")

# ---- analytic torus mesh (shared by bench_peers.py and bench_load.py) ----------------------


def torus_grid(
    triangles: int, *, R: float = TORUS_R, r: float = TORUS_r, jitter: float = 0.15, seed: int = 0
):
    """Triangulated torus with about ``triangles`` faces, vertices exactly on the surface.

    The grid has ``nu`` cells around the axis and ``nv`` around the tube with
    ``nu / nv = R / r`` (near-square cells); each grid point is jittered in parameter space by
    up to ``jitter`` of a cell (0.15 keeps every triangle's orientation) and each quad is split
    along a random diagonal. Faces are wound so that normals point out of the solid torus.

    Returns
    -------
    vertices : (n, 3) float64
    faces : (m, 3) int64
    normals : (n, 3) float64
        Exact outward unit normals at the vertices.
    kmin, kmax : (n,) float64
        Exact principal curvatures (convex positive): ``kmin = cos(v) / (R + r cos(v))``
        (around the axis), ``kmax = 1 / r`` (around the tube).
    """
    rng = np.random.default_rng(seed)
    nv = max(3, round(np.sqrt(triangles / 2 * r / R)))
    nu = max(3, round(triangles / 2 / nv))
    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    u = 2 * np.pi * (i + rng.uniform(-jitter, jitter, i.shape)) / nu
    v = 2 * np.pi * (j + rng.uniform(-jitter, jitter, j.shape)) / nv
    u, v = u.ravel(), v.ravel()
    ring = R + r * np.cos(v)
    vertices = np.stack([ring * np.cos(u), ring * np.sin(u), r * np.sin(v)], axis=1)
    normals = np.stack([np.cos(v) * np.cos(u), np.cos(v) * np.sin(u), np.sin(v)], axis=1)
    kmin = np.cos(v) / ring
    kmax = np.full_like(kmin, 1.0 / r)

    def index(a, b):
        return (a % nu) * nv + (b % nv)

    a, b = i.ravel(), j.ravel()
    p00, p10, p11, p01 = index(a, b), index(a + 1, b), index(a + 1, b + 1), index(a, b + 1)
    flip = rng.random(len(a)) < 0.5
    first = np.where(flip[:, None], np.stack([p00, p10, p01], 1), np.stack([p00, p10, p11], 1))
    second = np.where(flip[:, None], np.stack([p10, p11, p01], 1), np.stack([p00, p11, p01], 1))
    faces = np.concatenate([first, second]).astype(np.int64)
    return vertices, faces, normals, kmin, kmax


def noisy_torus(triangles: int, noise: float, *, seed: int = 0):
    """:func:`torus_grid` with Gaussian noise of ``noise`` mean edge lengths along the normal.

    Returns ``(vertices, faces, kmin, kmax, mean_edge)``; the truth is that of each vertex's
    foot point on the torus, ``mean_edge`` that of the clean mesh.
    """
    vertices, faces, normals, kmin, kmax = torus_grid(triangles, seed=seed)
    edge = mean_edge_length(vertices, faces)
    if noise:
        rng = np.random.default_rng(seed + 1000)
        vertices = vertices + normals * rng.normal(0.0, noise * edge, len(vertices))[:, None]
    return vertices, faces, kmin, kmax, edge


def write_binary_ply(path: Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    """Binary little-endian PLY, float32 ``x y z``, ``list uchar int vertex_indices``."""
    header = (
        "ply\nformat binary_little_endian 1.0\ncomment curvhist bench torus\n"
        f"element vertex {len(vertices)}\nproperty float x\nproperty float y\nproperty float z\n"
        f"element face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n"
    )
    records = np.empty(len(faces), np.dtype([("n", "u1"), ("i", "<i4", 3)]))
    records["n"] = 3
    records["i"] = faces
    with open(path, "wb") as stream:
        stream.write(header.encode("ascii"))
        stream.write(np.ascontiguousarray(vertices, "<f4").tobytes())
        stream.write(records.tobytes())


def write_binary_stl(path: Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    """Binary STL (float32 corners, right-hand-rule facet normals)."""
    corners = vertices.astype("<f4")[faces]
    normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-30)
    records = np.zeros(
        len(faces),
        np.dtype([("normal", "<f4", 3), ("corners", "<f4", (3, 3)), ("attribute", "<u2")]),
    )
    records["normal"] = normals
    records["corners"] = corners
    with open(path, "wb") as stream:
        stream.write(b"curvhist bench torus".ljust(80, b" "))
        stream.write(np.uint32(len(faces)).tobytes())
        stream.write(records.tobytes())


def parse_size(text: str) -> int:
    """'100k' -> 100000, '3.4m' -> 3400000, '2500' -> 2500."""
    text = text.strip().lower()
    scale = {"k": 1_000, "m": 1_000_000}.get(text[-1:], 1)
    number = text[:-1] if scale != 1 else text
    return round(float(number) * scale)


# ---- child interpreters ---------------------------------------------------------------------


def _peak_rss() -> int:
    """Peak resident set of this process in bytes (``ru_maxrss`` is KiB on Linux)."""
    scale = 1 if sys.platform == "darwin" else 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * scale


def _vm_hwm() -> int | None:
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None


def _child_generate(triangles: int, folder: Path, noise: float, seed: int) -> dict:
    vertices, faces, _kmin, _kmax, edge = noisy_torus(triangles, noise, seed=seed)
    write_binary_ply(folder / "torus.ply", vertices, faces)
    write_binary_stl(folder / "torus.stl", vertices, faces)
    return {
        "triangles": len(faces),
        "vertices": len(vertices),
        "clean_mean_edge": edge,
        "ply_bytes": (folder / "torus.ply").stat().st_size,
        "stl_bytes": (folder / "torus.stl").stat().st_size,
    }


def _best_of(count: int, function) -> float:
    best = float("inf")
    for _ in range(count):
        start = time.perf_counter()
        function()
        best = min(best, time.perf_counter() - start)
    return best


def _child_pipeline(ply: Path) -> dict:
    import curvhist
    from curvhist import _core
    from curvhist.histogram import DEFAULT_BANDWIDTH, DEFAULT_BINS, DEFAULT_RANGE

    baseline = _peak_rss()
    seconds, rss_after = {}, {}

    def stage(name, function):
        start = time.perf_counter()
        result = function()
        seconds[name] = time.perf_counter() - start
        rss_after[name] = _peak_rss()
        return result

    mesh = stage("load", lambda: curvhist.load(ply))
    stage("topology", lambda: mesh.topology)
    normals = stage("normals", lambda: mesh.vertex_normals())
    curv = stage("curvature", lambda: curvhist.curvature(mesh, rings=1))
    histograms = {}
    for name in CURVATURE_NAMES:
        histograms[name] = stage(
            f"histogram_{name}",
            lambda name=name: curvhist.histogram(curv.normalized(name), mixture=False),
        )
    # Analysis = the histogram call with the mixture minus its KDE part (best of 3 each, as
    # these are milliseconds), so that the timing follows the public call's current options.
    lo, hi = DEFAULT_RANGE
    for name in CURVATURE_NAMES:
        values = np.ascontiguousarray(curv.normalized(name))
        full = _best_of(3, lambda v=values: curvhist.histogram(v, mixture=True))
        kde = _best_of(3, lambda v=values: _core.kde(v, DEFAULT_BINS, lo, hi, DEFAULT_BANDWIDTH))
        seconds[f"analysis_{name}"] = max(full - kde, 0.0)
        seconds[f"histogram_with_mixture_{name}"] = full
    seconds["histograms"] = sum(seconds[f"histogram_{n}"] for n in CURVATURE_NAMES)
    seconds["analysis"] = sum(seconds[f"analysis_{n}"] for n in CURVATURE_NAMES)
    seconds["total"] = sum(
        seconds[s] for s in ("load", "topology", "normals", "curvature", "histograms", "analysis")
    )
    peak_rings1 = _peak_rss()
    hwm_rings1 = _vm_hwm()
    curv3 = stage("curvature_rings3", lambda: curvhist.curvature(mesh, rings=3))
    return {
        "triangles": mesh.face_count,
        "vertices": mesh.vertex_count,
        "mean_edge_length": mesh.mean_edge_length,
        "repairs": mesh.repairs.describe(),
        "undefined_curvature_rings1": int(curv.undefined_count),
        "undefined_curvature_rings3": int(curv3.undefined_count),
        "normals_finite": bool(np.isfinite(normals).all()),
        "seconds": seconds,
        "rss_baseline_bytes": baseline,
        "peak_rss_bytes": peak_rings1,
        "peak_rss_vmhwm_bytes": hwm_rings1,
        "peak_rss_with_rings3_bytes": _peak_rss(),
        "peak_rss_after_stage_bytes": rss_after,
    }


def _child_load_stl(stl: Path) -> dict:
    import curvhist

    baseline = _peak_rss()
    start = time.perf_counter()
    mesh = curvhist.load(stl)
    elapsed = time.perf_counter() - start
    return {
        "seconds": elapsed,
        "vertices": mesh.vertex_count,
        "triangles": mesh.face_count,
        "repairs": mesh.repairs.describe(),
        "rss_baseline_bytes": baseline,
        "peak_rss_bytes": _peak_rss(),
    }


def _child_trimesh(stl: Path) -> dict:
    import trimesh

    baseline = _peak_rss()
    start = time.perf_counter()
    mesh = trimesh.load(str(stl))
    elapsed = time.perf_counter() - start
    return {
        "seconds": elapsed,
        "vertices": len(mesh.vertices),
        "triangles": len(mesh.faces),
        "trimesh": trimesh.__version__,
        "rss_baseline_bytes": baseline,
        "peak_rss_bytes": _peak_rss(),
    }


def run_child(*arguments: str) -> dict:
    """Run this script in a fresh interpreter and return the JSON it prints."""
    command = [sys.executable, str(Path(__file__).resolve()), "--child", *arguments]
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise RuntimeError(
            f"{' '.join(arguments)} failed ({done.returncode}):\n{done.stderr[-3000:]}"
        )
    return json.loads(done.stdout.strip().splitlines()[-1])


# ---- driver ---------------------------------------------------------------------------------


def bench_size(triangles: int, folder: Path, noise: float, repeat: int, log) -> dict:
    folder.mkdir(parents=True, exist_ok=True)
    log(f"[{triangles}] generating")
    generated = run_child("generate", str(triangles), str(folder), str(noise))
    ply, stl = folder / "torus.ply", folder / "torus.stl"
    runs = []
    for attempt in range(repeat):
        log(f"[{triangles}] pipeline run {attempt + 1}/{repeat}")
        runs.append(run_child("pipeline", str(ply)))
    log(f"[{triangles}] curvhist.load(stl)")
    stl_runs = [run_child("load_stl", str(stl)) for _ in range(repeat)]
    log(f"[{triangles}] trimesh.load(stl)")
    trimesh_runs = [run_child("trimesh", str(stl)) for _ in range(repeat)]

    best = runs[0]
    seconds = {name: min(run["seconds"][name] for run in runs) for name in best["seconds"]}
    seconds["load_stl"] = min(run["seconds"] for run in stl_runs)
    seconds["trimesh_load_stl"] = min(run["seconds"] for run in trimesh_runs)
    peak = max(run["peak_rss_bytes"] for run in runs)
    faces = best["triangles"]
    return {
        "triangles": faces,
        "vertices": best["vertices"],
        "noise_over_mean_edge": noise,
        "mean_edge_length": best["mean_edge_length"],
        "files": generated,
        "repairs_ply": best["repairs"],
        "stl_load": {k: stl_runs[0][k] for k in ("vertices", "triangles", "repairs")},
        "trimesh_load": {k: trimesh_runs[0][k] for k in ("vertices", "triangles", "trimesh")},
        "undefined_curvature": {
            "rings1": best["undefined_curvature_rings1"],
            "rings3": best["undefined_curvature_rings3"],
        },
        "seconds": {k: round(v, 5) for k, v in seconds.items()},
        "seconds_note": "minimum over repeats" if repeat > 1 else "single run",
        "peak_rss_bytes": peak,
        "peak_rss_bytes_per_triangle": round(peak / faces, 1),
        "peak_rss_vmhwm_bytes": best["peak_rss_vmhwm_bytes"],
        "rss_baseline_bytes": best["rss_baseline_bytes"],
        "peak_rss_above_baseline_bytes_per_triangle": round(
            (peak - best["rss_baseline_bytes"]) / faces, 1
        ),
        "peak_rss_with_rings3_bytes": max(r["peak_rss_with_rings3_bytes"] for r in runs),
        "peak_rss_after_stage_bytes": best["peak_rss_after_stage_bytes"],
        "peak_rss_load_stl_bytes": max(r["peak_rss_bytes"] for r in stl_runs),
        "peak_rss_trimesh_load_stl_bytes": max(r["peak_rss_bytes"] for r in trimesh_runs),
        "runs": [r["seconds"] for r in runs] if repeat > 1 else None,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--sizes", default="100k,1m,3.4m", help="comma-separated triangle counts, e.g. 100k,1m,3.4m"
    )
    add_json_out(parser)
    parser.add_argument(
        "--noise", type=float, default=0.05, help="normal noise in mean edge lengths (default 0.05)"
    )
    parser.add_argument(
        "--repeat",
        type=int,
        default=1,
        help="fresh-interpreter runs per size; stage times are the minimum",
    )
    parser.add_argument("--workdir", type=Path, help="folder for the mesh files (default: temp)")
    parser.add_argument("--child", nargs="+", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)

    if args.child:
        kind, *rest = args.child
        if kind == "generate":
            result = _child_generate(int(rest[0]), Path(rest[1]), float(rest[2]), seed=0)
        elif kind == "pipeline":
            result = _child_pipeline(Path(rest[0]))
        elif kind == "load_stl":
            result = _child_load_stl(Path(rest[0]))
        elif kind == "trimesh":
            result = _child_trimesh(Path(rest[0]))
        else:
            parser.error(f"unknown child {kind}")
        print(json.dumps(result))
        return 0

    def log(message: str) -> None:
        print(message, file=sys.stderr, flush=True)

    sizes = [parse_size(s) for s in args.sizes.split(",") if s.strip()]
    root = args.workdir or Path(tempfile.mkdtemp(prefix="curvhist-bench-"))
    document = {
        "benchmark": "bench_pipeline",
        "mesh": f"torus R={TORUS_R} r={TORUS_r}, jittered grid (0.15 cell), random diagonals, "
        f"normal noise {args.noise} mean edge; binary PLY (float32) and binary STL",
        "machine": machine_info(),
        "sizes": [],
    }
    try:
        for triangles in sizes:
            document["sizes"].append(
                bench_size(triangles, root / str(triangles), args.noise, args.repeat, log)
            )
    finally:
        if args.workdir is None:
            shutil.rmtree(root, ignore_errors=True)
    emit(document, args.json_out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
