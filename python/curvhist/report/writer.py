"""Writing a pipeline result into a folder: every output file, ``report.json`` last.

The writer does not change the result it is given: the histogram it adds for the
segmentation's curvature and the write timings go into a copy.
"""

from __future__ import annotations

import os
import threading
import time
from dataclasses import replace
from pathlib import Path

from ..output_folder import held
from ..pipeline import with_driver_histogram
from .display import MAX_DISPLAY_FACES, decimate_for_display
from .document import build_report, region_table, segmentation_driver
from .files import write_curvature, write_histogram_png, write_json, write_labels
from .html import write_html


def preload() -> threading.Thread:
    """Read what the writers need besides numpy (plotly.js for the page, Pillow and the
    figure's font) in a background thread, so that it overlaps the analysis (whose Rust
    stages release the GIL) instead of adding to the report's time. About 6 MB: started after
    the segmentation, whose memory peak it would otherwise raise. Returns the started thread;
    joining it is optional."""

    def work():
        try:
            from ..plots import preload_font
            from .html import plotly_js

            plotly_js()
            preload_font()
        except Exception:  # noqa: BLE001 - the writers import again and report any error
            pass

    thread = threading.Thread(target=work, name="curvhist-preload", daemon=True)
    thread.start()
    return thread


class EarlyWrites:
    """The file that needs only the mesh and its curvature, ``curvature.npz``, written by a
    background thread into ``out_dir`` (a folder, or a held
    :class:`~curvhist.output_folder.OutputFolder`: its staging folder) as soon as the
    pipeline has them (:meth:`start`, the ``on_curvature_ready`` hook of
    :func:`~curvhist.pipeline.analyze`), while the segmentation runs in Rust (which releases
    the GIL and leaves part of the second core idle) instead of after the analysis. Hand it
    to :func:`write_analysis` (``early=``), which then writes only what is left.

    The 3D view's decimation was tried here too and left out: its result, held through the
    segmentation, raised the 1M-triangle peak by about 9 bytes per triangle.

    A context manager: leaving it waits for the job running (a fraction of a second) and drops
    the others, so that nothing is written into a folder being removed after an error or a
    Ctrl-C."""

    def __init__(self, out_dir, *, curvature_file=True):
        self._target = out_dir  # an OutputFolder makes its staging folder on first use
        self.curvature_file = curvature_file
        self.timer = _Timer()
        self._pool = None
        self._jobs: dict = {}

    @property
    def out_dir(self) -> Path:
        return Path(getattr(self._target, "staging", self._target))

    def __enter__(self) -> EarlyWrites:
        return self

    def __exit__(self, *exc) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)

    def start(self, result) -> None:
        """Queue the work on ``result`` (a pipeline result with its mesh and curvature)."""
        from concurrent.futures import ThreadPoolExecutor

        self._pool = ThreadPoolExecutor(1, thread_name_prefix="curvhist-early")
        run = self._pool.submit
        if self.curvature_file:
            path = self.out_dir / "curvature.npz"
            # a copy of the result that holds the curvature as it is now: the pipeline may
            # replace its own by a leaner one meanwhile (``analyze(keep_curvature=False)``)
            frozen = replace(result)
            job = run(self.timer.run, "curvature", lambda: write_curvature(path, frozen) or path)
            self._jobs["curvature"] = job

    def done(self, kind: str, out_dir: Path):
        """The result of job ``kind`` once it has finished ("curvature": the path written),
        its error raised here; None when it was not queued for ``out_dir``."""
        job = self._jobs.get(kind)
        if job is None or Path(out_dir) != self.out_dir:
            return None
        return job.result()


class WrittenFiles(dict):
    """The paths written, by kind (a dict: ``report``, ``curvature``, ``histograms``, ``html``,
    ``labels``, ``segments``), and ``timings``: the stage timings of the result followed by
    the seconds of each write (``write_<kind>``) and of the whole report (``report``), as in
    ``report.json``."""

    def __init__(self, paths: dict[str, Path], timings: dict[str, float]):
        super().__init__(paths)
        self.timings = timings

    def moved_to(self, folder: Path) -> WrittenFiles:
        """The same files in ``folder`` (where the staging folder was swapped in)."""
        return WrittenFiles({kind: folder / path.name for kind, path in self.items()}, self.timings)


class _Timer:
    """Times the writes into ``timings`` as ``write_<kind>`` and tells ``progress``."""

    def __init__(self, progress=None):
        self.progress = progress
        self.timings: dict[str, float] = {}

    def run(self, kind: str, function):
        if self.progress is not None:
            self.progress.start(f"write {kind}")
        start = time.perf_counter()
        result = function()
        self.timings[f"write_{kind}"] = time.perf_counter() - start
        if self.progress is not None:
            self.progress.finish(f"write {kind}", self.timings[f"write_{kind}"])
        return result

    def add(self, timings: dict[str, float]) -> None:
        """Timings of writes made elsewhere (another thread), told to ``progress`` now."""
        for key, seconds in timings.items():
            self.timings[key] = seconds
            if self.progress is not None:
                stage = key.replace("write_", "write ", 1)
                self.progress.start(stage)
                self.progress.finish(stage, seconds)


