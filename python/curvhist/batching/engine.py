"""Running the parts on Dask: the cluster, the submission of parts, the collection of their
rows as they finish, the summary, and the stops (Ctrl-C, SIGTERM, ``max_parts``, the first
failure with ``stop_on_fail``).

Dask's scheduler does the distribution: one task per part (keyed by the content hash), one
thread per worker, and when a worker dies mid-part the scheduler gives the part to another
worker (``distributed.scheduler.allowed-failures`` times, 3 by default; past that the part's
row says so). curvhist keeps no pool of its own.
"""

from __future__ import annotations

import contextlib
import logging
import os
import queue
import signal
import sys
import time
from pathlib import Path

from distributed import WorkerPlugin

from .inputs import content_hash, expand_inputs, is_mesh_file, part_folder_name
from .part import failed_row, finished_row, is_bad, one_line, process_part, warm_up
from .summary import write_summary

#: Seconds between summary rewrites while a long batch runs (a crash loses at most this much
#: of the summary; the part folders themselves are never lost) ...
SUMMARY_EVERY = 10.0
#: ... or this many times the last rewrite's seconds, if longer: the summary of a long batch
#: (the whole table and its charts) grows with the parts, and the client shares the machine
#: with the workers; rewriting it then takes at most 1/50 of a core.
SUMMARY_COST_FACTOR = 50.0


#: Worker settings of a LocalCluster, each measured on the parts of bench/bench_batch.py:
#:
#: * Dask's nanny sets ``MALLOC_TRIM_THRESHOLD_=65536`` in its workers to hand freed memory back
#:   to the system sooner; that also turns off glibc's adaptive mmap threshold, so every large
#:   numpy array of a part is mapped and faulted in afresh: 20-25% slower per part. Removed.
#: * The worker's statistical profiler samples the task thread's stack every 10 ms (for the
#:   dashboard, which a batch does not show): 19-21% more CPU seconds per part in the worker
#:   than in a plain loop with it, 4-4.5% without it. Off.
#: * Its other periodic work, for the dashboard and the memory limits: the event loop's tick
#:   (every 20 ms), the memory monitor (100 ms), the system monitor (500 ms): at 1 s, 1 s and 5 s
#:   the worker's CPU seconds per part go from 4.5% to 2.7% over the plain loop's (a worker
#:   still notices a part that runs out of memory within a second).
#:
#: Workers started by hand (``dask worker``, for ``--scheduler``) read the same settings from a
#: Dask configuration file: docs/batch.md has it.
WORKER_CONFIG = {
    "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
}


@contextlib.contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None):
    """A ``distributed.Client``: on ``scheduler`` (``tcp://HOST:PORT``) when given, else on a
    new ``LocalCluster`` of ``workers`` processes (default: one per core) with one Dask thread
    each and the cores shared out to rayon through ``RAYON_NUM_THREADS``, so that Dask threads
    x rayon threads never exceed the cores."""
    from distributed import Client

    if scheduler:
        with Client(scheduler, timeout="20s") as client:
            client.register_plugin(WarmUp())
            yield client
        return
    with local_cluster(workers) as cluster, Client(cluster) as client:
        client.register_plugin(WarmUp())
        yield client


class WarmUp(WorkerPlugin):
    """Runs :func:`~curvhist.batching.part.warm_up` on every worker, those that join later
    too, when it is registered (the parts' imports are then paid once per worker, before its
    first part)."""

    name = "curvhist-warm-up"

    def setup(self, worker) -> None:
        warm_up()


