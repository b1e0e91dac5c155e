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

    prims = commands.add_parser(
        "primitives",
        help="primitive type, fitted parameters and noise per region",
        description="Detect and fit one primitive per region; write labels.npy and "
        "primitives.json (the synthetic README's prediction format) into DIR. Regions: "
        "--labels, else the mesh's connected components.",
    )
    _add_region_arguments(prims)
    prims.add_argument("-o", "--output", required=True, metavar="DIR", help="output folder")
    prims.add_argument(
        "--tolerances",
        choices=("adaptive", "fixed"),
        default="adaptive",
        help="adaptive (curvature histograms, eq. 7-9; default) or fixed (mesh analysis)",
    )
    prims.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    prims.set_defaults(run=_run_primitives)

    qual = commands.add_parser(
        "quality",
        help="mesh quality (paper Tables 4a/4b, eq. 10) and noise sigma",
        description="Print the mixture and region curvature deviations, the eq. 10 verdict "
        "and the noise sigma (mesh units).",
    )
    _add_region_arguments(qual)
    qual.add_argument("--json", action="store_true", help="print JSON")
    qual.set_defaults(run=_run_quality)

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


def _add_region_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("mesh", help="input mesh: .stl, .ply, .obj or .off (ASCII or binary)")
    parser.add_argument(
        "--labels", metavar="NPY", help="per-face region labels (.npy, int; negative = none)"
    )
    parser.add_argument(
        "--rings", type=int, default=3, help="curvature neighbourhood in rings (default 3)"
    )


def _regions(args):
    import numpy as np

    from .mesh import load
    from .primitives import as_labels

    if args.rings < 1:
        raise MeshError(f"--rings must be at least 1, got {args.rings}")
    mesh = load(args.mesh)
    labels = None
    if args.labels:
        try:
            raw = np.load(args.labels, allow_pickle=False)
        except (OSError, ValueError) as error:
            raise MeshError(f"cannot read labels {args.labels}: {error}") from None
        try:
            labels = as_labels(raw, mesh.face_count)
        except ValueError as error:
            raise MeshError(f"{args.labels}: {error}") from None
    return mesh, labels


def _run_primitives(args) -> int:
    import json

    import numpy as np

    from .io import atomic_path
    from .primitives import primitives

    mesh, labels = _regions(args)
    found = primitives(mesh, labels, rings=args.rings, mode=args.tolerances)
    out = Path(args.output)
    with atomic_path(out / "labels.npy") as tmp:
        with open(tmp, "wb") as handle:
            np.save(handle, found.labels.astype(np.int64))
    with atomic_path(out / "primitives.json") as tmp:
        tmp.write_text(json.dumps(found.to_json(), indent=2) + "\n")
    if not args.quiet:
        counts: dict[str, int] = {}
        for p in found:
            counts[p.type] = counts.get(p.type, 0) + 1
        summary = ", ".join(f"{n} {t}" for t, n in sorted(counts.items()))
        print(
            f"{len(found)} regions ({summary}); {found.extracted} extracted; "
            f"noise sigma {found.noise_sigma:.4g}"
        )
        print(f"results: {out / 'labels.npy'}, {out / 'primitives.json'}")
    return EXIT_OK


def _run_quality(args) -> int:
    import json

    from .quality import quality

    mesh, labels = _regions(args)
    result = quality(mesh, labels, rings=args.rings)
    if args.json:
        print(json.dumps(result.to_dict(), indent=2))
    else:
        print(f"mesh      {Path(args.mesh).name}: {mesh.face_count} faces")
        print(result.describe())
    return EXIT_OK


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
