"""Stage progress on a terminal: one live line per stage on standard error, nothing elsewhere.

The stages are single calls into the Rust core (which releases the GIL), so progress is shown
per stage: a bar over the planned stages, the running stage's name and its elapsed time,
redrawn ten times a second by a small thread; when the stage ends its line is replaced by its
final time. When the stream is not a terminal (a pipe, a file, CI) or ``enabled`` is False,
every method does nothing.
"""

from __future__ import annotations

import sys
import threading
import time
from typing import TextIO


class Progress:
    """Per-stage progress display.

    Parameters
    ----------
    stages : sequence of str
        The stage names planned, in order, for the bar (stages not listed still display).
    stream : text stream, default ``sys.stderr``
    enabled : bool or None, default None
        None shows progress only when ``stream`` is a terminal; False never.
    interval : float, default 0.1
        Seconds between redraws of the running stage's line.
    """

    def __init__(
        self,
        stages=(),
        stream: TextIO | None = None,
        enabled: bool | None = None,
        interval: float = 0.1,
    ):
        self.stream = stream if stream is not None else sys.stderr
        if enabled is None:
            enabled = bool(getattr(self.stream, "isatty", lambda: False)())
        self.enabled = enabled
        self.stages = list(stages)
        self.done = 0  # planned stages finished (a stage run twice counts once)
        self._finished: set[str] = set()
        self._began = time.perf_counter()
        self.interval = interval
        self._stage: str | None = None
        self._started = 0.0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()

    # ---- listener interface used by pipeline._Stopwatch and report writing ----

    def start(self, stage: str) -> None:
        if not self.enabled:
            return
        self.finish_current()
        with self._lock:
            self._stage, self._started = stage, time.perf_counter()
        self._draw()
        self._stop.clear()
        self._thread = threading.Thread(target=self._tick, name="curvhist-progress", daemon=True)
        self._thread.start()

    def finish(self, stage: str, seconds: float) -> None:
        if not self.enabled:
            return
        self._halt()
        with self._lock:
            self._stage = None
            if stage not in self._finished and (stage in self.stages or not self.stages):
                self._finished.add(stage)
                self.done += 1
        self._write(f"\r\x1b[2K  {stage:<16} {seconds:8.3f} s\n")

    def finish_current(self) -> None:
        """End a stage that was started but not finished (e.g. on an error)."""
        if self.enabled and self._stage is not None:
            self._halt()
            with self._lock:
                stage, self._stage = self._stage, None
            self._write(f"\r\x1b[2K  {stage:<16}  stopped\n")

    def close(self, completed: bool = True) -> None:
        """End the display; when ``completed`` and every planned stage ran, a last full bar."""
        self.finish_current()
        if self.enabled and completed and self.stages and self.done == len(self.stages):
            total, seconds = len(self.stages), time.perf_counter() - self._began
            self._write(f"\r\x1b[2K[{'#' * 20}] {total}/{total} done {seconds:6.1f} s\n")

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, exc_type, *exc) -> None:
        self.close(completed=exc_type is None)

    # ---- drawing ----

    def _halt(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None

    def _tick(self) -> None:
        while not self._stop.wait(self.interval):
            self._draw()

    def _draw(self) -> None:
        with self._lock:
            stage, started, done = self._stage, self._started, self.done
        if stage is None:
            return
        # the total is the planned count, fixed; an unplanned or repeated stage keeps the count
        total = len(self.stages) or done + 1
        width = 20
        filled = int(width * min(done, total) / total)
        bar = "#" * filled + "-" * (width - filled)
        elapsed = time.perf_counter() - started
        self._write(f"\r\x1b[2K[{bar}] {min(done + 1, total)}/{total} {stage} {elapsed:6.1f} s")

    def _write(self, text: str) -> None:
        try:
            self.stream.write(text)
            self.stream.flush()
        except (OSError, ValueError):  # closed or broken stream: progress is best effort
            self.enabled = False
