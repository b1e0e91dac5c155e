"""What each subcommand does: read the inputs, call the library, write, print a summary.

Options arrive checked by the parser's types; bad input raises :class:`~curvhist.MeshError`
(input that cannot be processed) or ``ValueError`` (a bad combination of options), which
:func:`curvhist.cli.main` turns into one line and exit code 2. The library is imported when a
command runs, so that ``curvhist --help`` stays fast.
"""

from __future__ import annotations

import json
from pathlib import Path

from ..errors import MeshError
from ..output_folder import OutputFolder
from .summaries import (
    format_evaluation,
    format_histogram,
    format_primitives,
    format_segmentation,
    format_summary,
)

EXIT_OK = 0


# ---- inputs -----------------------------------------------------------------------------------


def _read_primitives(path: str) -> list:
    """The ``regions`` of a ``primitives.json`` file; MeshError when it cannot be used."""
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


def _load(args):
    """The mesh of ``args.mesh``, refused (MeshError) when no curvature is defined on it."""
    from ..mesh import check_curvature_defined, load

    mesh = load(args.mesh, weld_tolerance=args.weld_tolerance)
    check_curvature_defined(mesh)
    return mesh


def _regions(args):
    """The mesh and its regions: ``--labels`` when given, else the segmentation."""
    from ..labels import read_labels
    from ..segment import segment

    mesh = _load(args)
    if args.labels:
        return mesh, read_labels(args.labels, mesh.face_count)
    return mesh, segment(mesh, refine=args.refine)  # as `curvhist segment` does


def _histogram_options(args) -> dict:
    return {"bins": args.bins, "range": tuple(args.range), "bandwidth": args.bandwidth}


# ---- subcommands ------------------------------------------------------------------------------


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


def _planned_stages(args) -> list[str]:
    """The stages ``analyze`` will run, in order, for the progress bar."""
    stages = ["load", "topology", "curvature", "histograms"]
    stages += ["regions"] if args.labels else ["segmentation"]
    stages += [] if args.primitives else ["primitives", "quality"]
    stages += ["write labels", "write curvature", "write png"]
    stages += ["write decimate", "write html"] * (not args.no_html)
    return stages


def run_analyze(args) -> int:
    from ..labels import read_labels
    from ..pipeline import analyze
    from ..progress import Progress
    from ..report import preload, write_analysis
    from ..report.writer import EarlyWrites

    if args.primitives and not args.labels:
        raise ValueError("--primitives needs --labels (the regions they belong to)")
    labels = read_labels(args.labels) if args.labels else None
    primitives = _read_primitives(args.primitives) if args.primitives else None
    with (
        OutputFolder(args.output, ends_command=True) as folder,
        Progress(_planned_stages(args), enabled=False if args.quiet else None) as progress,
        EarlyWrites(folder) as early,  # curvature.npz, written while the regions are computed
    ):
        # the writers' libraries import during the Rust stages (which release the GIL),
        # once the segmentation's memory peak is over
        stages = _planned_stages(args)
        after_regions = stages[stages.index("regions" if args.labels else "segmentation") + 1]
        result = analyze(
            args.mesh,
            weld_tolerance=args.weld_tolerance,
            rings=args.rings,
            **_histogram_options(args),
            labels=labels,
            labels_source=f"labels file {Path(args.labels).name}" if args.labels else "labels",
            refine=args.refine,
            fit_primitives=not args.primitives,
            progress=_StageHooks(progress, {after_regions: preload}),
            on_curvature_ready=early.start,
            keep_curvature=False,  # written to curvature.npz by `early`
        )
        if primitives is not None:
            result.primitives = primitives
        written = write_analysis(
            result,
            folder,
            html=not args.no_html,
            max_display_faces=args.max_display_faces,
            progress=progress,
            units=args.units,
            early=early,
        )
        if args.json:  # read while the folder is still ours
            report_text = Path(written["report"]).read_text()
    if args.json:
        print(report_text, end="")
    elif not args.quiet:
        print(format_summary(result, written))
    return EXIT_OK


