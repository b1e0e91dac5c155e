"""The argument parser: one small builder per subcommand. Every option's check is its argparse
``type`` (one message, before any work starts); defaults come from the library functions the
options go to, so they are defined once."""

from __future__ import annotations

import argparse
import inspect
import sys
from pathlib import Path

from .. import __version__
from ..curvature import CURVATURE_NAMES
from ..histogram import DEFAULT_BANDWIDTH, DEFAULT_BINS, DEFAULT_RANGE
from ..mesh import DEFAULT_WELD_TOLERANCE
from ..pipeline import analyze
from ..primitives import DEFAULT_RINGS as FIT_RINGS
from ..report.display import MAX_DISPLAY_FACES
from ..segment import DRIVERS, segment
from . import commands
from .batch_command import run_batch
from .inspect_command import add_inspect

EXIT_OK, EXIT_INTERNAL, EXIT_BAD_INPUT = 0, 1, 2

MESH_HELP = "input mesh: .stl, .ply, .obj or .off (ASCII or binary)"


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line, ``curvhist: error: ...``, exit code 2,
    like every other bad input."""

    def error(self, message: str):
        print(f"curvhist: error: {message} (see {self.prog} --help)", file=sys.stderr)
        sys.exit(EXIT_BAD_INPUT)


# ---- option types -----------------------------------------------------------------------------


def at_least(low: int):
    """An argparse type: an integer >= ``low``."""

    def check(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"must be at least {low}, got {value}")
        return value

    check.__name__ = f"integer >= {low}"
    return check


def positive_int(text: str) -> int:
    """An argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be positive, got {value}")
    return value


def curvature_file(text: str) -> str:
    """An argparse type: an output file ending in ``.npz`` or ``.ply``."""
    if Path(text).suffix.lower() not in (".npz", ".ply"):
        raise argparse.ArgumentTypeError(f"must end in .npz or .ply: {text}")
    return text


def weld_tolerance(text: str) -> float:
    """An argparse type: a share of the bounding-box diagonal in [0, 1)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not 0.0 <= value < 1.0:
        raise argparse.ArgumentTypeError(f"must be in [0, 1), got {value:g}")
    return value


def output_folder(text: str) -> str:
    """An argparse type: a folder, or a path where none exists yet."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"output is not a folder: {text}")
    return text


def length_unit(text: str) -> str:
    """An argparse type: a length unit name (mm, cm, m, um, in and their spellings)."""
    from ..report.units import unit_symbol

    try:
        return unit_symbol(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def _default(function, name: str):
    """The default of ``function``'s keyword ``name``: options take the library's defaults."""
    return inspect.signature(function).parameters[name].default


# ---- shared option groups ---------------------------------------------------------------------


def _add_mesh_argument(parser: argparse.ArgumentParser, *, rings: int | None = None) -> None:
    parser.add_argument("mesh", help=MESH_HELP)
    _add_weld_option(parser)
    rings = _default(analyze, "rings") if rings is None else rings
    parser.add_argument(
        "--rings",
        type=at_least(1),
        default=rings,
        help=f"curvature neighbourhood in graph rings (default {rings})",
    )


def _add_weld_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--weld-tolerance",
        type=weld_tolerance,
        default=None,
        metavar="SHARE",
        help="weld vertices closer than SHARE x the bounding-box diagonal (default "
        f"{DEFAULT_WELD_TOLERANCE:g}; 0: bit-identical copies only); see docs/loading.md",
    )


def _add_histogram_options(parser: argparse.ArgumentParser) -> None:
    """Histogram options; the core checks their values (one check, one message)."""
    parser.add_argument(
        "--bins",
        type=int,
        default=DEFAULT_BINS,
        help=f"number of bins (default {DEFAULT_BINS})",
    )
    parser.add_argument(
        "--range",
        type=float,
        nargs=2,
        default=DEFAULT_RANGE,
        metavar=("LO", "HI"),
        help=f"normalized curvature range (default {DEFAULT_RANGE[0]:g} {DEFAULT_RANGE[1]:g})",
    )
    parser.add_argument(
        "--bandwidth",
        type=float,
        default=DEFAULT_BANDWIDTH,
        help=f"Gaussian kernel deviation h (default {DEFAULT_BANDWIDTH})",
    )


def _add_region_arguments(parser: argparse.ArgumentParser) -> None:
    """Mesh, regions (``--labels`` or the segmentation) and the fitting curvature's rings."""
    _add_mesh_argument(parser, rings=FIT_RINGS)
    parser.add_argument(
        "--labels",
        metavar="NPY",
        help="per-face region labels (.npy, int; negative = none); default: curvhist.segment",
    )
    _add_refine_option(parser)


def _add_refine_option(parser: argparse.ArgumentParser) -> None:
    """The segmentation's refinement: fit-verified regions, or the paper's histogram only."""
    default = _default(segment, "refine")
    parser.add_argument(
        "--refine",
        choices=("fit", "none"),
        default=default,
        help="fit: regions verified, merged, split and bounded by fitted primitives; none: "
        f"the histogram-only segmentation of the paper (default {default})",
    )


