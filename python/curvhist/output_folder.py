"""Output folders that hold one run's complete set of files, or nothing of it.

A run writes into a hidden staging folder beside the target (``.NAME.curvhist-PID-XXXX``) and
swaps it in when every file is written: the old folder is renamed away, the new one renamed
in, the old one removed. A failure or Ctrl-C before the swap removes the staging folder and
leaves the old folder as it was; the swap itself is two renames with Ctrl-C deferred.

What happens to a folder that is already there:

- it does not exist, or is empty: it is created (or replaced) by the run's set;
- it was written by curvhist (it holds the marker file :data:`MARKER`, or only file names
  curvhist writes): it is replaced as a whole, so no stale file of an earlier run remains;
- anything else (a folder holding files curvhist did not write): refused with a message
  before the analysis starts. curvhist never deletes files it did not write.

A run holds the lock file ``.NAME.curvhist-lock`` beside the target (created with
``O_EXCL``, holding the process id, removed on exit); a second run into the same folder is
refused while the first runs. A lock whose process no longer exists is stale and taken over.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import tempfile
import threading
from contextlib import contextmanager
from pathlib import Path

MARKER = ".curvhist"
"""The marker file in every folder curvhist writes (JSON: the files of the run)."""

KNOWN_FILES = frozenset(
    {
        MARKER,
        "report.json",
        "report.html",
        "curvature.npz",
        "curvature.ply",
        "histograms.png",
        "labels.npy",
        "segments.ply",
        "segments.json",
        "primitives.json",
        "inspect.json",
        "inspect.html",
        "deviations.ply",
        "surface_sample.npz",
    }
)
"""File names curvhist writes: a folder holding only these is taken as an earlier run's."""


class OutputFolderError(OSError):
    """The output folder cannot be written (a one-line message naming the folder)."""


def _message(error: OSError) -> str:
    """An OSError in plain words (no errno number, no temporary file name)."""
    return (error.strerror or str(error)).lower()


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, belongs to someone else
        return True
    return True


def _read_pid(path: Path) -> int | None:
    try:
        return int(path.read_text().strip() or "0") or None
    except (OSError, ValueError):
        return None


