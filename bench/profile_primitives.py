"""Where primitive detection spends its time, and how fast it is, at 100K and 1M triangles.

The mesh is copies of a synthetic part side by side (as ``bench/bench_segmentation.py``: flange
noise 0.05 by default). Timed, each the median of ``--runs`` runs:

* ``segment_fit_s`` / ``segment_none_s``: the whole segmentation with and without the
  fit-verified refinement (``refinement_share`` = 1 - none / fit);
* ``primitives_s``: the primitive stage as ``analyze`` runs it (3-ring curvature computed
  once beforehand, then ``curvhist.primitives`` on the segmentation's labels);

and with ``--by-type``, per primitive type found, the regions, their mean vertex count and the
wall seconds of a detection of those regions alone (``by_type``), so that the share of planes
and the cost per region size can be read off.

    .venv/bin/python bench/profile_primitives.py [--sizes 100000 1000000] [--runs 3]

``--compare-with DIR`` times the build in DIR (a folder holding a ``curvhist`` package, for
instance a copy of main's) in interleaved subprocess runs against this one and prints the
ratios: same machine load for both.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np

import curvhist
from _common import machine_info, shared_data

DATA = shared_data("synthetic")


def repeated(mesh, triangles: int):
    """Copies of ``mesh`` side by side, at least ``triangles`` triangles in all."""
    copies = max(1, round(triangles / mesh.face_count))
    step = 1.5 * float(np.linalg.norm(np.ptp(mesh.vertices, axis=0)))
    grid = int(np.ceil(np.sqrt(copies)))
    vertices, faces = [], []
    for k in range(copies):
        vertices.append(mesh.vertices + np.array([k % grid, k // grid, 0.0]) * step)
        faces.append(mesh.faces + k * mesh.vertex_count)
    return curvhist.Mesh(np.concatenate(vertices), np.concatenate(faces))


CPU: dict[str, float] = {}


def median_time(work, runs: int, name: str = "") -> tuple[float, object]:
    """Median wall seconds of ``runs`` calls; the median CPU seconds (all threads) go to CPU."""
    times, cpus, out = [], [], None
    for _ in range(runs):
        start, cpu = time.perf_counter(), time.process_time()
        out = work()
        times.append(time.perf_counter() - start)
        cpus.append(time.process_time() - cpu)
    if name:
        CPU[name] = round(float(np.median(cpus)), 4)
    return float(np.median(times)), out


def measure(part: str, variant: str, size: int, runs: int, by_type: bool) -> dict:
    from curvhist.primitives import primitives
    from curvhist.segment import segment

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        mesh = repeated(curvhist.load(DATA / f"{part}.{variant}.ply"), size)
    mesh.topology  # noqa: B018 - outside the timings
    fit_s, seg = median_time(lambda: segment(mesh), runs, "segment_fit_cpu_s")
    none_s, _ = median_time(lambda: segment(mesh, refine="none"), runs, "segment_none_cpu_s")
    curv = curvhist.curvature(mesh, rings=3)
    prim_s, found = median_time(lambda: primitives(mesh, seg, curv=curv), runs, "primitives_cpu_s")
    row = {
        "triangles": mesh.face_count,
        "regions": len(found),
        "segment_fit_s": round(fit_s, 4),
        "segment_none_s": round(none_s, 4),
        "refinement_share": round(1 - none_s / fit_s, 3),
        "primitives_s": round(prim_s, 4),
        **CPU,
        "refinement_cpu_s": round(CPU["segment_fit_cpu_s"] - CPU["segment_none_cpu_s"], 4),
        "load_average_1min": round(os.getloadavg()[0], 2),
    }
    if by_type:
        row["by_type"] = type_costs(mesh, seg.labels, found, curv)
    return row


def type_costs(mesh, labels, found, curv) -> dict:
    """Per fitted type: regions, mean vertices, seconds to detect those regions alone."""
    from curvhist.primitives import primitives

    labels = np.asarray(labels)
    kinds: dict[str, list[int]] = {}
    vertices: dict[str, list[int]] = {}
    for p in found:
        kinds.setdefault(p.fitted_type, []).append(p.label)
        vertices.setdefault(p.fitted_type, []).append(p.vertex_count)
    out = {}
    for kind, members in sorted(kinds.items()):
        only = np.where(np.isin(labels, members), labels, -1)
        seconds, _ = median_time(lambda o=only: primitives(mesh, o, curv=curv), 1)
        out[kind] = {
            "regions": len(members),
            "mean_vertices": round(float(np.mean(vertices[kind])), 1),
            "seconds": round(seconds, 4),
        }
    return out


def interleaved(other: Path, args) -> dict:
    """Alternate runs of this build and the one in ``other``; medians and ratios."""
    rows: dict[str, list[dict]] = {"this": [], "other": []}
    for _ in range(args.rounds):
        for name, path in (("other", str(other)), ("this", None)):
            env = dict(os.environ)
            if path:
                env["PYTHONPATH"] = path + os.pathsep + env.get("PYTHONPATH", "")
            command = [
                sys.executable,
                __file__,
                "--part",
                args.part,
                "--variant",
                args.variant,
                "--runs",
                "1",
                "--sizes",
                *map(str, args.sizes),
                "--rows-only",
            ]
            done = subprocess.run(command, env=env, capture_output=True, text=True, check=True)
            rows[name].append(json.loads(done.stdout))
    out = {}
    for i, size in enumerate(args.sizes):
        keys = (
            "segment_fit_s",
            "segment_none_s",
            "primitives_s",
            "segment_fit_cpu_s",
            "segment_none_cpu_s",
            "refinement_cpu_s",
            "primitives_cpu_s",
        )
        for key in keys:
            mine = float(np.median([r[i][key] for r in rows["this"]]))
            theirs = float(np.median([r[i][key] for r in rows["other"]]))
            out[f"{size}.{key}"] = {"this": mine, "other": theirs, "ratio": round(theirs / mine, 2)}
    out["load_average_1min"] = round(os.getloadavg()[0], 2)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--part", default="flange")
    parser.add_argument("--variant", default="noise0.05")
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--sizes", type=int, nargs="*", default=[100_000, 1_000_000])
    parser.add_argument("--by-type", action="store_true")
    parser.add_argument("--rows-only", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--compare-with", type=Path)
    args = parser.parse_args()
    if args.compare_with:
        print(
            json.dumps(
                {
                    "machine": machine_info(),
                    "rounds": args.rounds,
                    "interleaved": interleaved(args.compare_with, args),
                },
                indent=1,
            )
        )
        return
    rows = [measure(args.part, args.variant, s, args.runs, args.by_type) for s in args.sizes]
    if args.rows_only:
        print(json.dumps(rows))
        return
    print(
        json.dumps(
            {
                "mesh": f"{args.part}.{args.variant} repeated",
                "machine": machine_info(),
                "curvhist": str(Path(curvhist.__file__).parent),
                "rows": rows,
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()