def _add_output(parser: argparse.ArgumentParser, **kwargs) -> None:
    parser.add_argument("-o", "--output", required=True, **kwargs)


# ---- one builder per subcommand ---------------------------------------------------------------


def _new(subcommands, name: str, run, **texts) -> argparse.ArgumentParser:
    """A subcommand's parser (``help``, ``description`` in ``texts``) that runs ``run(args)``."""
    parser = subcommands.add_parser(name, **texts)
    parser.set_defaults(run=run)
    return parser


def _analyze(commands_: argparse._SubParsersAction) -> None:
    parser = _new(
        commands_,
        "analyze",
        commands.run_analyze,
        help="the whole job on one mesh, results into a folder",
        description="Load, repair, compute curvature, histograms and their analysis, "
        "segmentation, primitives and quality; write report.json, report.html, curvature.npz "
        "and histograms.png into DIR (and labels.npy, segments.ply when there are regions). "
        "Progress goes to standard error on a terminal. Exit codes: 0 success, 2 bad input, "
        "1 internal error.",
    )
    _add_mesh_argument(parser)
    _add_histogram_options(parser)
    _add_output(parser, type=output_folder, metavar="DIR", help="output folder")
    parser.add_argument(
        "--json", action="store_true", help="print report.json to standard output (no summary)"
    )
    parser.add_argument(
        "-q", "--quiet", action="store_true", help="no progress and no summary on success"
    )
    parser.add_argument(
        "--labels",
        metavar="NPY",
        help="per-face region labels (.npy, one integer per face of the mesh as loaded; "
        "negative = no region), e.g. ground truth or another tool's segmentation",
    )
    parser.add_argument(
        "--primitives",
        metavar="JSON",
        help="primitives of those regions, in the primitives.json format "
        '({"regions": [{"label", "type", "params", ...}]}); needs --labels',
    )
    parser.add_argument(
        "--max-display-faces",
        type=positive_int,
        default=MAX_DISPLAY_FACES,
        metavar="N",
        help="faces drawn at most in the HTML 3D view; bigger meshes are decimated for "
        f"display only (default {MAX_DISPLAY_FACES})",
    )
    parser.add_argument("--no-html", action="store_true", help="do not write report.html")
    _add_refine_option(parser)
    parser.add_argument(
        "--units",
        type=length_unit,
        default=None,
        metavar="UNIT",
        help="length unit of the mesh coordinates (mm, cm, m, um, in) when the file does not "
        "say (a PLY header comment 'comment units mm' does); default mm",
    )


def _curvature(commands_: argparse._SubParsersAction) -> None:
    parser = _new(
        commands_,
        "curvature",
        commands.run_curvature,
        help="per-vertex principal curvatures to .npz or .ply",
        description="Write kmin, kmax, mean, gauss (and directions, normals in .npz) per vertex.",
    )
    _add_mesh_argument(parser)
    _add_output(
        parser,
        type=curvature_file,
        metavar="OUT",
        help="output file: .npz (all fields) or .ply (scalar vertex properties)",
    )


def _histogram(commands_: argparse._SubParsersAction) -> None:
    parser = _new(
        commands_,
        "histogram",
        commands.run_histogram,
        help="one normalized curvature histogram, its peaks, valleys and mixture",
        description="Print a summary (or JSON) of one normalized KDE curvature histogram.",
    )
    _add_mesh_argument(parser)
    _add_histogram_options(parser)
    parser.add_argument(
        "--curvature",
        choices=CURVATURE_NAMES,
        default="mean",
        help="which curvature (default mean)",
    )
    parser.add_argument("--plot", metavar="PNG", help="also save a plot with peaks and valleys")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")


def _segment(commands_: argparse._SubParsersAction) -> None:
    parser = _new(
        commands_,
        "segment",
        commands.run_segment,
        help="segment a mesh into one-primitive regions (curvature histogram valleys)",
        description="Recursive segmentation by curvature histogram analysis (paper Sec. 4.1); "
        "write labels.npy (int32 per face), segments.ply (per-face colour and label) and "
        "segments.json (regions, adjacency, recursion tree) into DIR.",
    )
    parser.add_argument("mesh", help=MESH_HELP)
    _add_weld_option(parser)
    _add_output(parser, type=output_folder, metavar="DIR", help="output folder")
    parser.add_argument(
        "--keep-edges",
        action="store_true",
        help="leave edge faces unassigned (label -1) instead of handing them back",
    )
    parser.add_argument(
        "--rings",
        type=at_least(1),
        default=_default(segment, "rings"),
        help="curvature neighbourhood in graph rings (default: chosen from the histogram)",
    )
    driver = _default(segment, "curvature")
    parser.add_argument(
        "--curvature",
        choices=DRIVERS,
        default=driver,
        help=f"curvature driving the thresholds (default {driver})",
    )
    faces = _default(segment, "min_region_faces")
    parser.add_argument(
        "--min-region-faces",
        type=at_least(1),
        default=faces,
        help=f"interior faces a region needs (default {faces})",
    )
    _add_refine_option(parser)
    parser.add_argument("--json", action="store_true", help="print segments.json to stdout")
    parser.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")


