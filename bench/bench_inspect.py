"""Speed of ``curvhist inspect`` on large scans against their nominal, beside ``curvhist
analyze`` of the same scan, with each stage's share; and an acceptance run on a real mesh
against itself moved and perturbed (issue 11).

Speed, per ``--cases MESH:K[:KN]`` (a real CAD tessellation of
../shared/data/real/labelled_mesh subdivided K times for the scan, x4 faces each, and KN times
for the nominal; default ``occ_RookTargetv12:0``, 89K faces, ``gmsh_RookTargetv12:1:0``, a
1.03M-face scan against the 257K-face tessellation, and ``gmsh_RookTargetv12:1``, both 1.03M):
the scan is the subdivided mesh with Gaussian noise of ``--noise`` mm along the vertex normals
and a random rigid motion. A subdivided nominal is flat facets, not a CAD tessellation: its
segmentation splits it into hundreds of regions (594 at 1.03M against the scan's 105).
Timed, interleaved in one process (every run on a fresh copy of the meshes):

* ``analyze_seconds``: :func:`curvhist.analyze` of the scan (all stages, no files);
* ``inspect_seconds``: what ``curvhist inspect SCAN --nominal NOMINAL -o DIR`` does after
  loading: nominal and scan segmented and measured, aligned, compared, the folder written;
  its stages (scan and nominal) in ``inspect_stages``;
* ``inspect_scan_seconds``: the same with the nominal measured once beforehand (a batch
  measures it once per worker): the scan's share;
* ``cached_nominal_seconds``: ``curvhist inspect ... --nominal-cache DIR`` once the cache
  holds the nominal (a production line's second part on): the nominal read back, not measured;
* ``after_analyze_seconds``: the inspection of the scan that ``analyze`` has just analysed
  (``scan_analysis``: its regions and primitives reused), the nominal measured beforehand:
  what ``curvhist batch --nominal`` adds to each part's analysis.

Interleaved against another build: ``--base PYTHON --runs N`` times ``inspect_part`` alone
(``inspect_seconds`` and its stages, nothing else) of every case N times in fresh processes,
this build's and the base's alternately (the base python runs this script on its own
curvhist), and reports both, their medians and ``ratio_new_over_base`` with the load average
(the machine is shared: only the ratios mean something).

Acceptance: ``--acceptance`` (default the ABC FlatTargetv3 tessellation, 32K faces) against
itself with noise 0.02 mm, a random rigid motion and a crop to about 70 % of its area:
the verdict, the failed features and the alignment RMS against the noise.

    .venv/bin/python bench/bench_inspect.py [--cases occ_RookTargetv12:0 gmsh_RookTargetv12:1]
        [--skip-acceptance] [--json-out FILE]
    .venv/bin/python bench/bench_inspect.py --cases gmsh_RookTargetv12:1 \
        --base /work/main/.venv/bin/python --runs 3 [--json-out FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from _common import add_json_out, emit, machine_info, shared_data
from curvhist.inspect import inspect_part, measure_part, summary_fields
from curvhist.mesh import Mesh, load

REAL = shared_data("real")


def subdivided(mesh: Mesh, times: int) -> Mesh:
    import trimesh

    vertices, faces = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    for _ in range(times):
        vertices, faces = trimesh.remesh.subdivide(vertices, faces)
    return Mesh(vertices, faces)


def scanned(mesh: Mesh, noise: float, seed: int, keep_share: float | None = None) -> Mesh:
    """``mesh`` with normal noise, optionally cropped by a plane to ``keep_share`` of its
    faces, then moved by a random rigid motion."""
    generator = np.random.default_rng(seed)
    vertices, faces = np.asarray(mesh.vertices, float), np.asarray(mesh.faces)
    vertices = vertices + mesh.vertex_normals() * generator.normal(0, noise, (len(vertices), 1))
    if keep_share is not None:
        direction = generator.normal(size=3)
        height = vertices[faces].mean(axis=1) @ direction
        kept = faces[height <= np.quantile(height, keep_share)]
        used = np.unique(kept)
        remap = np.full(len(vertices), -1)
        remap[used] = np.arange(len(used))
        vertices, faces = vertices[used], remap[kept]
    q, _ = np.linalg.qr(generator.normal(size=(3, 3)))
    q *= np.sign(np.linalg.det(q))
    return Mesh(vertices @ q.T + generator.uniform(-100, 100, 3), faces)


def _copy(mesh: Mesh) -> Mesh:
    """A fresh mesh of the same arrays (nothing cached from an earlier run)."""
    return Mesh(np.array(mesh.vertices), np.array(mesh.faces))


def _timed(function, *args, **kwargs):
    start = time.perf_counter()
    result = function(*args, **kwargs)
    return result, time.perf_counter() - start


def speed(path, times: int, noise: float, nominal_times: int) -> dict:
    from curvhist.pipeline import analyze

    base = load(path)
    scan_mesh = scanned(subdivided(base, times), noise, seed=1)
    nominal_mesh = subdivided(base, nominal_times)
    analysis, analyze_seconds = _timed(analyze, _copy(scan_mesh))
    with tempfile.TemporaryDirectory() as folder:
        document, inspect_seconds = _timed(
            inspect_part, _copy(scan_mesh), _copy(nominal_mesh), _tolerances(), folder
        )
    nominal, nominal_seconds = _timed(measure_part, _copy(nominal_mesh), nominal=True)
    with tempfile.TemporaryDirectory() as folder:
        _, scan_seconds = _timed(inspect_part, _copy(scan_mesh), nominal, _tolerances(), folder)
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as folder:
        inspect_part(_copy(scan_mesh), _copy(nominal_mesh), None, folder, nominal_cache=cache)
        cached, cached_seconds = _timed(
            inspect_part, _copy(scan_mesh), _copy(nominal_mesh), None, folder, nominal_cache=cache
        )
    with tempfile.TemporaryDirectory() as folder:
        _, after_seconds = _timed(
            inspect_part, analysis.mesh, nominal, _tolerances(), folder, scan_analysis=analysis
        )
    stages = {"scan " + k: v for k, v in document["timings"].items()}
    stages |= {"nominal " + k: v for k, v in document["nominal"]["timings"].items()}
    stages["write folder and rest"] = inspect_seconds - sum(stages.values())
    return {
        "mesh": Path(path).name,
        "subdivide": times,
        "nominal_subdivide": nominal_times,
        "scan_faces": scan_mesh.face_count,
        "nominal_faces": nominal_mesh.face_count,
        "noise_mm": noise,
        "analyze_seconds": analyze_seconds,
        "inspect_seconds": inspect_seconds,
        "inspect_over_analyze": inspect_seconds / analyze_seconds,
        "inspect_stages": stages,
        "inspect_stage_share": {k: v / inspect_seconds for k, v in stages.items()},
        "nominal_measure_seconds": nominal_seconds,
        "inspect_scan_seconds": scan_seconds,
        "cached_nominal_seconds": cached_seconds,
        "cached_nominal_stages": cached["nominal"]["timings"],
        "after_analyze_seconds": after_seconds,
        "after_analyze_over_analyze": after_seconds / analyze_seconds,
        "regions": {"scan": len(document["regions"]), "nominal": document["nominal"]["regions"]},
        "alignment_rms": document["alignment"]["rms"],
        "summary": summary_fields(document),
    }


def inspect_only(path, times: int, noise: float, nominal_times: int) -> dict:
    """``inspect_seconds`` and its stages alone (one run of :func:`speed`'s first timing)."""
    base = load(path)
    scan_mesh = scanned(subdivided(base, times), noise, seed=1)
    nominal_mesh = subdivided(base, nominal_times)
    cpu = time.process_time()
    with tempfile.TemporaryDirectory() as folder:
        document, seconds = _timed(inspect_part, scan_mesh, nominal_mesh, _tolerances(), folder)
    cpu = time.process_time() - cpu
    stages = {"scan " + k: v for k, v in document["timings"].items()}
    stages |= {"nominal " + k: v for k, v in document["nominal"]["timings"].items()}
    stages["write folder and rest"] = seconds - sum(stages.values())
    return {
        "inspect_seconds": seconds,
        "inspect_cpu_seconds": cpu,
        "inspect_stages": stages,
        "verdict": document["verdict"],
        "alignment_rms": document["alignment"]["rms"],
    }


def interleaved(case: str, base_python: str, runs: int, noise: float) -> dict:
    """:func:`inspect_only` of ``case`` by this build and ``base_python``, alternately."""
    import statistics
    import subprocess
    import sys

    pythons = {"new": sys.executable, "base": base_python}
    found: dict[str, list] = {name: [] for name in pythons}
    for run in range(runs):
        for name in ("base", "new") if run % 2 == 0 else ("new", "base"):
            command = [
                pythons[name],
                __file__,
                "--cases",
                case,
                "--inspect-only",
                "--skip-acceptance",
            ]
            command += ["--noise", str(noise)]
            load_before = os.getloadavg()[0]
            # the base imports its own curvhist (no PYTHONPATH of this build's)
            env = dict(os.environ) | ({} if name == "new" else {"PYTHONPATH": ""})
            output = subprocess.run(
                command, capture_output=True, text=True, check=True, env=env
            ).stdout
            result = json.loads(output.strip().splitlines()[-1])
            result["load_average_1min"] = round(load_before, 2)
            found[name].append(result)
            print(json.dumps({"case": case, "build": name, "run": run} | result), flush=True)
    medians = {
        name: statistics.median(r["inspect_seconds"] for r in results)
        for name, results in found.items()
    }
    cpu = {
        name: statistics.median(r["inspect_cpu_seconds"] for r in results)
        for name, results in found.items()
    }
    stage_names = sorted({k for r in found["new"] + found["base"] for k in r["inspect_stages"]})
    stage_medians = {
        name: {
            k: statistics.median(r["inspect_stages"].get(k, 0.0) for r in results)
            for k in stage_names
        }
        for name, results in found.items()
    }
    return {
        "case": case,
        "runs": found,
        "median_seconds": medians,
        "median_stages": stage_medians,
        "ratio_new_over_base": medians["new"] / medians["base"],
        # process time (all threads): less sensitive to the other helpers' load than wall time
        "median_cpu_seconds": cpu,
        "cpu_ratio_new_over_base": cpu["new"] / cpu["base"],
        "run_ratios": [
            n["inspect_seconds"] / b["inspect_seconds"] for n, b in zip(found["new"], found["base"])
        ],
    }


def _tolerances():
    from curvhist.inspect import Tolerances

    return Tolerances()


def acceptance(path, noise: float) -> dict:
    nominal = load(path)
    scan = scanned(nominal, noise, seed=2, keep_share=0.7)
    document = inspect_part(scan, nominal)
    failed = [r for r in document["features"] if r["decision"] == "fail"]
    return {
        "mesh": str(path),
        "faces": nominal.face_count,
        "noise_mm": noise,
        "alignment_rms_over_noise": document["alignment"]["rms"] / noise,
        "summary": summary_fields(document),
        "failed": [
            {k: r[k] for k in ("id", "nominal", "measured", "deviation", "U", "tolerance")}
            for r in failed
        ],
        "datum_alignment_rms": (document.get("datum_alignment") or {}).get("rms"),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--cases",
        nargs="*",
        default=["occ_RookTargetv12:0", "gmsh_RookTargetv12:1:0", "gmsh_RookTargetv12:1"],
        metavar="MESH:K[:KN]",
        help="scan: labelled_mesh/MESH.ply subdivided K times, nominal KN times (default K); "
        "none: no speed run",
    )
    parser.add_argument("--noise", type=float, default=0.02)
    parser.add_argument("--acceptance", default=str(REAL / "labelled_mesh/abc_FlatTargetv3.ply"))
    parser.add_argument("--skip-acceptance", action="store_true")
    parser.add_argument("--base", help="python of another build: interleaved inspect timings")
    parser.add_argument("--runs", type=int, default=3, help="runs per build with --base")
    parser.add_argument("--inspect-only", action="store_true", help=argparse.SUPPRESS)
    add_json_out(parser)
    args = parser.parse_args()
    if not REAL.is_dir():
        raise SystemExit(f"real data not found: {REAL}")
    if args.inspect_only:
        name, *counts = args.cases[0].split(":")
        times = int(counts[0]) if counts else 0
        nominal_times = int(counts[1]) if len(counts) > 1 else times
        path = REAL / "labelled_mesh" / f"{name}.ply"
        print(json.dumps(inspect_only(path, times, args.noise, nominal_times)))
        return
    result = {"machine": machine_info()}
    if args.base:
        result["interleaved"] = [
            interleaved(case, args.base, args.runs, args.noise) for case in args.cases
        ]
        result["machine"]["load_average_at_end"] = [round(x, 2) for x in os.getloadavg()]
        emit(result, args.json_out)
        return
    if not args.skip_acceptance:
        result["acceptance"] = acceptance(args.acceptance, args.noise)
        print(json.dumps(result["acceptance"]), flush=True)
    result["speed"] = []
    for case in args.cases:
        name, *counts = case.split(":")
        path = REAL / "labelled_mesh" / f"{name}.ply"
        times = int(counts[0]) if counts else 0
        nominal_times = int(counts[1]) if len(counts) > 1 else times
        result["speed"].append(speed(path, times, args.noise, nominal_times))
        print(json.dumps(result["speed"][-1]), flush=True)
    result["machine"]["load_average_at_end"] = [round(x, 2) for x in os.getloadavg()]
    emit(result, args.json_out)


if __name__ == "__main__":
    main()