def write_analysis(
    result,
    out_dir: str | os.PathLike,
    *,
    html: bool = True,
    png: bool = True,
    curvature_file: bool = True,
    max_display_faces: int | None = None,
    progress=None,
    units: str | None = None,
    early: EarlyWrites | None = None,
) -> WrittenFiles:
    """Write a :class:`~curvhist.pipeline.PipelineResult` into ``out_dir``; return the paths
    by kind (:class:`WrittenFiles`, which also holds the timings).

    Always ``report.json`` (last, so that its presence means the run finished);
    ``curvature.npz`` unless ``curvature_file`` is False; ``histograms.png`` unless ``png`` is
    False; ``report.html`` unless ``html`` is False (display decimated to
    ``max_display_faces``, default :data:`~curvhist.report.display.MAX_DISPLAY_FACES`);
    ``labels.npy`` and ``segments.ply`` when the result has a segmentation. The time of each
    write goes into the report's timings as ``write_<kind>`` (``report.json``'s own excepted).
    ``result`` is not changed. ``units``: the length unit when the file does not say one
    (default mm; see :mod:`curvhist.report.units`). ``early``: the :class:`EarlyWrites`
    started during the analysis, whose files are not written again.

    ``out_dir`` (a path or a held :class:`~curvhist.output_folder.OutputFolder`) ends up
    holding this run's files and nothing else: they are written into a staging folder beside
    it and swapped in at the end (see :mod:`curvhist.output_folder` for a folder that holds
    files curvhist did not write: refused).
    """
    with held(out_dir) as folder:
        options = (html, png, curvature_file, max_display_faces, units)
        written = _write_files(result, folder.staging, options, progress, early)
        folder.commit()
    return written.moved_to(folder.path)


def _write_files(result, out_dir: Path, options: tuple, progress, early) -> WrittenFiles:
    """Every file of :func:`write_analysis` into the (staging) folder ``out_dir``."""
    html, png, curvature_file, max_display_faces, units = options
    early = early or EarlyWrites(out_dir, curvature_file=False)
    began = time.perf_counter()
    timer = _Timer(progress)
    written: dict[str, Path] = {}
    result = with_driver_histogram(result)
    regions = region_table(result)
    from concurrent.futures import ThreadPoolExecutor

    # The array files and the 3D view's decimation are mostly numpy and file writes, which
    # release the GIL: each is made by a thread of its own while this one draws the figure and
    # builds the pages.
    arrays_timer = _Timer()  # the progress display shows one stage at a time: told below
    with ThreadPoolExecutor(2, thread_name_prefix="curvhist-write") as pool:
        arrays = pool.submit(
            _write_arrays, result, regions, out_dir, curvature_file, arrays_timer, early
        )
        view = _decimate_in(pool, result, regions, max_display_faces, timer) if html else None
        report = _write_pages(result, regions, out_dir, options, timer, written, view)
        written.update(arrays.result())
    timer.add(arrays_timer.timings)
    timer.add(early.timer.timings)  # told to the progress display now
    # the whole report but its own JSON encoding and write (a few ms)
    timer.timings["report"] = time.perf_counter() - began
    report["timings"].update(timer.timings)
    write_json(written["report"], report)
    return WrittenFiles(written, {**result.timings, **timer.timings})


def _decimate_in(pool, result, regions, max_display_faces: int | None, timer):
    """Start the 3D view's decimation in ``pool``; returns the function that waits for its
    :class:`~curvhist.report.display.DisplayMesh` (its time then added to ``timer``)."""
    limit = MAX_DISPLAY_FACES if max_display_faces is None else max_display_faces
    own_timer = _Timer()
    job = pool.submit(
        own_timer.run, "decimate", lambda: decimate_for_display(result, regions, limit)
    )

    def wait():
        view = job.result()
        timer.add(own_timer.timings)
        return view

    return wait


def _write_arrays(result, regions, out_dir: Path, curvature_file: bool, timer, early) -> dict:
    """``labels.npy``, ``segments.ply`` and ``curvature.npz`` (unless ``early`` wrote it);
    their paths by kind."""
    written: dict[str, Path] = {}
    if regions is not None:
        written.update(timer.run("labels", lambda: write_labels(result, regions, out_dir)))
    if curvature_file:
        written["curvature"] = out_dir / "curvature.npz"
        if early.done("curvature", out_dir) is None:
            timer.run("curvature", lambda: write_curvature(written["curvature"], result))
    return written


def _write_pages(
    result, regions, out_dir: Path, options: tuple, timer, written: dict, decimated
) -> dict:
    """``histograms.png`` and ``report.html`` (paths added to ``written``; ``decimated``:
    waits for the 3D view's :class:`~curvhist.report.display.DisplayMesh`, None without the
    page); returns the report document (not yet written)."""
    html, png, curvature_file, max_display_faces, units = options
    if regions is not None:  # their names, for the report's file list
        written.update({"labels": out_dir / "labels.npy", "segments": out_dir / "segments.ply"})
    if curvature_file:
        written["curvature"] = out_dir / "curvature.npz"
    if png:
        written["histograms"] = out_dir / "histograms.png"
        driver, thresholds = segmentation_driver(result)
        timer.run(
            "png", lambda: write_histogram_png(written["histograms"], result, driver, thresholds)
        )
    written["report"] = out_dir / "report.json"
    display = view = None
    if html:
        written["html"] = out_dir / "report.html"
        view = decimated()
        display = view.info
    files = {kind: path.name for kind, path in written.items()}
    result = replace(result, timings={**result.timings, **timer.timings})
    report = build_report(result, regions=regions, display=display, files=files, units=units)
    if html:
        timer.run("html", lambda: write_html(written["html"], report, result, view))
    return report
