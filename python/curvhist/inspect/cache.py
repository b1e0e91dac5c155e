"""A measured nominal kept on disk (``curvhist inspect --nominal-cache DIR``).

A production line runs one ``curvhist inspect`` per part against one nominal. The nominal's
segmentation, primitives, refits and features were measured again on every run: at 1M faces
that was about half of an inspection (issue 11). With a cache folder, the first run stores the
measured nominal (its :class:`~.sheet.Sheet`, without the mesh, which the run has just read,
and without the nearest-point surface, rebuilt from the mesh); the next runs read it back.

An entry is keyed by the SHA-256 of the nominal's vertex and face arrays, its given labels (if
any), :data:`CACHE_VERSION` and the curvhist version: another mesh, other labels or another
release never read a stale entry. Entries are pickles, so the folder must be the user's own
(reading a pickle runs what it holds). An entry is written under a temporary name and renamed
(the project's rule for every file written): an interrupted or concurrent run leaves no
half-written entry; an entry that cannot be read is measured again and replaced.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from .sheet import Sheet, measure_part

#: Bumped whenever what a Sheet holds or how a nominal is measured changes.
CACHE_VERSION = 1


def nominal_key(mesh, labels=None) -> str:
    """The hex SHA-256 of the nominal (vertices, faces, labels) and the versions."""
    from .. import __version__

    digest = hashlib.sha256(f"curvhist {__version__} nominal cache {CACHE_VERSION}".encode())
    for array in (mesh.vertices, mesh.faces) + (() if labels is None else (labels,)):
        array = np.ascontiguousarray(array)
        digest.update(f"{array.dtype.str}{array.shape}".encode())
        digest.update(array.data)
    return digest.hexdigest()


def _read(path: Path, mesh) -> Sheet | None:
    try:
        with open(path, "rb") as handle:
            sheet = pickle.load(handle)
    except (OSError, pickle.UnpicklingError, EOFError, AttributeError, ImportError):
        return None
    if not isinstance(sheet, Sheet):
        return None
    sheet.mesh = mesh
    return sheet


def _write(path: Path, sheet: Sheet) -> None:
    """The sheet without its mesh and surface, under a temporary name, then renamed."""
    stored = replace(sheet, mesh=None, surface=None)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "wb") as out:
            pickle.dump(stored, out, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def cached_nominal(mesh, labels, folder) -> Sheet:
    """The measured nominal ``mesh`` (:func:`~.sheet.measure_part` with ``labels``): read
    from ``folder`` when an entry of it is there, else measured and stored there. Its
    ``timings`` then hold only ``cache_read`` (a read) or the measure and ``cache_write``."""
    from ..errors import MeshError

    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise MeshError(f"nominal cache folder {folder}: {error.strerror or error}") from None
    path = folder / f"{nominal_key(mesh, labels)}.pickle"
    start = time.perf_counter()
    sheet = _read(path, mesh) if path.is_file() else None
    if sheet is not None:
        sheet.timings = {"cache_read": time.perf_counter() - start}
        return sheet
    sheet = measure_part(mesh, labels, nominal=True)
    start = time.perf_counter()
    try:
        _write(path, sheet)
    except OSError as error:
        raise MeshError(f"nominal cache folder {folder}: {error.strerror or error}") from None
    sheet.timings["cache_write"] = time.perf_counter() - start
    return sheet