def run_curvature(args) -> int:
    from ..curvature import curvature
    from ..pipeline import PipelineResult
    from ..report import write_curvature

    mesh = _load(args)
    curv = curvature(mesh, rings=args.rings)
    write_curvature(args.output, PipelineResult(mesh, curv, histograms={}))
    return EXIT_OK


def run_histogram(args) -> int:
    from ..curvature import curvature
    from ..histogram import histogram
    from ..plots import save_histogram_figure
    from ..report import dumps

    curv = curvature(_load(args), rings=args.rings)
    options = _histogram_options(args)
    chosen = histogram(
        curv.normalized(args.curvature), options["bins"], options["range"], options["bandwidth"]
    )
    if args.plot:
        save_histogram_figure({args.curvature: chosen}, args.plot, title=Path(args.mesh).name)
    if args.json:
        print(dumps(chosen.summary()))
    else:
        print(format_histogram(args.curvature, chosen))
    return EXIT_OK


def run_segment(args) -> int:
    from ..segment import segment, write_segmentation

    # Checked and locked before the work; its swap ends the command (Ctrl-C then ignored).
    with OutputFolder(args.output, ends_command=True) as folder:
        mesh = _load(args)
        result = segment(
            mesh,
            rings=args.rings,
            keep_edges=args.keep_edges,
            curvature=args.curvature,
            min_region_faces=args.min_region_faces,
            refine=args.refine,
        )
        written = write_segmentation(result, mesh, folder)
    if args.json:
        print(written["json"].read_text(), end="")
    elif not args.quiet:
        print(format_segmentation(Path(args.mesh).name, result, written))
    return EXIT_OK


def run_primitives(args) -> int:
    from ..io import atomic_path
    from ..primitives import primitives
    from ..report.files import write_label_array

    # Checked and locked before the work; its swap ends the command (Ctrl-C then ignored).
    with OutputFolder(args.output, ends_command=True) as folder:
        mesh, labels = _regions(args)
        found = primitives(mesh, labels, rings=args.rings, mode=args.tolerances)
        staging = folder.staging
        write_label_array(staging / "labels.npy", found.labels.astype("int64"))
        with atomic_path(staging / "primitives.json") as tmp:
            tmp.write_text(json.dumps(found.to_json(), indent=2) + "\n")
        folder.commit()
    if not args.quiet:
        out = folder.path
        print(format_primitives(found, [out / "labels.npy", out / "primitives.json"]))
    return EXIT_OK


def run_quality(args) -> int:
    from ..quality import quality

    mesh, labels = _regions(args)
    result = quality(mesh, labels, rings=args.rings)
    if args.json:
        print(json.dumps(result.to_dict(), indent=2))
    else:
        print(f"mesh      {Path(args.mesh).name}: {mesh.face_count} faces")
        print(result.describe())
    return EXIT_OK


def _prediction_files(prediction: Path, pred_json):
    """``(labels.npy, pred.json or None)`` of a prediction folder or labels file."""
    if prediction.is_dir():
        labels = prediction / "labels.npy"
        if not labels.is_file():
            raise MeshError(f"prediction folder {prediction} has no labels.npy")
        if pred_json is None and (prediction / "pred.json").is_file():
            pred_json = prediction / "pred.json"
        return labels, pred_json
    if prediction.is_file():
        return prediction, pred_json
    raise MeshError(f"prediction not found: {prediction}")


def run_evaluate(args) -> int:
    """``curvhist evaluate``: prints a summary (or JSON) of the scores."""
    from ..evaluate import evaluate_files

    labels, pred_json = _prediction_files(Path(args.prediction), args.pred_json)
    result = evaluate_files(labels, args.ground_truth, pred_json, args.variant, unit=args.unit)
    if args.json:
        print(json.dumps(result, indent=1, allow_nan=False))
    else:
        print(format_evaluation(result))
    return EXIT_OK
