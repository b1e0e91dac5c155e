"""Load time of a 1M-triangle binary STL and binary PLY: curvhist vs trimesh vs meshio.

The mesh is the noisy torus of ``bench_pipeline.py`` (about 1M triangles, 500K vertices),
written once to a temporary folder as binary PLY (float32) and binary STL. Each reader loads
each file ``--repeat`` times (the files are in the page cache after writing, so this measures
parsing and processing, not the disk); the minimum and the median are reported with the vertex
and face counts the reader ended with:

* ``curvhist.load(path)``: numpy parse, then weld (STL), repair and orientation in Rust;
* ``trimesh.load(path)``: trimesh's default processing (``process=True``: merges duplicate
  vertices, so the STL is welded too); ``trimesh.load(path, process=False)`` for reference;
* ``meshio.read(path)``: if meshio is installed (no welding: an STL stays a triangle soup).

``--ascii-stl`` measures an ASCII STL of the same torus instead (trimesh's exporter, 17 digits),
the readers taking turns in each of ``--repeat`` rounds (the ratio holds under load):
``curvhist.io.read_mesh_file`` (the strict parse alone), the strict token reader it falls back
to (``text_formats.stl._read_by_tokens``, the whole reader before the fast path),
``curvhist.load`` (parse, weld, repair) and trimesh's two loads. It checks that the parse and
the token reader give the same bits.

Run (JSON to stdout)::

    .venv/bin/python bench/bench_load.py --json-out bench/results/load.json
    .venv/bin/python bench/bench_load.py --ascii-stl --size 200k --repeat 5
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import sys
import tempfile
import time
import warnings
from pathlib import Path

from _common import add_json_out, emit, machine_info
from bench_pipeline import (
    noisy_torus,
    parse_size,
    write_binary_ply,
    write_binary_stl,
)


def _curvhist(path: Path):
    import curvhist

    mesh = curvhist.load(path)
    return mesh.vertex_count, mesh.face_count


def _trimesh(path: Path, process: bool = True):
    import trimesh

    mesh = trimesh.load(str(path), process=process)
    return len(mesh.vertices), len(mesh.faces)


def _meshio(path: Path):
    import meshio

    mesh = meshio.read(str(path))
    faces = sum(len(block.data) for block in mesh.cells if block.type == "triangle")
    return len(mesh.points), faces


def readers() -> tuple[list[tuple[str, object]], dict[str, str]]:
    found = [
        ("curvhist.load", _curvhist),
        ("trimesh.load (default processing)", _trimesh),
        ("trimesh.load (process=False)", lambda path: _trimesh(path, process=False)),
    ]
    missing = {}
    try:
        import meshio  # noqa: F401

        found.append(("meshio.read", _meshio))
    except ImportError:
        missing["meshio"] = "not installed"
    return found, missing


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
        "runs": [round(t, 4) for t in times],
        "vertices": counts[0],
        "triangles": counts[1],
    }


def ascii_stl_readers() -> list[tuple[str, object]]:
    import curvhist.io
    from curvhist.text_formats import stl

    def parse(path):
        raw = curvhist.io.read_mesh_file(path)
        return len(raw.vertices), len(raw.faces)

    def token_reader(path):
        raw = stl._read_by_tokens(path.read_bytes())
        return len(raw.vertices), len(raw.faces)

    return [
        ("curvhist.io.read_mesh_file", parse),
        ("token reader (before the fast path)", token_reader),
        ("curvhist.load", _curvhist),
        ("trimesh.load (process=False)", lambda path: _trimesh(path, process=False)),
        ("trimesh.load (default processing)", _trimesh),
    ]


def ascii_stl_case(size: int, repeat: int) -> dict:
    """Every ASCII STL reader once per round, ``repeat`` rounds; same bits checked."""
    import numpy as np
    import trimesh

    import curvhist.io
    from curvhist.text_formats import stl

    machine = machine_info()  # the load when the runs start
    vertices, faces, *_ = noisy_torus(size, 0.05)
    with tempfile.TemporaryDirectory(prefix="curvhist-load-") as folder:
        path = Path(folder) / "torus.stl"
        path.write_text(
            trimesh.Trimesh(vertices, faces, process=False).export(file_type="stl_ascii")
        )
        same = np.array_equal(
            curvhist.io.read_mesh_file(path).vertices,
            stl._read_by_tokens(path.read_bytes()).vertices,
        )
        times = {label: [] for label, _ in ascii_stl_readers()}
        counts = {}
        for _ in range(repeat):
            for label, reader in ascii_stl_readers():
                row = measure(reader, path, 1)
                times[label].append(row["seconds_min"])
                counts[label] = (row["vertices"], row["triangles"])
        size_bytes = path.stat().st_size
    reference = statistics.median(times["trimesh.load (process=False)"])
    results = [
        {
            "reader": label,
            "seconds_min": min(runs),
            "seconds_median": round(statistics.median(runs), 4),
            "runs": runs,
            "median_over_trimesh_process_false": round(statistics.median(runs) / reference, 3),
            "vertices": counts[label][0],
            "triangles": counts[label][1],
        }
        for label, runs in times.items()
    ]
    return {
        "benchmark": "bench_load --ascii-stl",
        "mesh": f"torus R=10 r=3, {len(faces)} triangles, ASCII STL (trimesh exporter)",
        "bytes": size_bytes,
        "parse_identical_to_token_reader": bool(same),
        "machine": machine,
        "results": results,
        "load_average_at_end": [round(x, 2) for x in os.getloadavg()],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--size", default="1m", help="triangle count (default 1m)")
    parser.add_argument("--repeat", type=int, default=3, help="loads per reader and file")
    parser.add_argument("--ascii-stl", action="store_true", help="measure an ASCII STL instead")
    add_json_out(parser)
    args = parser.parse_args(argv)
    if args.ascii_stl:
        emit(ascii_stl_case(parse_size(args.size), args.repeat), args.json_out)
        return 0

    found, missing = readers()
    vertices, faces, *_ = noisy_torus(parse_size(args.size), 0.05)
    folder = Path(tempfile.mkdtemp(prefix="curvhist-load-"))
    results = []
    try:
        files = {"ply": folder / "torus.ply", "stl": folder / "torus.stl"}
        write_binary_ply(files["ply"], vertices, faces)
        write_binary_stl(files["stl"], vertices, faces)
        for kind, path in files.items():
            for label, reader in found:
                print(f"{kind}: {label}", file=sys.stderr, flush=True)
                try:
                    row = measure(reader, path, args.repeat)
                except Exception as error:  # a reader failing is a result, not a crash
                    row = {"error": f"{type(error).__name__}: {error}"}
                results.append({"file": kind, "bytes": path.stat().st_size, "reader": label, **row})
    finally:
        shutil.rmtree(folder, ignore_errors=True)

    versions = {}
    for name in ("trimesh", "meshio"):
        try:
            from importlib.metadata import version

            versions[name] = version(name)
        except Exception:  # not installed
            versions[name] = None
    document = {
        "benchmark": "bench_load",
        "mesh": f"torus R=10 r=3, {len(faces)} triangles, {len(vertices)} vertices, "
        "normal noise 0.05 mean edge; binary PLY float32, binary STL",
        "machine": machine_info(),
        "versions": versions,
        "unavailable": missing,
        "results": results,
    }
    emit(document, args.json_out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
