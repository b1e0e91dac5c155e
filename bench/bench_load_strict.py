"""Cost of the strict readers and the tolerance weld: load time per format, curvhist vs trimesh.

The mesh is the noisy torus of ``bench_pipeline.py`` (``--size`` triangles), written once per
format to a temporary folder: binary STL and PLY (float32), ASCII PLY, ASCII STL, OBJ and OFF
(trimesh's exporters). Each reader loads each file ``--repeat`` times (files in the page cache,
so this is parsing and processing); the minimum and median are reported with the counts read:

* ``curvhist.load`` with the default weld tolerance (1e-9 of the diagonal) and with
  ``weld_tolerance=0`` (bit-identical weld only): the difference is the tolerance weld;
* ``trimesh.load(process=False)``: trimesh's reader, the one curvhist used for the text
  formats before its own strict readers.

Run (JSON to stdout)::

    .venv/bin/python bench/bench_load_strict.py --size 200k
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
import warnings
from pathlib import Path

from bench_pipeline import machine_info, noisy_torus, parse_size, write_binary_ply, write_binary_stl

TEXT_FORMATS = {
    "ascii.ply": {"file_type": "ply", "encoding": "ascii"},
    "ascii.stl": {"file_type": "stl_ascii"},
    "mesh.obj": {"file_type": "obj"},
    "mesh.off": {"file_type": "off"},
}


def write_files(folder: Path, size: int) -> list[Path]:
    import trimesh

    vertices, faces, *_ = noisy_torus(size, 0.05)
    paths = [folder / "binary.stl", folder / "binary.ply"]
    write_binary_stl(paths[0], vertices, faces)
    write_binary_ply(paths[1], vertices, faces)
    tri = trimesh.Trimesh(vertices, faces, process=False)
    for name, options in TEXT_FORMATS.items():
        exported = tri.export(**options)
        path = folder / name
        path.write_bytes(exported if isinstance(exported, bytes) else exported.encode())
        paths.append(path)
    return paths


def readers():
    import trimesh

    import curvhist

    def load(path, **options):
        mesh = curvhist.load(path, **options)
        return mesh.vertex_count, mesh.face_count

    def trimesh_load(path):
        mesh = trimesh.load(str(path), process=False, force="mesh")
        return len(mesh.vertices), len(mesh.faces)

    return {
        "curvhist.load": load,
        "curvhist.load(weld_tolerance=0)": lambda path: load(path, weld_tolerance=0),
        "trimesh.load(process=False)": trimesh_load,
    }


def measure(reader, path: Path, repeat: int) -> dict:
    times, counts = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            counts = reader(path)
        times.append(time.perf_counter() - start)
    return {
        "seconds_min": round(min(times), 4),
        "seconds_median": round(statistics.median(times), 4),
        "vertices": counts[0],
        "triangles": counts[1],
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--size", default="200k", help="triangle count (default 200k)")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    results = []
    with tempfile.TemporaryDirectory() as folder:
        paths = write_files(Path(folder), parse_size(args.size))
        for path in paths:
            for name, reader in readers().items():
                row = {"file": path.name, "bytes": path.stat().st_size, "reader": name}
                results.append({**row, **measure(reader, path, args.repeat)})
    summary = {"benchmark": "bench_load_strict", "machine": machine_info(), "results": results}
    print(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
