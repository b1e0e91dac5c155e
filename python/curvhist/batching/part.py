"""One part of a batch, as a Dask task runs it: analyse the mesh, write what
``curvhist analyze`` writes into a temporary folder, rename it into place, and return the
part's summary row. Every error of the part becomes a ``failed`` row; nothing is raised, so
one bad file never stops the batch (a worker that dies is Dask's to retry).

What moves between the client and a worker is small: the file's path and options in (with
the tolerance document when inspecting), one row out (a dict of about 35 numbers and short
strings, under 1 KB; an inspected part adds its judged features, about 0.12 KB each). The mesh
is read by the worker from a file system both can see.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
from pathlib import Path

from ..primitive_types import PRIMITIVE_TYPES, type_or_other

#: The per-stage timing columns, ``time_<stage>`` (seconds; None when the stage did not run).
STAGES = (
    "load",
    "topology",
    "curvature",
    "histograms",
    "segmentation",
    "primitives",
    "quality",
    "report",
)

#: Every summary column, in order.
COLUMNS = (
    "file",
    "content_hash",
    "status",
    "error",
    "faces",
    "regions",
    *(f"n_{kind}" for kind in PRIMITIVE_TYPES),
    "noise_sigma",
    "quality_verdict",
    "inspection_verdict",
    "n_out_of_tolerance",
    "n_features_missing",
    *(f"time_{stage}" for stage in STAGES),
    "time_inspect",
    "time_total",
    "worker",
    "source",
    "output",
)

ROW_FILE = "row.json"
MAX_ERROR_CHARS = 300


def empty_row(path: str, digest: str) -> dict:
    """A row with every column, all None but the file and its hash."""
    row = dict.fromkeys(COLUMNS)
    row.update(file=str(path), content_hash=digest)
    return row


def failed_row(path: str, digest: str, error: BaseException | str, worker=None) -> dict:
    """The row of a part that could not be analysed: status ``failed`` and the one-line error."""
    row = empty_row(path, digest)
    row.update(status="failed", error=one_line(error), worker=worker, source="computed")
    return row


def is_bad(row: dict) -> bool:
    """The part could not be analysed, or (when inspected) it failed its inspection: what
    ``--stop-on-fail`` stops the line for."""
    return row["status"] == "failed" or row.get("inspection_verdict") == "fail"


def one_line(error: BaseException | str) -> str:
    """An error as one line: the message (with the exception's type unless it is bad input)."""
    from ..errors import MeshError

    if isinstance(error, str):
        text = error
    elif isinstance(error, (MeshError, OSError, ValueError)):
        text = str(error) or type(error).__name__
    else:
        text = f"{type(error).__name__}: {error}"
    text = " ".join(text.split())
    return text if len(text) <= MAX_ERROR_CHARS else text[: MAX_ERROR_CHARS - 3] + "..."


def row_from_report(report: dict, path: str, digest: str) -> dict:
    """The summary row of a finished part, read from its ``report.json`` document."""
    row = empty_row(path, digest)
    regions = report.get("regions") or []
    types = [type_or_other(region.get("type")) for region in regions if region.get("type")]
    quality = report.get("quality") or {}
    timings = report.get("timings") or {}
    row.update(
        status="ok",
        error="",
        faces=(report.get("mesh") or {}).get("faces"),
        regions=(report.get("segmentation") or {}).get("region_count", len(regions)),
        noise_sigma=quality.get("noise_sigma"),
        quality_verdict=quality.get("verdict"),
    )
    for kind in PRIMITIVE_TYPES:
        row[f"n_{kind}"] = types.count(kind)
    for stage in STAGES:
        row[f"time_{stage}"] = timings.get(stage)
    return row


def finished_row(folder: Path, path: str, digest: str, inspection_key=None) -> dict | None:
    """The stored row of a part whose output folder is complete (the folder only gets its name
    once everything is written, ``row.json`` last) for the same content and the same
    inspection (``inspection_key``: nominal and tolerances, None without), marked
    ``resumed``; else None."""
    try:
        row = json.loads((folder / ROW_FILE).read_text())
    except (OSError, ValueError):
        return None
    if row.get("content_hash") != digest or row.get("status") != "ok":
        return None
    if row.get("inspection_key") != inspection_key:
        return None
    return {**empty_row(path, digest), **row, "file": str(path), "source": "resumed"}


def limit_rayon_threads() -> None:
    """Give rayon (the Rust core's thread pool) this worker's share of the cores, unless
    ``RAYON_NUM_THREADS`` is already set (a LocalCluster sets it; a ``dask worker`` started by
    hand may not). Must run before the core's first parallel call in this process."""
    if "RAYON_NUM_THREADS" in os.environ:
        return
    threads = 1
    try:
        from distributed import get_worker

        threads = get_worker().state.nthreads
    except (ImportError, ValueError, AttributeError):
        pass
    share = max(1, (os.cpu_count() or 1) // max(1, threads))
    os.environ["RAYON_NUM_THREADS"] = str(share)


def warm_up() -> None:
    """Import what every part needs (the pipeline, the report writer, matplotlib's Agg canvas:
    0.5-1.5 s) so that a worker pays it once when it starts, not inside its first part."""
    from .. import pipeline, report  # noqa: F401
    from ..plots import new_figure

    new_figure(1.0, 1.0)


def worker_name() -> str:
    """The Dask worker's address, or ``local`` outside a worker."""
    try:
        from distributed import get_worker

        return get_worker().address
    except (ImportError, ValueError):
        return "local"


def process_part(path: str, digest: str, folder: str, options: dict) -> dict:
    """Analyse one part into ``folder`` (written under a temporary name, then renamed) and
    return its summary row; any error of the part gives a ``failed`` row instead."""
    limit_rayon_threads()
    began, worker = time.perf_counter(), worker_name()
    target = Path(folder)
    target.parent.mkdir(parents=True, exist_ok=True)
    temporary = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
    try:
        report, analysis = _analyze_into(path, temporary, options)
        row = row_from_report(report, path, digest)
        if options.get("nominal"):
            from .inspection import INSPECT_FOLDER, inspect_into

            row.update(inspect_into(analysis, temporary / INSPECT_FOLDER, options))
            row["inspection_key"] = options["inspection_key"]
        row.update(time_total=time.perf_counter() - began, worker=worker, source="computed")
        row["output"] = str(target)
        (temporary / ROW_FILE).write_text(json.dumps(row, indent=1) + "\n")
        _move_into_place(temporary, target)
        return row
    except (KeyboardInterrupt, SystemExit):
        shutil.rmtree(temporary, ignore_errors=True)
        raise
    except BaseException as error:  # noqa: BLE001 - a Rust panic arrives as BaseException
        shutil.rmtree(temporary, ignore_errors=True)
        row = failed_row(path, digest, error, worker)
        row["time_total"] = time.perf_counter() - began
        return row


def _analyze_into(path: str, folder: Path, options: dict) -> tuple[dict, object]:
    """``curvhist analyze`` on one file into ``folder``; returns the report document and the
    pipeline result (its mesh, regions and primitives: the inspection reuses them)."""
    from ..pipeline import analyze
    from ..report import write_analysis

    result = analyze(path, rings=options.get("rings", 1))
    written = write_analysis(result, folder, html=options.get("html", True))
    return json.loads(Path(written["report"]).read_text()), result


def _move_into_place(temporary: Path, target: Path) -> None:
    """Rename the finished folder onto its name, replacing an older output of the part."""
    if target.exists():
        shutil.rmtree(target)
    os.replace(temporary, target)
