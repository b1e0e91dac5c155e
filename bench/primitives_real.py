"""Table 3 on the real labelled meshes (oracle B-rep face labels): primitives extracted (fit
accepted) with fixed ("mesh analysis") and adaptive (curvature analysis) tolerances, and type
accuracy on matched regions. Prints JSON; ``--markdown`` writes a table.

    .venv/bin/python bench/primitives_real.py --out bench/results/primitives_real.json \
        --markdown bench/results/primitives_real.md
"""

from __future__ import annotations

import argparse
from pathlib import Path

import curvhist
from _common import add_json_out, emit, machine_info, shared_data
from curvhist.evaluate import load_ground_truth, score_primitives
from curvhist.primitives import primitives

DATA = shared_data("real") / "labelled_mesh"
MESHES = (
    "occ_FlatTargetv3",
    "abc_FlatTargetv3",
    "occ_featuretype",
    "occ_abc_00000050",
    "occ_RookTargetv12",
    "gmsh_RookTargetv12",
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_json_out(parser, "--json-out", "--out")
    parser.add_argument("--markdown")
    args = parser.parse_args()
    rows = []
    for name in MESHES:
        path = DATA / f"{name}.ply"
        gt = load_ground_truth(path)
        mesh = curvhist.load(path)
        curv = curvhist.curvature(mesh, rings=3)
        row = {"mesh": name, "faces": mesh.face_count, "units": len(gt.units)}
        for mode in ("fixed", "adaptive"):
            found = primitives(mesh, gt.labels, curv=curv, mode=mode)
            score = score_primitives([p.to_dict() for p in found], found.labels, gt)
            row[mode] = {
                "extracted": found.extracted,
                "regions": len(found),
                "type_accuracy": score["type_accuracy"],
                "matched": score["matched_pairs"],
                "confusion": score["confusion"],
            }
        rows.append(row)
    result = {
        "benchmark": "primitives_real",
        "labels": "oracle (B-rep faces)",
        "machine": machine_info(),
        "rings": 3,
        "meshes": rows,
    }
    emit(result, args.json_out)
    if args.markdown:
        lines = [
            "| mesh | faces | B-rep faces | extracted fixed | extracted adaptive | "
            "type acc. fixed | type acc. adaptive |",
            "|---|---|---|---|---|---|---|",
        ]
        for r in rows:
            lines.append(
                f"| {r['mesh']} | {r['faces']} | {r['units']} | {r['fixed']['extracted']} | "
                f"{r['adaptive']['extracted']} | {r['fixed']['type_accuracy']:.3f} | "
                f"{r['adaptive']['type_accuracy']:.3f} |"
            )
        Path(args.markdown).write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
