"""The ``curvhist`` command line: one entry point, one subcommand per job.

Exit codes: 0 success, 2 bad input (unreadable mesh, invalid option; a one-line message on
standard error), 1 internal error. Nothing is written to the output on failure.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

from .curvature import CURVATURE_NAMES
from .errors import MeshError
from .histogram import DEFAULT_BANDWIDTH, DEFAULT_BINS, DEFAULT_RANGE

EXIT_OK, EXIT_INTERNAL, EXIT_BAD_INPUT = 0, 1, 2


def _add_mesh_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("mesh", help="input mesh: .stl, .ply, .obj or .off (ASCII or binary)")
    parser.add_argument(
        "--rings",
        type=int,
        default=1,
        help="curvature neighbourhood in graph rings (default 1, the paper's)",
    )


def _add_histogram_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--bins", type=int, default=DEFAULT_BINS, help=f"number of bins (default {DEFAULT_BINS})"
    )
    parser.add_argument(
        "--range",
        type=float,
        nargs=2,
        default=DEFAULT_RANGE,
        metavar=("LO", "HI"),
        help="normalized curvature range (default -2 2)",
    )
    parser.add_argument(
        "--bandwidth",
        type=float,
        default=DEFAULT_BANDWIDTH,
        help=f"Gaussian kernel deviation h (default {DEFAULT_BANDWIDTH})",
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="curvhist",
        description="Curvature histograms of digitized triangle meshes (reverse engineering).",
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    analyze = commands.add_parser(
        "analyze",
        help="the whole job on one mesh, results into a folder",
        description="Load, repair, compute curvature, histograms and their analysis; write "
        "report.json, curvature.npz and histograms.png into DIR.",
    )
    _add_mesh_argument(analyze)
    _add_histogram_options(analyze)
    analyze.add_argument("-o", "--output", required=True, metavar="DIR", help="output folder")
    analyze.add_argument("--json", action="store_true", help="print the report as JSON")
    analyze.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    analyze.set_defaults(run=_run_analyze)

    curv = commands.add_parser(
        "curvature",
        help="per-vertex principal curvatures to .npz or .ply",
        description="Write kmin, kmax, mean, gauss (and directions, normals in .npz) per vertex.",
    )
    _add_mesh_argument(curv)
    curv.add_argument(
        "-o",
        "--output",
        required=True,
        metavar="OUT",
        help="output file: .npz (all fields) or .ply (scalar vertex properties)",
    )
    curv.set_defaults(run=_run_curvature)

    hist = commands.add_parser(
        "histogram",
        help="one normalized curvature histogram, its peaks, valleys and mixture",
        description="Print a summary (or JSON) of one normalized KDE curvature histogram.",
    )
    _add_mesh_argument(hist)
    _add_histogram_options(hist)
    hist.add_argument(
        "--curvature",
        choices=CURVATURE_NAMES,
        default="mean",
        help="which curvature (default mean)",
    )
    hist.add_argument("--plot", metavar="PNG", help="also save a plot with peaks and valleys")
    hist.add_argument("--json", action="store_true", help="print the summary as JSON")
    hist.set_defaults(run=_run_histogram)

    seg = commands.add_parser(
        "segment",
        help="segment a mesh into one-primitive regions (curvature histogram valleys)",
        description="Recursive segmentation by curvature histogram analysis (paper Sec. 4.1); "
        "write labels.npy (int32 per face), segments.ply (per-face colour and label) and "
        "segments.json (regions, adjacency, recursion tree) into DIR.",
    )
    seg.add_argument("mesh", help="input mesh: .stl, .ply, .obj or .off (ASCII or binary)")
    seg.add_argument("-o", "--output", required=True, metavar="DIR", help="output folder")
    seg.add_argument(
        "--keep-edges",
        action="store_true",
        help="leave edge faces unassigned (label -1) instead of handing them back",
    )
    seg.add_argument(
        "--rings",
        type=int,
        default=None,
        help="curvature neighbourhood in graph rings (default: chosen from the histogram)",
    )
    seg.add_argument(
        "--curvature",
        choices=("mean", "signedmax", "absmax"),
        default="mean",
        help="curvature driving the thresholds (default mean)",
    )
    seg.add_argument(
        "--min-region-faces",
        type=int,
        default=10,
        help="interior faces a region needs (default 10)",
    )
    seg.add_argument("--json", action="store_true", help="print segments.json to stdout")
    seg.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    seg.set_defaults(run=_run_segment)

    from . import evaluate

    scorer = commands.add_parser(
        "evaluate",
        help="score a predicted segmentation against ground truth",
        description="Compare per-face labels with a ground-truth part (synthetic set format or "
        "a labelled mesh): one-primitive share, Hungarian IoU matching, F1, over- "
        "and under-segmentation.",
    )
    evaluate.add_arguments(scorer)
    return parser


def _analysis(args, names=CURVATURE_NAMES):
    from .pipeline import analyze

    if args.rings < 1:
        raise MeshError(f"--rings must be at least 1, got {args.rings}")
    options = {}
    if hasattr(args, "bins"):
        options = {"bins": args.bins, "range": tuple(args.range), "bandwidth": args.bandwidth}
    return analyze(args.mesh, rings=args.rings, **options)


def _run_analyze(args) -> int:
    from .report import build_report, dumps, write_analysis

    analysis = _analysis(args)
    written = write_analysis(analysis, args.output)
    if args.json:
        print(dumps(build_report(analysis)))
    elif not args.quiet:
        print(format_summary(analysis))
        print(f"results: {', '.join(str(p) for p in written.values())}")
    return EXIT_OK


def _run_curvature(args) -> int:
    from .report import write_curvature

    if Path(args.output).suffix.lower() not in (".npz", ".ply"):
        raise MeshError(f"output must end in .npz or .ply: {args.output}")
    analysis = _analysis(args)
    write_curvature(args.output, analysis)
    return EXIT_OK


def _run_histogram(args) -> int:
    from .plots import save_histogram_figure
    from .report import dumps

    analysis = _analysis(args)
    chosen = analysis.histograms[args.curvature]
    if args.plot:
        save_histogram_figure({args.curvature: chosen}, args.plot, title=Path(args.mesh).name)
    if args.json:
        print(dumps(chosen.summary()))
    else:
        print(format_histogram(args.curvature, chosen))
    return EXIT_OK


def _run_segment(args) -> int:
    from .mesh import load
    from .segment import segment, write_segmentation

    if args.rings is not None and args.rings < 1:
        raise MeshError(f"--rings must be at least 1, got {args.rings}")
    if args.min_region_faces < 1:
        raise MeshError(f"--min-region-faces must be at least 1, got {args.min_region_faces}")
    output = Path(args.output)
    if output.exists() and not output.is_dir():
        raise MeshError(f"output is not a folder: {output}")
    mesh = load(args.mesh)
    result = segment(
        mesh,
        rings=args.rings,
        keep_edges=args.keep_edges,
        curvature=args.curvature,
        min_region_faces=args.min_region_faces,
    )
    written = write_segmentation(result, mesh, output)
    if args.json:
        print(written["json"].read_text(), end="")
    elif not args.quiet:
        edges = int((result.labels < 0).sum())
        print(
            f"{Path(args.mesh).name}: {result.region_count} regions, {edges} edge faces, "
            f"curvature rings {result.rings}, {result.seconds:.3f} s"
        )
        print(f"results: {', '.join(str(p) for p in written.values())}")
    return EXIT_OK


def format_histogram(name: str, histogram) -> str:
    peaks = ", ".join(f"{p:+.3f}" for p in histogram.peaks) or "none"
    valleys = ", ".join(f"{v:+.3f}" for v in histogram.valleys) or "none"
    lines = [
        f"{name:>5}: mean {histogram.mean:+.4f}  std {histogram.std:.4f}  "
        f"({histogram.sample_count} values)",
        f"       peaks   {peaks}",
        f"       valleys {valleys}",
    ]
    if histogram.mixture is not None:
        parts = ", ".join(
            f"{w:.2f} x N({m:+.3f}, {s:.3f})"
            for w, m, s in zip(
                histogram.mixture.weights, histogram.mixture.means, histogram.mixture.stds
            )
        )
        lines.append(f"       mixture {parts}  [{histogram.mixture.iterations} EM iterations]")
    return "\n".join(lines)


def format_summary(analysis) -> str:
    mesh, curv = analysis.mesh, analysis.curvature
    topo = mesh.topology
    lines = [
        f"mesh      {Path(mesh.source or 'mesh').name}: {mesh.vertex_count} vertices, "
        f"{mesh.face_count} faces, mean edge {mesh.mean_edge_length:.4g}",
        f"topology  {topo['boundary_edge_count']} boundary edges, "
        f"{topo['non_manifold_edge_count']} non-manifold edges, "
        f"{mesh.repairs.components} components",
        f"repairs   {mesh.repairs.describe()}",
        f"curvature {curv.rings}-ring Beniere estimator, {curv.undefined_count} undefined vertices",
        "histograms (normalized curvature, x mean edge length):",
    ]
    lines += [format_histogram(name, h) for name, h in analysis.histograms.items()]
    timing = ", ".join(f"{stage} {seconds:.3f} s" for stage, seconds in analysis.timings.items())
    lines.append(f"time      {timing}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("always")
            warnings.showwarning = _one_line_warning
            return args.run(args)
    except MeshError as error:
        print(f"curvhist: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except (OSError, ValueError) as error:
        print(f"curvhist: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        return 130
    except BaseException as error:  # noqa: BLE001 - a Rust panic arrives as BaseException
        print(f"curvhist: internal error: {type(error).__name__}: {error}", file=sys.stderr)
        return EXIT_INTERNAL


def _one_line_warning(message, category, filename, lineno, file=None, line=None):
    print(f"curvhist: warning: {message}", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