def _primitives(commands_: argparse._SubParsersAction) -> None:
    parser = _new(
        commands_,
        "primitives",
        commands.run_primitives,
        help="primitive type, fitted parameters and noise per region",
        description="Detect and fit one primitive per region; write labels.npy and "
        "primitives.json (the synthetic README's prediction format) into DIR. Regions: "
        "--labels, else the segmentation (curvhist segment).",
    )
    _add_region_arguments(parser)
    _add_output(parser, type=output_folder, metavar="DIR", help="output folder")
    parser.add_argument(
        "--tolerances",
        choices=("adaptive", "fixed"),
        default="adaptive",
        help="adaptive (curvature histograms, eq. 7-9; default) or fixed (mesh analysis)",
    )
    parser.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")


def _quality(commands_: argparse._SubParsersAction) -> None:
    parser = _new(
        commands_,
        "quality",
        commands.run_quality,
        help="mesh quality (paper Tables 4a/4b, eq. 10) and noise sigma",
        description="Print the mixture and region curvature deviations, the eq. 10 verdict "
        "and the noise sigma (mesh units).",
    )
    _add_region_arguments(parser)
    parser.add_argument("--json", action="store_true", help="print JSON")


def _evaluate(commands_: argparse._SubParsersAction) -> None:
    parser = _new(
        commands_,
        "evaluate",
        commands.run_evaluate,
        help="score a predicted segmentation against ground truth",
        description="Compare per-face labels with a ground-truth part (synthetic set format or "
        "a labelled mesh): one-primitive share, Hungarian IoU matching, F1, over- "
        "and under-segmentation.",
    )
    parser.add_argument(
        "prediction",
        metavar="PRED",
        help="prediction folder with labels.npy (and optional pred.json), or a labels .npy file",
    )
    parser.add_argument(
        "ground_truth",
        metavar="GT",
        help="synthetic part: NAME, NAME.gt.json, NAME.ply or NAME.noise<s>.ply; "
        "labelled mesh: NAME.ply with a NAME.segments.json beside it",
    )
    parser.add_argument(
        "--pred-json", metavar="JSON", help="types/params/noise (default PRED/pred.json if present)"
    )
    parser.add_argument(
        "--variant",
        help="noise variant the prediction was made on (e.g. noise0.15, noise0.15s), to score "
        "noise_sigma (default: the variant named by GT)",
    )
    parser.add_argument(
        "--unit",
        choices=("group", "cad_face"),
        default="group",
        help="synthetic scoring unit (default group, the README's)",
    )
    parser.add_argument("--json", action="store_true", help="print the scores as JSON")


def _batch(commands_: argparse._SubParsersAction) -> None:
    parser = _new(
        commands_,
        "batch",
        run_batch,
        help="many parts on Dask: one analyze folder each, a summary table and control charts",
        description="Run analyze on every part (files, folders, glob patterns) as Dask tasks; "
        "each part's folder goes to DIR/parts/<name>-<hash>/, the summary (one row per part) "
        "to DIR/summary.parquet, .csv and .html. One bad file never stops the batch. "
        "Exit codes: 0 ran, 3 a part failed with --stop-on-fail, 2 bad input, 130 interrupted.",
    )
    parser.add_argument("inputs", nargs="*", metavar="INPUT", help="mesh files, folders, globs")
    _add_output(parser, type=output_folder, metavar="DIR", help="output folder")
    parser.add_argument(
        "--workers", type=positive_int, help="local Dask worker processes (default: one per core)"
    )
    parser.add_argument("--scheduler", metavar="ADDRESS", help="existing Dask scheduler tcp://H:P")
    parser.add_argument(
        "--resume", action="store_true", help="skip parts whose content has a complete output"
    )
    parser.add_argument(
        "--nominal", metavar="MESH", help="also inspect every part against this nominal"
    )
    parser.add_argument(
        "--tolerances", metavar="TOML", help="as for inspect (needs --nominal; default ISO 2768)"
    )
    parser.add_argument("--watch", metavar="FOLDER", help="then process new files as they come")
    parser.add_argument(
        "--max-parts", type=positive_int, metavar="N", help="stop watching after N parts"
    )
    parser.add_argument(
        "--stop-on-fail", action="store_true", help="stop at the first failed part (exit 3)"
    )
    parser.add_argument(
        "--rings", type=at_least(1), default=_default(analyze, "rings"), help="as for analyze"
    )
    parser.add_argument("--no-html", action="store_true", help="no report.html per part")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress, no summary line")


SUBCOMMANDS = (
    _analyze,
    _curvature,
    _histogram,
    _segment,
    _primitives,
    _quality,
    _evaluate,
    _batch,
    add_inspect,
)


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="curvhist",
        description="Curvature histograms of digitized triangle meshes (reverse engineering).",
    )
    parser.add_argument("--version", action="version", version=f"curvhist {__version__}")
    subcommands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for add in SUBCOMMANDS:
        add(subcommands)
    return parser
