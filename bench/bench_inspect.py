"""Speed of ``curvhist inspect`` on a large scan against its nominal, with each stage's share,
and an acceptance run on a real mesh against itself moved and perturbed (issue 11).

Speed: the real CAD tessellation ``--mesh`` (default the 257K-face gmsh RookTargetv12 of
../shared/data/real) subdivided ``--subdivide`` times (each x4 faces; default 1 -> 1.03M
faces) is the nominal; the scan is the same mesh with Gaussian noise of ``--noise`` mm along
the vertex normals and a random rigid motion. The nominal is measured (segmentation,
primitives, refits) like the scan; stages are timed inside ``inspect`` (``timings``) and the
folder write outside it.

Acceptance: ``--acceptance`` (default the ABC FlatTargetv3 tessellation, 32K faces) against
itself with noise 0.02 mm, a random rigid motion and a crop to about 70 % of its area:
the verdict, the failed features and the alignment RMS against the noise.

    .venv/bin/python bench/bench_inspect.py [--subdivide 1] [--json-out FILE]
"""

from __future__ import annotations

import argparse
import tempfile
import time

import numpy as np

from _common import add_json_out, emit, machine_info, shared_data
from curvhist.inspect import inspect_part, inspect_sheets, measure_part, summary_fields
from curvhist.inspect.report import write_outputs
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


def speed(path, times: int, noise: float) -> dict:
    nominal_mesh = subdivided(load(path), times)
    scan_mesh = scanned(nominal_mesh, noise, seed=1)
    start = time.perf_counter()
    nominal = measure_part(nominal_mesh)
    nominal_seconds = time.perf_counter() - start
    start = time.perf_counter()
    scan = measure_part(scan_mesh)
    document = inspect_sheets(scan, nominal, _tolerances())
    inspect_seconds = time.perf_counter() - start
    with tempfile.TemporaryDirectory() as folder:
        from curvhist.inspect import _scan_files  # the files inspect writes

        start = time.perf_counter()
        write_outputs(folder, document, scan.labels, _scan_files(scan, document, "scan"))
        write_seconds = time.perf_counter() - start
    stages = dict(document["timings"]) | {"write_folder": write_seconds}
    total = inspect_seconds + write_seconds
    return {
        "mesh": str(path),
        "subdivide": times,
        "scan_faces": scan_mesh.face_count,
        "nominal_faces": nominal_mesh.face_count,
        "noise_mm": noise,
        "nominal_measure_seconds": nominal_seconds,
        "nominal_stages": nominal.timings,
        "scan_inspect_seconds": total,
        "scan_stages": stages,
        "scan_stage_share": {k: v / total for k, v in stages.items()},
        "alignment_rms": document["alignment"]["rms"],
        "summary": summary_fields(document),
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
    parser.add_argument("--mesh", default=str(REAL / "labelled_mesh/gmsh_RookTargetv12.ply"))
    parser.add_argument("--subdivide", type=int, default=1)
    parser.add_argument("--noise", type=float, default=0.02)
    parser.add_argument("--acceptance", default=str(REAL / "labelled_mesh/abc_FlatTargetv3.ply"))
    parser.add_argument("--skip-speed", action="store_true")
    add_json_out(parser)
    args = parser.parse_args()
    if not REAL.is_dir():
        raise SystemExit(f"real data not found: {REAL}")
    result = {"machine": machine_info()}
    result["acceptance"] = acceptance(args.acceptance, args.noise)
    print(result["acceptance"], flush=True)
    if not args.skip_speed:
        result["speed"] = speed(args.mesh, args.subdivide, args.noise)
    emit(result, args.json_out)


if __name__ == "__main__":
    main()
