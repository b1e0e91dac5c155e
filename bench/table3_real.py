"""Paper Table 3 on the real meshes: primitives extracted (fit accepted) with fixed tolerances
from mesh statistics ("mesh analysis") against adaptive tolerances from the curvature
histograms, on the regions of ``curvhist.segment``. Prints JSON and a markdown table.

    .venv/bin/python bench/table3_real.py > bench/results/table3_real.json
"""

from __future__ import annotations

import json
import sys

import curvhist
from _common import shared_data

REAL = shared_data("real")


def main() -> int:
    if not REAL.is_dir():
        print(f"real data not found at {REAL}", file=sys.stderr)
        return 2
    rows = []
    for path in sorted(REAL.glob("*/*.ply")):
        if path.parent.name == "labelled_pointcloud":
            continue
        mesh = curvhist.load(path)
        segmentation = curvhist.segment(mesh)
        counts = {
            mode: curvhist.primitives(mesh, segmentation, mode=mode).extracted
            for mode in ("fixed", "adaptive")
        }
        rows.append(
            {
                "mesh": f"{path.parent.name}/{path.name}",
                "faces": mesh.face_count,
                "regions": segmentation.region_count,
                **counts,
            }
        )
    print(json.dumps(rows, indent=1))
    print(
        "| mesh | faces | regions | extracted, fixed (F.M.A.) | extracted, adaptive (F.C.A.) |",
        file=sys.stderr,
    )
    print("|---|---|---|---|---|", file=sys.stderr)
    for r in rows:
        print(
            f"| {r['mesh']} | {r['faces']} | {r['regions']} | {r['fixed']} | {r['adaptive']} |",
            file=sys.stderr,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
