"""Build, mesh and write the generated development parts (format of
``shared/data/synthetic/README.md``).

Run from the repository: ``.venv/bin/python -m bench.parts.generate [--out DIR] [--parts NAME..]``
(default output ``data/generated/parts``; needs ``.venv/bin/pip install -r bench/requirements.txt``
once).
Prints one JSON line per part (faces, CAD faces per type, seconds) and writes README.md in DIR.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

try:
    import gmsh
except ImportError:  # bench-only dependency
    sys.exit("bench/parts needs gmsh: .venv/bin/pip install -r bench/requirements.txt")

from .designs import DESIGNS, Design
from .occ_mesh import boundary_surfaces, mesh_surfaces
from .truth import PartRejected, write_part

REPO = Path(__file__).resolve().parents[2]
DEFAULT_OUT = REPO / "data" / "generated" / "parts"
#: Sliver planes: boundary nodes only, so planes become fans of long thin triangles.
SLIVER_SIZE = 1e3


def _sliver_callback(design: Design, surfaces: list[int]):
    """Size field: ``h`` on curved faces and their curves, huge on planes and plane-only curves."""
    planes = {s for s in surfaces if gmsh.model.getType(2, s) == "Plane"}
    fine_curves = {
        abs(c)
        for s in surfaces
        if s not in planes
        for _, c in gmsh.model.getBoundary([(2, s)], combined=False, oriented=False)
    }

    def size(dim, tag, x, y, z, lc):
        if dim == 2 and tag in planes:
            return SLIVER_SIZE
        if dim == 1 and tag not in fine_curves:
            return SLIVER_SIZE
        return design.h

    return size


def build_part(name: str, out: Path, seed: int, builder=None) -> dict:
    """Build one design (``DESIGNS[name]`` or ``builder()``) in a fresh gmsh model and write
    its files; returns its gt json."""
    gmsh.initialize(interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add(name)
        design = (builder or DESIGNS[name])()
        surfaces = boundary_surfaces(design.volumes)
        callback = _sliver_callback(design, surfaces) if design.sliver_planes else None
        mesh = mesh_surfaces(surfaces, design.h, callback)
        description = " ".join(design.description.split())
        return write_part(
            out, name, description, mesh, design.h, seed, design.allowed_other, design.covers
        )
    finally:
        gmsh.finalize()


def readme(rows: list[dict]) -> str:
    lines = [
        "# Generated development parts (bench/parts)",
        "",
        "Same format as `shared/data/synthetic/README.md` (PLY float64, labels.npy, gt.json,",
        "variants noise0.0, noise0.05, noise0.15, noise0.3, noise0.15s). Built by",
        "`.venv/bin/python -m bench.parts.generate` (gmsh + OpenCASCADE, deterministic);",
        "scored with the shared set by `bench/segmentation_loo.py` (leave-one-part-out).",
        "Free-form faces are typed `other`; planes of `sliver_prism` are fans of long thin",
        "triangles, so its mean edge length (and noise sigma) is above its size parameter h.",
        "",
        "| part | faces | vertices | mean edge | CAD faces | groups | CAD faces per type "
        "| covers |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for t in rows:
        types = ", ".join(f"{k} {v}" for k, v in sorted(t["cad_face_type_counts"].items()))
        lines.append(
            f"| `{t['name']}` | {t['mesh']['faces']} | {t['mesh']['vertices']} "
            f"| {t['mesh']['mean_edge_length']:.3f} | {t['num_cad_faces']} | {t['num_groups']} "
            f"| {types} | {'; '.join(t.get('covers', []))} |"
        )
        lines.append(f"| | {t['description']} | | | | | | |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    parser.add_argument("--parts", nargs="*", default=list(DESIGNS), choices=list(DESIGNS))
    args = parser.parse_args()
    rows = []
    for name in args.parts:
        seed = 100 + list(DESIGNS).index(name)
        start = time.perf_counter()
        try:
            truth = build_part(name, args.out, seed)
        except PartRejected as error:
            print(json.dumps({"part": name, "rejected": str(error)}), flush=True)
            continue
        rows.append(truth)
        print(
            json.dumps(
                {
                    "part": name,
                    "faces": truth["mesh"]["faces"],
                    "cad_faces": truth["cad_face_type_counts"],
                    "groups": truth["num_groups"],
                    "residual_max": max(p["fit_residual_max"] for p in truth["primitives"]),
                    "seconds": round(time.perf_counter() - start, 1),
                }
            ),
            flush=True,
        )
    existing = {t["name"]: t for t in rows}
    for path in sorted(args.out.glob("*.gt.json")):
        name = path.name[: -len(".gt.json")]
        if name not in existing and name in DESIGNS:
            existing[name] = json.loads(path.read_text())
    ordered = [existing[n] for n in DESIGNS if n in existing]
    (args.out / "README.md").write_text(readme(ordered))


if __name__ == "__main__":
    main()