def local_cluster(workers: int | None = None):
    """A ``LocalCluster`` of ``workers`` single-threaded processes (default: one per core)."""
    import dask
    from distributed import LocalCluster

    cores = os.cpu_count() or 1
    workers = workers or cores
    with dask.config.set(WORKER_CONFIG):
        return LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            # the scheduler's HTTP routes (metrics, health) still listen: on a free port of
            # 127.0.0.1, not the default 8787 another cluster on the machine may hold
            scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"},
            silence_logs=logging.ERROR,
            env=worker_environment(max(1, cores // workers)),
        )


def worker_environment(rayon_threads: int) -> dict[str, str]:
    """Thread counts for a worker process: rayon's share, and one BLAS/OpenMP thread."""
    single = {name: "1" for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}
    return {"RAYON_NUM_THREADS": str(rayon_threads), **single}


class FolderWatch:
    """New complete mesh files in a folder: a file is taken once its size and modification
    time are the same at two polls in a row (a scan still being written keeps changing; one
    written elsewhere and renamed in is stable at once). Hidden names are skipped."""

    def __init__(self, folder: str | os.PathLike):
        self.folder = Path(folder)
        if not self.folder.is_dir():
            raise ValueError(f"watch folder not found: {folder}")
        self.seen: set[Path] = set()
        self.last: dict[Path, tuple[int, int]] = {}

    def poll(self) -> list[Path]:
        ready = []
        for path in sorted(self.folder.iterdir()):
            if path in self.seen or not is_mesh_file(path):
                continue
            try:
                stat = path.stat()
            except OSError:  # removed between the listing and now
                continue
            state = (stat.st_size, stat.st_mtime_ns)
            if self.last.get(path) == state:
                self.seen.add(path)
                ready.append(path.resolve())
            self.last[path] = state
        return ready


class Batch:
    """One run: parts submitted to ``client``, rows collected in submission order."""

    def __init__(self, client, out_dir: Path, options: dict, *, resume=False, reporter=None):
        self.client, self.out_dir, self.options = client, out_dir, options
        self.resume, self.reporter = resume, reporter
        self.rows: dict[str, dict | None] = {}  # file -> row (None while running)
        self.pending: dict[str, tuple[object, list[str]]] = {}  # task key -> future, files
        self.done: queue.SimpleQueue = queue.SimpleQueue()  # keys of finished tasks
        self.finished = 0
        self.written_at = time.monotonic()
        self.write_seconds = 0.0  # the last summary rewrite's

    # ---- submission ---------------------------------------------------------------------------

    def submit(self, path: Path, digest: str | OSError | None = None) -> None:
        """Queue one part (or take its finished output when resuming); ``digest``: its content
        hash when already computed (or the error that stopped it)."""
        name = str(path)
        if name in self.rows:
            return
        self.rows[name] = None
        try:
            digest = content_hash(path) if digest is None else digest
            if isinstance(digest, OSError):
                raise digest
        except OSError as error:
            return self._record([name], failed_row(name, "", error))
        folder = self.out_dir / "parts" / part_folder_name(path, digest)
        inspection = self.options.get("inspection_key")
        if self.resume and (row := finished_row(folder, name, digest, inspection)) is not None:
            return self._record([name], row)
        key = f"curvhist-part-{digest}"
        if key in self.pending:  # the same content under another name: analysed once
            self.pending[key][1].append(name)
            return
        future = self.client.submit(
            process_part, name, digest, str(folder), self.options, key=key, retries=0
        )
        self.pending[key] = (future, [name])
        future.add_done_callback(lambda done: self.done.put(done.key))

    # ---- collection ---------------------------------------------------------------------------

    def collect(self, timeout: float) -> None:
        """Wait up to ``timeout`` seconds for parts to finish and record their rows (the
        finished tasks' keys arrive through :attr:`done`, so a batch of many parts is not
        scanned at each wait)."""
        if not self.pending:
            time.sleep(timeout)
            return
        try:
            keys = [self.done.get(timeout=timeout)]
        except queue.Empty:
            return
        while not self.done.empty():
            keys.append(self.done.get())
        for key in keys:
            entry = self.pending.pop(key, None)
            if entry is None:  # cancelled, or the same key reported twice
                continue
            future, names = entry
            self._record(names, self._row_of(future, names[0]))
            future.release()

    def _row_of(self, future, name: str) -> dict:
        digest = future.key.removeprefix("curvhist-part-")
        try:
            return future.result()
        except Exception as error:  # noqa: BLE001 - e.g. KilledWorker: the part's row says so
            return failed_row(name, digest, one_line(error))

    def _record(self, names: list[str], row: dict) -> None:
        for name in names:
            self.rows[name] = {**row, "file": name}
            self.finished += 1
            if self.reporter is not None:
                self.reporter(self.rows[name], self)

    # ---- ending -------------------------------------------------------------------------------

    def cancel(self) -> None:
        futures = [future for future, _ in self.pending.values()]
        if futures:
            self.client.cancel(futures)
        self.pending.clear()

    def failed(self) -> bool:
        """A part failed: it could not be analysed, or it failed its inspection."""
        return any(row and is_bad(row) for row in self.rows.values())

    def finished_rows(self) -> list[dict]:
        return [row for row in self.rows.values() if row is not None]

    def write(self, force: bool = True) -> None:
        """Rewrite the summary files (when ``force``, else every :data:`SUMMARY_EVERY` s or
        :data:`SUMMARY_COST_FACTOR` times the last rewrite's seconds, the longer)."""
        every = max(SUMMARY_EVERY, SUMMARY_COST_FACTOR * self.write_seconds)
        if force or time.monotonic() - self.written_at >= every:
            began = time.monotonic()
            named = (self.options.get("tolerances") or {}).get("features") or {}
            write_summary(self.finished_rows(), self.out_dir, tuple(named))
            self.written_at = time.monotonic()
            self.write_seconds = self.written_at - began


class StopSignals:
    """While active (main thread only), SIGINT and SIGTERM ask the watch to stop after the
    parts in flight; a second signal stops at once (KeyboardInterrupt)."""

    def __init__(self):
        self.requested = False
        self.previous: dict = {}

    def __enter__(self):
        for number in (signal.SIGINT, signal.SIGTERM):
            try:
                self.previous[number] = signal.signal(number, self._handle)
            except ValueError:  # not the main thread: no handlers, stop by max_parts only
                break
        return self

    def _handle(self, number, frame):
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True

    def __exit__(self, *exc):
        for number, handler in self.previous.items():
            signal.signal(number, handler)
        return False


#: Threads hashing the input files in the client (hashlib releases the GIL on large blocks):
#: the client's hash of every file is the serial part of a batch (bench/bench_batch.py: 6.6 ms
#: of a 0.94 s part), which bounds the throughput on many workers.
HASH_THREADS = 4


def hashed(paths: list[Path]):
    """``(path, content hash or the OSError)`` of each path in order, hashed ahead by
    :data:`HASH_THREADS` threads."""
    from concurrent.futures import ThreadPoolExecutor

    def attempt(path: Path) -> str | OSError:
        try:
            return content_hash(path)
        except OSError as error:
            return error

    pool = ThreadPoolExecutor(HASH_THREADS, thread_name_prefix="curvhist-hash")
    try:
        yield from zip(paths, pool.map(attempt, paths))
    finally:
        pool.shutdown(wait=False, cancel_futures=True)


def run_batch(batch: Batch, inputs, *, stop_on_fail=False, poll=0.2) -> None:
    """Submit every input part and collect them all (or stop at the first failure)."""
    try:
        for path, digest in hashed(expand_inputs(inputs)):
            batch.submit(path, digest)
        while batch.pending and not (stop_on_fail and batch.failed()):
            batch.collect(poll)
            batch.write(force=False)
    except KeyboardInterrupt:
        batch.cancel()
        batch.write()
        print(
            f"curvhist: interrupted: {batch.finished} of {len(batch.rows)} parts finished, "
            f"summary in {batch.out_dir}",
            file=sys.stderr,
        )
        raise
    batch.cancel()
    batch.write()


def run_watch(batch: Batch, folder, *, max_parts=None, stop_on_fail=False, poll=0.5) -> None:
    """Process complete new files of ``folder`` until SIGINT/SIGTERM, ``max_parts`` parts or,
    with ``stop_on_fail``, the first failed part; the summary is rewritten after each part."""
    watch = FolderWatch(folder)
    try:
        with StopSignals() as signals:
            _watch_until_stopped(batch, watch, signals, max_parts, stop_on_fail, poll)
            if stop_on_fail and batch.failed():
                batch.cancel()
            while batch.pending:  # the parts in flight finish; a second signal cuts them short
                batch.collect(poll)
    finally:
        batch.cancel()
        batch.write()


def _watch_until_stopped(batch, watch, signals, max_parts, stop_on_fail, poll) -> None:
    while True:
        done = max_parts is not None and batch.finished >= max_parts
        if signals.requested or done or (stop_on_fail and batch.failed()):
            return
        for path in watch.poll():
            if max_parts is None or len(batch.rows) < max_parts:
                batch.submit(path)
        before = batch.finished
        batch.collect(poll)
        if batch.finished != before:
            batch.write()