class OutputFolder:
    """The output folder ``path`` of one run (a context manager; re-entrant).

    Entering checks the folder can be written and takes the lock (both before any analysis,
    :class:`OutputFolderError` otherwise); :attr:`staging` is where the files go;
    :meth:`commit` swaps them in. Leaving without a commit removes the staging folder."""

    def __init__(self, path: str | os.PathLike, ends_command: bool = False):
        """``ends_command``: the command line's folder, whose swap ends the run (see
        :meth:`commit`); leave False when calling from Python."""
        self.ends_command = ends_command
        given = Path(path)  # "." or "a/..": the folder's own name is needed for the swap
        self.path = Path(os.path.abspath(given)) if given.name in ("", "..") else given
        self.lock = self.path.parent / f".{self.path.name}.curvhist-lock"
        self._depth = 0
        self._staging: Path | None = None

    # ---- entering and leaving ----------------------------------------------------------------

    def __enter__(self) -> OutputFolder:
        if self._depth == 0:
            self._check_target()
            self._take_lock()
            self._remove_abandoned_staging()
        self._depth += 1
        return self

    def __exit__(self, *exc) -> None:
        self._depth -= 1
        if self._depth == 0:
            self._discard_staging()
            self.lock.unlink(missing_ok=True)

    def _fail(self, what: str) -> OutputFolderError:
        return OutputFolderError(f"cannot write output folder {self.path}: {what}")

    def _check_target(self) -> None:
        if self.path.exists() and not self.path.is_dir():
            raise self._fail("it is a file, not a folder")
        existing = next(p for p in (self.path.parent, *self.path.parent.parents) if p.exists())
        if not existing.is_dir():
            raise self._fail(f"{existing} is a file, not a folder")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise self._fail(_message(error)) from None
        if not os.access(self.path.parent, os.W_OK | os.X_OK):
            raise self._fail(f"{self.path.parent} is not writable")
        if self.path.is_dir():
            if not os.access(self.path, os.W_OK | os.X_OK):
                raise self._fail("it is not writable")
            foreign = self._foreign_files()
            if foreign:
                raise self._fail(
                    f"it holds files curvhist did not write ({', '.join(foreign[:3])}"
                    f"{', ...' if len(foreign) > 3 else ''}); choose a new or empty folder"
                )

    def _foreign_files(self) -> list[str]:
        names = sorted(entry.name for entry in self.path.iterdir())
        if MARKER in names:
            return []
        return [name for name in names if name not in KNOWN_FILES]

    def _take_lock(self) -> None:
        for _ in range(2):
            try:
                handle = os.open(self.lock, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
            except FileExistsError:
                pid = _read_pid(self.lock)
                if pid is not None and pid != os.getpid() and _pid_alive(pid):
                    raise self._fail(
                        f"another curvhist run (process {pid}) is writing into it; "
                        f"wait for it, or remove {self.lock} if no run is active"
                    ) from None
                self.lock.unlink(missing_ok=True)  # stale: its process has gone
                continue
            except OSError as error:
                raise self._fail(_message(error)) from None
            with os.fdopen(handle, "w") as stream:
                stream.write(f"{os.getpid()}\n")
            return
        raise self._fail(f"could not take the lock {self.lock}")

    def _remove_abandoned_staging(self) -> None:
        """Staging folders of killed runs (their process has gone); we hold the lock."""
        for entry in self.path.parent.glob(f".{self.path.name}.curvhist-*-*"):
            pid_text = entry.name.rsplit(".curvhist-", 1)[1].split("-")[0]
            if entry.is_dir() and pid_text.isdigit() and not _pid_alive(int(pid_text)):
                shutil.rmtree(entry, ignore_errors=True)

    # ---- writing -----------------------------------------------------------------------------

    @property
    def staging(self) -> Path:
        """The staging folder (created on first use) where the run writes its files."""
        if self._depth == 0:
            raise RuntimeError("OutputFolder.staging used outside its `with` block")
        if self._staging is None:
            prefix = f".{self.path.name}.curvhist-{os.getpid()}-"
            try:
                self._staging = Path(tempfile.mkdtemp(prefix=prefix, dir=self.path.parent))
                os.chmod(self._staging, 0o777 & ~_current_umask())
            except OSError as error:
                raise self._fail(_message(error)) from None
        return self._staging

    def commit(self) -> None:
        """Swap the staging folder in: old folder renamed away, new one in, old removed.

        Ctrl-C during the two renames is held back. From Python it is raised after them
        (the new folder is in place). For the command line (``ends_command``) the swap is the
        end of the run: Ctrl-C from then on is ignored, so the command exits 0 with the whole
        folder, never 130 (or killed by the signal in the interpreter's teardown) with it."""
        staging = self.staging
        names = sorted(entry.name for entry in staging.iterdir())
        (staging / MARKER).write_text(json.dumps({"written_by": "curvhist", "files": names}))
        with _deferred_interrupt(ignore_after=self.ends_command):
            old = None
            if self.path.exists():
                old = self.path.parent / f"{staging.name}-old"
                os.rename(self.path, old)
            try:
                os.rename(staging, self.path)
            except OSError:
                if old is not None:
                    os.rename(old, self.path)
                raise
            self._staging = None
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)

    def _discard_staging(self) -> None:
        if self._staging is not None:
            shutil.rmtree(self._staging, ignore_errors=True)
            self._staging = None


def _current_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextmanager
def _deferred_interrupt(ignore_after: bool = False):
    """Ctrl-C inside the block is raised after it (the swap is not left half done); with
    ``ignore_after``, once the block has succeeded, Ctrl-C is dropped and ignored from then on
    (the handler is never given back)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received = []
    previous = signal.signal(signal.SIGINT, lambda *_: received.append(True))
    try:
        yield
    except BaseException:
        signal.signal(signal.SIGINT, previous)
        raise
    if ignore_after:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        return
    signal.signal(signal.SIGINT, previous)
    if received:
        raise KeyboardInterrupt


def held(folder: str | os.PathLike | OutputFolder) -> OutputFolder:
    """``folder`` as an :class:`OutputFolder` (the same object when it already is one)."""
    return folder if isinstance(folder, OutputFolder) else OutputFolder(folder)


__all__ = ["KNOWN_FILES", "MARKER", "OutputFolder", "OutputFolderError", "held"]
