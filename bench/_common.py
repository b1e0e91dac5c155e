"""What every benchmark script shares: the machine description (one key set), where the shared
data is, timing, and JSON output (printed, and written to a file when asked).

Import it from a script in this folder (``from _common import ...``); a script's own folder is
on ``sys.path`` when it runs.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]

#: Environment variables that name a data folder, by the folder's name under ``shared/data``.
DATA_VARIABLES = {"synthetic": "CURVHIST_SYNTHETIC", "real": "CURVHIST_REAL"}


def shared_data(name: str = "") -> Path:
    """``shared/data/NAME`` beside the repository (or beside its worktree's folder), unless
    the environment names the folder (``CURVHIST_SYNTHETIC``, ``CURVHIST_REAL``). The path may
    not exist: scripts say so when they look."""
    variable = DATA_VARIABLES.get(name)
    if variable and os.environ.get(variable):
        return Path(os.environ[variable])
    candidates = [base / "shared" / "data" / name for base in (REPO.parent, REPO.parent.parent)]
    return next((path for path in candidates if path.is_dir()), candidates[0])


def machine_info() -> dict:
    """The machine a figure was measured on: CPU model, cores (all and available to this
    process), the rayon thread setting, the load when the run started, Python, numpy and the
    platform."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        affinity = len(os.sched_getaffinity(0))
    except AttributeError:
        affinity = None
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "cores_available": affinity,
        "RAYON_NUM_THREADS": os.environ.get("RAYON_NUM_THREADS"),
        "load_average_at_start": [round(x, 2) for x in os.getloadavg()],
        "python": platform.python_version(),
        "numpy": np.__version__,
        "platform": platform.platform(),
    }


def timed(function, *args, **kwargs):
    """``(function(*args, **kwargs), wall seconds)``."""
    start = time.perf_counter()
    result = function(*args, **kwargs)
    return result, time.perf_counter() - start


def median_seconds(work, runs: int):
    """``(median wall seconds, last result)`` of ``runs`` calls of ``work()``."""
    times, result = [], None
    for _ in range(runs):
        result, seconds = timed(work)
        times.append(seconds)
    return statistics.median(times), result


def add_json_out(parser: argparse.ArgumentParser, *names: str) -> None:
    """The ``--json-out FILE`` option (other spellings in ``names``, e.g. ``--out``)."""
    parser.add_argument(
        *(names or ("--json-out",)),
        dest="json_out",
        type=Path,
        metavar="FILE",
        help="also write the JSON document to FILE",
    )


def emit(document: dict, json_out: Path | None = None, **dumps) -> str:
    """Print ``document`` as indented JSON and, when ``json_out`` is given, write it there
    (its folder created). Returns the text."""
    text = json.dumps(document, indent=dumps.pop("indent", 2), **dumps)
    print(text, flush=True)
    if json_out:
        json_out = Path(json_out)
        json_out.parent.mkdir(parents=True, exist_ok=True)
        json_out.write_text(text + "\n")
    return text
