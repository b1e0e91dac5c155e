"""``curvhist inspect``: the builder of its options and what it does (issue 11).

Exit codes: 0 when no feature fails (pass or undecided), 3 when at least one fails (ISO
14253-1: out of tolerance by more than its uncertainty), 2 bad input, 1 internal error.
"""

from __future__ import annotations

import argparse
from pathlib import Path

EXIT_OK, EXIT_FAIL = 0, 3


def add_inspect(subcommands: argparse._SubParsersAction) -> None:
    from .parser import MESH_HELP, output_folder

    parser = subcommands.add_parser(
        "inspect",
        help="measure a part's primitives and relations; against a nominal, pass or fail",
        description="Segment and fit the scan, refit each region by least squares and write "
        "inspect.json (features: sizes, form errors net of noise, angles, orientation zones, "
        "distances; each with its uncertainty, tolerance and ISO 14253-1 decision) and "
        "labels.npy into DIR; with --nominal also align the scan to the nominal (no initial "
        "pose needed) and write deviations.ply. Exit codes: 0 no feature out of tolerance, "
        "3 at least one out, 2 bad input, 1 internal error.",
    )
    parser.set_defaults(run=run_inspect)
    parser.add_argument("mesh", help=MESH_HELP)
    parser.add_argument("-o", "--output", required=True, type=output_folder, metavar="DIR")
    parser.add_argument(
        "--nominal",
        metavar="NOMINAL",
        help="nominal part: a CAD tessellation (any mesh format), a STEP file (.step, .stp: "
        "its analytic faces are the exact nominal; needs pip install 'curvhist[step]'), or "
        "the inspect.json of a known-good part (golden part; its surface_sample.npz beside it)",
    )
    parser.add_argument(
        "--tolerances",
        metavar="TOML",
        help="tolerances per feature id or kind (default ISO 2768-1 m, ISO 2768-2 K)",
    )
    parser.add_argument(
        "--labels",
        metavar="NPY",
        help="per-face regions of the scan (.npy, int; negative = none) instead of the "
        "segmentation",
    )
    parser.add_argument(
        "--nominal-cache",
        metavar="CACHE_DIR",
        help="keep the measured nominal mesh in CACHE_DIR (created if needed; your own "
        "folder: entries are pickles) and read it back on later runs against the same "
        "nominal, instead of segmenting and measuring it again",
    )
    parser.add_argument("--json", action="store_true", help="print inspect.json to stdout")
    parser.add_argument("-q", "--quiet", action="store_true", help="print nothing")


def run_inspect(args) -> int:
    from ..inspect import inspect_part, load_nominal, read_tolerances
    from ..labels import read_labels
    from ..mesh import load
    from ..output_folder import OutputFolder

    # Checked and locked before the work; its swap ends the command (Ctrl-C then ignored).
    with OutputFolder(args.output, ends_command=True) as folder:
        tolerances = read_tolerances(args.tolerances)
        labels = read_labels(args.labels) if args.labels else None
        scan = load(args.mesh)
        nominal = load_nominal(args.nominal) if args.nominal else None
        document = inspect_part(
            scan,
            nominal,
            tolerances,
            out_dir=folder,
            scan_labels=labels,
            title=Path(args.mesh).name,
            nominal_cache=args.nominal_cache,
        )
    if args.json:
        print((Path(args.output) / "inspect.json").read_text(), end="")
    elif not args.quiet:
        print(format_inspection(document))
    return EXIT_FAIL if document["verdict"] == "fail" else EXIT_OK


def format_inspection(document: dict) -> str:
    """A short summary: the verdict, the alignment, the failed and undecided features."""
    rows = document["features"]
    counts = {}
    for row in rows:
        counts[row["decision"]] = counts.get(row["decision"], 0) + 1
    tally = ", ".join(f"{v} {k}" for k, v in sorted(counts.items()))
    lines = [f"verdict   {document['verdict']} ({tally})"]
    if document.get("alignment"):
        lines.append(f"alignment rms {document['alignment']['rms']:.4f} mm")
    for row in rows:
        if row["decision"] in ("fail", "undecided"):
            lines.append(
                f"  {row['decision']:<9} {row['id']:<28} measured {row['measured']:.4f} "
                f"+- {row['U']:.4f} {row['unit']}, tolerance {row['tolerance']:.4f}"
            )
    return "\n".join(lines)
