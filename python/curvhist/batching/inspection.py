"""Inspection of each part against a nominal (``--nominal``, ``--tolerances``): what
``curvhist inspect`` does, through :mod:`curvhist.inspect`'s public API, into the part's
``inspect/`` folder, and the part's inspection columns and feature points.

The nominal is measured once per worker process (segmentation, fits and features of the
nominal mesh cost about as much as a part) and kept for the following parts; it is keyed by
its content hash, so a changed nominal file is measured afresh. The tolerances travel as the
parsed TOML document (a small dict), read and checked once by the client.
"""

from __future__ import annotations

import hashlib
import json
import time
from pathlib import Path

#: Per worker process: nominal content hash -> measured :class:`curvhist.inspect.Sheet`.
_NOMINAL_SHEETS: dict[str, object] = {}

#: The part's sub-folder with what ``curvhist inspect`` writes.
INSPECT_FOLDER = "inspect"

#: What a feature point keeps of an ``inspect.json`` feature row (for the charts and
#: ``features.parquet``).
POINT_KEYS = ("id", "kind", "unit", "nominal", "measured", "deviation", "U", "tolerance")


def inspection_options(nominal, tolerances) -> dict:
    """The part options of an inspection batch, checked here so that a missing nominal or a bad
    tolerance file is one error before any cluster starts: the nominal's path and content
    hash, the tolerance document, and ``inspection_key`` (what a resumed part must match)."""
    import tomllib

    from ..inspect import read_tolerances
    from .inputs import content_hash

    path = Path(nominal)
    if not path.is_file():
        raise ValueError(f"nominal not found: {nominal}")
    read_tolerances(tolerances)  # one-line MeshError when missing or not TOML
    document = tomllib.loads(Path(tolerances).read_text()) if tolerances else {}
    digest = content_hash(path)
    key_text = json.dumps([digest, document], sort_keys=True, default=str)
    return {
        "nominal": str(path.resolve()),
        "nominal_hash": digest,
        "tolerances": document,
        "inspection_key": hashlib.sha256(key_text.encode()).hexdigest()[:16],
    }


def nominal_sheet(path: str, digest: str):
    """The measured nominal (measured on this worker's first part, then reused)."""
    from ..inspect import measure_part
    from ..mesh import load

    sheet = _NOMINAL_SHEETS.get(digest)
    if sheet is None:
        sheet = measure_part(load(path), nominal=True)
        _NOMINAL_SHEETS.clear()  # one nominal per batch: keep only the current one
        _NOMINAL_SHEETS[digest] = sheet
    return sheet


def inspect_into(analysis, folder: Path, options: dict) -> dict:
    """``curvhist inspect`` of the analysed part (``analysis``: its
    :class:`~curvhist.pipeline.PipelineResult`, whose regions and primitives are reused)
    against the batch's nominal into ``folder``; returns the part's inspection columns and
    its ``features`` (feature points, see :func:`points`)."""
    from ..inspect import Tolerances, inspect_sheets, measure_part

    began = time.perf_counter()
    nominal = nominal_sheet(options["nominal"], options["nominal_hash"])
    scan = measure_part(analysis.mesh, analysis=analysis, features=False)
    document = inspect_sheets(scan, nominal, Tolerances(options["tolerances"]), folder)
    return {
        "inspection_verdict": document["verdict"],
        "n_out_of_tolerance": sum(row["decision"] == "fail" for row in document["features"]),
        "n_features_missing": len(document.get("missing") or []),
        "time_inspect": time.perf_counter() - began,
        "features": points(document),
    }


def points(document: dict) -> list[dict]:
    """The judged features of an ``inspect.json`` document, each with its value and limits
    (``out_of_tolerance``: the ISO 14253-1 decision is ``fail``)."""
    judged = [row for row in document["features"] if row.get("tolerance") is not None]
    return [
        {
            **{key: row.get(key) for key in POINT_KEYS},
            "decision": row["decision"],
            "out_of_tolerance": row["decision"] == "fail",
        }
        for row in judged
    ]
