"""Time and size of report writing (``curvhist.report.write_analysis``) on big meshes.

Each mesh is the noisy torus of ``bench_pipeline.py`` (R = 10, r = 3, Gaussian noise of 0.05
mean edge lengths along the normal). The analysis stages run first (timed too, for context).
Segmentation, primitives and quality are not in this branch yet, so stand-ins of realistic
size are attached: ``--regions`` regions cut as angular sectors around the axis (one label
per face, through :func:`curvhist.pipeline.label_regions`), a torus primitive per region with
the full set of primitives.json keys, and a quality verdict.

For each size the script times, best of ``--repeat`` runs, every file that
``write_analysis`` writes (the ``write_*`` timings of the report) and the total; it records
the size of every file and how many faces the 3D view drew. ``report.json`` itself is not in
the ``write_*`` timings (it is written last) but is in ``report_total``.

Run (prints one JSON document to stdout)::

    .venv/bin/python bench/bench_report.py --sizes 100k,1m --json-out bench/results/report.json
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import add_json_out, emit, machine_info  # noqa: E402
from bench_pipeline import noisy_torus, parse_size  # noqa: E402


def stand_ins(analysis, regions: int):
    import curvhist
    from curvhist.pipeline import label_regions

    mesh = analysis.mesh
    centroid = mesh.vertices[mesh.faces].mean(axis=1)
    angle = np.arctan2(centroid[:, 1], centroid[:, 0])
    labels = np.minimum(((angle + np.pi) / (2 * np.pi) * regions).astype(np.int32), regions - 1)
    analysis.segmentation = label_regions(mesh, labels, source="stand-in: angular sectors")
    analysis.primitives = [
        {
            "label": k,
            "type": "torus",
            "params": {
                "center": [0.0, 0.0, 0.0],
                "axis": [0.0, 0.0, 1.0],
                "major_radius": 10.0,
                "minor_radius": 3.0,
            },
            "rms": 0.01,
            "inlier_share": 0.98,
            "tolerances": {"kmin": [-0.05, 0.05], "kmax": [0.3, 0.37]},
            "noise_sigma": 0.01,
            "quality_coefficient": 0.012,
        }
        for k in range(regions)
    ]
    analysis.quality = {"verdict": "good", "sigma_mean": 0.014, "bandwidth": 0.01}
    return curvhist


def bench_size(triangles: int, regions: int, repeat: int, max_faces: int, folder: Path) -> dict:
    import curvhist
    from curvhist.report import write_analysis

    vertices, faces, _, _, _ = noisy_torus(triangles, 0.05)
    mesh = curvhist.Mesh(vertices, faces)
    start = time.perf_counter()
    analysis = curvhist.analyze(mesh)
    analysis_seconds = time.perf_counter() - start
    stand_ins(analysis, regions)
    runs = []
    for attempt in range(repeat):
        out = folder / f"out{attempt}"
        analysis.timings = {}
        analysis.cache = {}  # nothing computed by the previous run is reused
        start = time.perf_counter()
        written = write_analysis(analysis, out, max_display_faces=max_faces)
        total = time.perf_counter() - start
        report = json.loads((out / "report.json").read_text())
        writes = {k: v for k, v in report["timings"].items() if k.startswith("write_")}
        runs.append({"report_total": total, **writes})
    best = {key: min(run[key] for run in runs) for key in runs[0]}
    return {
        "triangles": int(len(faces)),
        "vertices": int(len(vertices)),
        "regions": regions,
        "analysis_seconds": analysis_seconds,
        "seconds_best": best,
        "report_total_without_curvature_npz": best["report_total"] - best["write_curvature"],
        "sizes_bytes": {kind: path.stat().st_size for kind, path in written.items()},
        "display": report["display"],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="100k,1m", help="triangle counts, e.g. 100k,1m")
    parser.add_argument("--regions", type=int, default=40)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--max-display-faces", type=int, default=None)
    add_json_out(parser)
    args = parser.parse_args(argv)
    from curvhist.report import MAX_DISPLAY_FACES

    max_faces = args.max_display_faces or MAX_DISPLAY_FACES
    results = []
    with tempfile.TemporaryDirectory(prefix="curvhist-bench-report-") as folder:
        for text in args.sizes.split(","):
            triangles = parse_size(text)
            print(f"report bench: {triangles} triangles", file=sys.stderr)
            results.append(
                bench_size(triangles, args.regions, args.repeat, max_faces, Path(folder))
            )
    document = {
        "benchmark": "report writing (write_analysis)",
        "machine": machine_info(),
        "threads": os.environ.get("RAYON_NUM_THREADS"),
        "max_display_faces": max_faces,
        "repeat": args.repeat,
        # 2 cores shared with other work: a load above 2 slows every figure here
        "load_average_1_5_15": list(os.getloadavg()),
        "results": results,
    }
    emit(document, args.json_out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
