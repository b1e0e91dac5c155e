"""Byte-level snapshot of the tool's outputs on every mesh in ../shared/data, to prove that a
refactoring changes no result.

For each synthetic and real mesh (point clouds excepted) it runs the command line as a user would:
``curvhist analyze MESH -o DIR --no-html`` and ``curvhist primitives MESH -o DIR``, then records the
SHA-256 of ``labels.npy`` and ``primitives.json``, and of ``report.json`` with its timings removed.

Run::

    .venv/bin/python bench/snapshot_outputs.py --write before.json      # on the old code
    .venv/bin/python bench/snapshot_outputs.py --compare before.json    # on the new code

``--compare`` exits 1 and names every mesh and file that differs. Prints JSON.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from _common import shared_data

SHARED = shared_data("")
REAL_FOLDERS = ("cad", "labelled_mesh", "scan")
CURVHIST = str(Path(sys.executable).with_name("curvhist"))


def meshes() -> list[Path]:
    found = sorted((SHARED / "synthetic").glob("*.ply"))
    for folder in REAL_FOLDERS:
        found += sorted((SHARED / "real" / folder).glob("*.ply"))
    return found


def _strip_timings(value):
    if isinstance(value, dict):
        return {k: _strip_timings(v) for k, v in value.items() if "timing" not in k}
    if isinstance(value, list):
        return [_strip_timings(v) for v in value]
    return value


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def snapshot_one(mesh: Path) -> dict[str, str]:
    env = dict(os.environ, RAYON_NUM_THREADS="1")
    with tempfile.TemporaryDirectory() as tmp:
        analyze_dir, prims_dir = Path(tmp) / "analyze", Path(tmp) / "prims"
        commands = (
            [CURVHIST, "analyze", str(mesh), "-o", str(analyze_dir), "--no-html", "-q"],
            [CURVHIST, "primitives", str(mesh), "-o", str(prims_dir), "-q"],
        )
        result: dict[str, str] = {}
        for command in commands:
            done = subprocess.run(command, capture_output=True, env=env)
            result[command[1] + ".exit"] = str(done.returncode)
        for name, path in (
            ("analyze/labels.npy", analyze_dir / "labels.npy"),
            ("primitives/labels.npy", prims_dir / "labels.npy"),
            ("primitives/primitives.json", prims_dir / "primitives.json"),
        ):
            result[name] = _digest(path.read_bytes()) if path.exists() else "missing"
        report = analyze_dir / "report.json"
        if report.exists():
            document = _strip_timings(json.loads(report.read_text()))
            result["analyze/report.json"] = _digest(json.dumps(document, sort_keys=True).encode())
        else:
            result["analyze/report.json"] = "missing"
        return result


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--write", metavar="JSON", help="save the snapshot")
    group.add_argument("--compare", metavar="JSON", help="compare with a saved snapshot")
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    paths = meshes()
    if not paths:
        print(json.dumps({"error": f"no meshes under {SHARED}"}))
        return 2
    with ThreadPoolExecutor(args.jobs) as pool:
        snapshots = dict(
            zip((str(p.relative_to(SHARED)) for p in paths), pool.map(snapshot_one, paths))
        )
    if args.write:
        Path(args.write).write_text(json.dumps(snapshots, indent=1, sort_keys=True))
        print(json.dumps({"meshes": len(snapshots), "written": args.write}))
        return 0
    before = json.loads(Path(args.compare).read_text())
    differences = [
        {"mesh": mesh, "file": name}
        for mesh in sorted(set(before) | set(snapshots))
        for name in sorted(set(before.get(mesh, {})) | set(snapshots.get(mesh, {})))
        if before.get(mesh, {}).get(name) != snapshots.get(mesh, {}).get(name)
    ]
    print(
        json.dumps(
            {"meshes": len(snapshots), "identical": not differences, "differences": differences},
            indent=1,
        )
    )
    return 1 if differences else 0


if __name__ == "__main__":
    sys.exit(main())
