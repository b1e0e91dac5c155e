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
        "report.json, report.html, curvature.npz and histograms.png into DIR (and labels.npy, "
        "segments.ply when there are regions). Progress goes to standard error on a "
        "terminal. Exit codes: 0 success, 2 bad input, 1 internal error.",
    )
    _add_mesh_argument(analyze)
    _add_histogram_options(analyze)
    analyze.add_argument("-o", "--output", required=True, metavar="DIR", help="output folder")
    analyze.add_argument(
        "--json", action="store_true", help="print report.json to standard output (no summary)"
    )
    analyze.add_argument(
        "-q", "--quiet", action="store_true", help="no progress and no summary on success"
    )
    analyze.add_argument(
        "--labels",
        metavar="NPY",
        help="per-face region labels (.npy, one integer per face of the mesh as loaded; "
        "negative = no region), e.g. ground truth or another tool's segmentation",
    )
    analyze.add_argument(
        "--primitives",
        metavar="JSON",
        help="primitives of those regions, in the primitives.json format "
        '({"regions": [{"label", "type", "params", ...}]})',
    )
    analyze.add_argument(
        "--max-display-faces",
        type=int,
        default=None,
        metavar="N",
        help="faces drawn at most in the HTML 3D view; bigger meshes are decimated for "
        "display only (default 200000)",
    )
    analyze.add_argument("--no-html", action="store_true", help="do not write report.html")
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
    seg.add_argument(
        "--refine",
        choices=("fit", "none"),
        default="fit",
        help="fit: regions verified by fitted primitives (default); none: histogram only",
    )
    seg.add_argument("--json", action="store_true", help="print segments.json to stdout")
    seg.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    seg.set_defaults(run=_run_segment)

    prims = commands.add_parser(
        "primitives",
        help="primitive type, fitted parameters and noise per region",
        description="Detect and fit one primitive per region; write labels.npy and "
        "primitives.json (the synthetic README's prediction format) into DIR. Regions: "
        "--labels, else the segmentation (curvhist segment).",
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
        "--labels",
        metavar="NPY",
        help="per-face region labels (.npy, int; negative = none); default: curvhist.segment",
    )
    parser.add_argument(
        "--rings", type=int, default=3, help="curvature neighbourhood in rings (default 3)"
    )
    parser.add_argument(
        "--refine",
        choices=("fit", "none"),
        default="fit",
        help="fit: regions verified by fitted primitives (default); none: histogram only",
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
    else:  # no regions given: find them, as `curvhist segment` does
        from .segment import segment

        labels = segment(mesh, refine=args.refine)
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


def _read_labels(path: str):
    import numpy as np

    try:
        return np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise MeshError(f"labels file not found: {path}") from None
    except (OSError, ValueError, EOFError) as error:  # EOFError: an empty file
        raise MeshError(f"cannot read labels {path}: {error or type(error).__name__}") from None


def _read_primitives(path: str) -> list:
    import json

    try:
        document = json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise MeshError(f"primitives file not found: {path}") from None
    except (OSError, ValueError) as error:
        raise MeshError(f"cannot read primitives {path}: {error}") from None
    regions = document.get("regions") if isinstance(document, dict) else None
    if not isinstance(regions, list) or not all(
        isinstance(r, dict) and isinstance(r.get("label"), int) for r in regions
    ):
        raise MeshError(f'{path}: expected {{"regions": [{{"label": int, ...}}, ...]}}')
    return regions


def _analysis_with_progress(args, labels=None):
    from .pipeline import analyze

    if args.rings < 1:
        raise MeshError(f"--rings must be at least 1, got {args.rings}")
    try:
        return analyze(
            args.mesh,
            rings=args.rings,
            bins=args.bins,
            range=tuple(args.range),
            bandwidth=args.bandwidth,
            labels=labels,
            labels_source=f"labels file {Path(args.labels).name}" if args.labels else "labels",
            fit_primitives=not args.primitives,
            progress=args.progress,
        )
    except ValueError as error:
        if labels is not None and "labels" in str(error):
            raise MeshError(f"{args.labels}: {error}") from None
        raise


class _StageHooks:
    """A stage listener that forwards to ``progress`` and calls ``hooks[stage]()`` once when
    that stage starts."""

    def __init__(self, progress, hooks: dict):
        self.progress, self.hooks = progress, dict(hooks)

    def start(self, stage: str) -> None:
        self.progress.start(stage)
        hook = self.hooks.pop(stage, None)
        if hook is not None:
            hook()

    def finish(self, stage: str, seconds: float) -> None:
        self.progress.finish(stage, seconds)


def _run_analyze(args) -> int:
    from .progress import Progress
    from .report import preload, write_analysis

    if args.max_display_faces is not None and args.max_display_faces < 1:
        raise MeshError(f"--max-display-faces must be positive, got {args.max_display_faces}")
    if args.primitives and not args.labels:
        raise MeshError("--primitives needs --labels (the regions they belong to)")
    labels = _read_labels(args.labels) if args.labels else None
    primitives = _read_primitives(args.primitives) if args.primitives else None
    stages = ["load", "topology", "curvature", "histograms"]
    stages += ["regions"] if args.labels else ["segmentation"]
    stages += [] if args.primitives else ["primitives", "quality"]
    stages += ["write labels", "write curvature", "write png"]
    stages += ["write decimate", "write html"] * (not args.no_html)
    with Progress(stages, enabled=False if args.quiet else None) as progress:
        # matplotlib and plotly import during the Rust stages (which release the GIL)
        args.progress = _StageHooks(progress, {"topology": preload})
        analysis = _analysis_with_progress(args, labels)
        if primitives is not None:
            analysis.primitives = primitives
        written = write_analysis(
            analysis,
            args.output,
            html=not args.no_html,
            max_display_faces=args.max_display_faces,
            progress=progress,
        )
    if args.json:
        print(Path(written["report"]).read_text(), end="")
    elif not args.quiet:
        print(format_summary(analysis, written))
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
        refine=args.refine,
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


def _short_histogram(name: str, histogram) -> str:
    peaks = " ".join(f"{p:+.3f}" for p in histogram.peaks[:6]) or "none"
    more = f" (+{len(histogram.peaks) - 6})" if len(histogram.peaks) > 6 else ""
    mixture = f", mixture {len(histogram.mixture)}" if histogram.mixture is not None else ""
    return (
        f"  {name:<6} mean {histogram.mean:+.4f} std {histogram.std:.4f}; "
        f"{len(histogram.peaks)} peaks {peaks}{more}; {len(histogram.valleys)} valleys{mixture}"
    )


def format_summary(analysis, written: dict | None = None) -> str:
    """The one-screen summary printed after ``analyze`` (about 15 lines)."""
    mesh, curv = analysis.mesh, analysis.curvature
    topo = mesh.topology
    lines = [
        f"mesh       {Path(mesh.source or 'mesh').name}: {mesh.vertex_count} vertices, "
        f"{mesh.face_count} faces, mean edge {mesh.mean_edge_length:.4g}",
        f"topology   {topo['boundary_edge_count']} boundary edges, "
        f"{topo['non_manifold_edge_count']} non-manifold edges, "
        f"{mesh.repairs.components} components",
        f"repairs    {mesh.repairs.describe()}",
        f"curvature  {curv.rings}-ring Beniere estimator, {curv.undefined_count} undefined "
        "vertices",
        "histograms normalized curvature (x mean edge length):",
    ]
    lines += [_short_histogram(name, h) for name, h in analysis.histograms.items()]
    if analysis.segmentation is not None:
        regions = list(getattr(analysis.segmentation, "regions", []))
        kinds: dict[str, int] = {}
        for primitive in analysis.primitives or []:
            kind = primitive.get("type") if isinstance(primitive, dict) else primitive.type
            kinds[str(kind)] = kinds.get(str(kind), 0) + 1
        by_type = ", ".join(f"{n} {k}" for k, n in sorted(kinds.items()))
        lines.append(f"regions    {len(regions)}" + (f" ({by_type})" if by_type else ""))
    if analysis.quality is not None:
        verdict = (
            analysis.quality.get("verdict")
            if isinstance(analysis.quality, dict)
            else getattr(analysis.quality, "verdict", None)
        )
        lines.append(f"quality    {verdict}")
    timings = analysis.timings
    stages = {k: v for k, v in timings.items() if not k.startswith("write_") and k != "report"}
    writing = timings.get("report", sum(v for k, v in timings.items() if k.startswith("write_")))
    timing = ", ".join(f"{stage} {seconds:.3f}" for stage, seconds in stages.items())
    lines.append(f"time (s)   {timing}, writing {writing:.3f}")
    if written:
        lines.append("written    " + " ".join(sorted(Path(p).name for p in written.values())))
        lines.append(f"in         {Path(written['report']).parent}")
        if "html" in written:
            lines.append(f"open       {written['html']}")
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
        print("curvhist: interrupted", file=sys.stderr)
        return 130
    except BaseException as error:  # noqa: BLE001 - a Rust panic arrives as BaseException
        print(f"curvhist: internal error: {type(error).__name__}: {error}", file=sys.stderr)
        return EXIT_INTERNAL


def _one_line_warning(message, category, filename, lineno, file=None, line=None):
    print(f"curvhist: warning: {message}", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
