"""Many parts at once: ``curvhist batch`` and :func:`curvhist.batch`, on Dask distributed
(the package is ``batching`` so that the name ``curvhist.batch`` stays the function).

Each part (a mesh file) is one Dask task that runs what ``curvhist analyze`` does and writes
its folder ``OUT/parts/<stem>-<hash>/`` (under a temporary name, renamed when complete, with
``row.json`` beside ``report.json``). The batch's summary, one row per part, goes to
``OUT/summary.parquet``, ``OUT/summary.csv`` and ``OUT/summary.html`` (the table and Shewhart
individuals charts of noise sigma and region count in scan order).

Modules: :mod:`.inputs` (files, folders, patterns; content hash), :mod:`.part` (the task and
its row), :mod:`.inspection` (the part against the nominal), :mod:`.summary` and
:mod:`.charts` (the summary files), :mod:`.engine` (cluster, submission, collection, stops,
the folder watch).

With ``--nominal`` (and ``--tolerances``) each part is also inspected against the nominal
(:mod:`.inspection`, through :mod:`curvhist.inspect`): its verdict and the number of features
out of tolerance are columns of the summary, every judged feature of every part goes to
``OUT/features.parquet`` and ``.csv``, and ``summary.html`` charts each key feature.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

from .charts import individuals_limits
from .part import COLUMNS, STAGES, process_part
from .summary import read_summary, write_summary

__all__ = [
    "COLUMNS",
    "STAGES",
    "batch",
    "format_verdict",
    "individuals_limits",
    "process_part",
    "read_summary",
    "write_summary",
]


def batch(
    inputs=(),
    output: str | os.PathLike = "batch-out",
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    nominal: str | os.PathLike | None = None,
    tolerances: str | os.PathLike | None = None,
    watch: str | os.PathLike | None = None,
    max_parts: int | None = None,
    stop_on_fail: bool = False,
    rings: int = 1,
    html: bool = True,
    progress: bool | None = None,
    verdicts=None,
) -> list[dict]:
    """Analyse many parts on Dask; return the summary table as a list of dicts, one per
    finished part in scan order, with the keys :data:`COLUMNS` (``pandas.DataFrame(rows)`` or
    ``pyarrow.parquet.read_table(OUT / "summary.parquet")`` give a data frame; pandas is not a
    dependency).

    ``inputs``: files, folders and glob patterns. ``workers``: LocalCluster processes (default
    one per core); ``scheduler``: address of an existing Dask scheduler instead (the workers
    must see the same file system). ``resume``: take parts whose content already has a complete
    output folder without recomputing them. ``nominal``: a mesh every part is also inspected
    against (what ``curvhist inspect --nominal`` writes goes to the part's ``inspect/``
    folder; the summary gets the inspection columns, ``features.parquet`` and a control chart
    per key feature), with ``tolerances`` (a TOML file as for inspect; default ISO 2768).
    ``watch``: a folder to keep watching for new
    complete files after ``inputs``, until SIGINT/SIGTERM or ``max_parts`` parts.
    ``stop_on_fail``: stop at the first failed part (not analysed, or failed its
    inspection). ``rings``, ``html``: as for ``analyze``.
    ``progress``: a bar on standard error (None: only on a terminal). ``verdicts``: a text
    stream for one line per finished part (the watch's default: standard output).

    A LocalCluster starts its workers by spawning fresh interpreters, which import the calling
    script's ``__main__``: in a script, call this under ``if __name__ == "__main__":``.
    """
    from .engine import Batch, dask_client, run_batch, run_watch

    out_dir = Path(output)
    if out_dir.exists() and not out_dir.is_dir():
        raise ValueError(f"output is not a folder: {output}")
    if not inputs and watch is None:
        raise ValueError("no input: give files, folders or patterns, or a folder to watch")
    if watch is not None and verdicts is None:
        verdicts = sys.stdout
    if tolerances is not None and nominal is None:
        raise ValueError("--tolerances needs --nominal (the part is inspected against it)")
    options = {"rings": rings, "html": html}
    if nominal is not None:
        from .inspection import inspection_options

        options.update(inspection_options(nominal, tolerances))
    reporter = _Reporter(progress, verdicts)
    with dask_client(workers, scheduler) as client:
        run = Batch(client, out_dir, options, resume=resume, reporter=reporter)
        try:
            if inputs:
                run_batch(run, inputs, stop_on_fail=stop_on_fail)
            if watch is not None and not (stop_on_fail and run.failed()):
                run_watch(run, watch, max_parts=max_parts, stop_on_fail=stop_on_fail)
        finally:
            reporter.close()
    return [{column: row.get(column) for column in COLUMNS} for row in run.finished_rows()]


def format_verdict(row: dict) -> str:
    """One line per part: status, file, faces, regions, noise sigma, quality, the inspection
    verdict when inspecting, seconds."""
    name = Path(row["file"]).name
    if row["status"] != "ok":
        return f"FAILED  {name}: {row['error']}"
    noise = row.get("noise_sigma")
    noise_text = "-" if noise is None else f"{noise:.3g}"
    seconds = row.get("time_total")
    timing = "resumed" if row.get("source") == "resumed" else f"{seconds or 0:.1f} s"
    inspection = ""
    if row.get("inspection_verdict"):
        inspection = (
            f", inspection {row['inspection_verdict']} "
            f"({row['n_out_of_tolerance']} out of tolerance)"
        )
    return (
        f"ok      {name}: {row['faces']} faces, {row['regions']} regions, "
        f"noise sigma {noise_text}, quality {row['quality_verdict']}{inspection} ({timing})"
    )


class _Reporter:
    """Per finished part: the progress line on a terminal, a verdict line when asked."""

    def __init__(self, progress: bool | None, verdicts):
        stream = sys.stderr
        if progress is None:
            progress = bool(getattr(stream, "isatty", lambda: False)())
        self.stream = stream if progress else None
        self.verdicts = verdicts
        self.started = time.monotonic()

    def __call__(self, row: dict, run) -> None:
        if self.verdicts is not None:
            if self.stream is not None:
                self.stream.write("\r\033[K")
            print(format_verdict(row), file=self.verdicts, flush=True)
        if self.stream is not None:
            self._draw(run)

    def _draw(self, run) -> None:
        total = len(run.rows)
        done = run.finished
        failed = sum(1 for row in run.rows.values() if row and row["status"] == "failed")
        filled = int(30 * done / total) if total else 0
        elapsed = time.monotonic() - self.started
        self.stream.write(
            f"\r\033[Kbatch [{'#' * filled}{'.' * (30 - filled)}] {done}/{total} parts, "
            f"{failed} failed, {elapsed:.0f} s"
        )
        self.stream.flush()

    def close(self) -> None:
        if self.stream is not None:
            self.stream.write("\n")
            self.stream.flush()
