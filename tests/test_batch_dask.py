"""Batches on real Dask clusters: a LocalCluster of two workers, a scheduler and a worker
started as separate processes, a worker killed mid-batch, Ctrl-C then ``--resume``, the
folder watch, and an inspection batch against a nominal. Parts are small generated meshes (a
few thousand faces), without report.html."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

import curvhist
from batch_support import chamfered_box, free_port, write_box_parts, write_parts
from curvhist.batching import read_summary

pytest.importorskip("distributed")
pytest.importorskip("pyarrow")


def _dask_command(*args: str) -> list[str]:
    """``dask ARGS`` from this interpreter's environment."""
    return [str(Path(sys.executable).with_name("dask")), *args]


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "curvhist.cli", "batch", *args]


def _wait_for(condition, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.1)


def _files(rows) -> list[str]:
    return sorted(Path(row["file"]).name for row in rows)


def test_local_cluster_two_workers_with_a_corrupt_file(tmp_path):
    paths = write_parts(tmp_path / "in", 4, corrupt=True)
    rows = curvhist.batch([tmp_path / "in"], tmp_path / "out", workers=2, html=False)
    assert _files(rows) == sorted(p.name for p in paths)
    by_name = {Path(row["file"]).name: row for row in rows}
    assert by_name["broken.ply"]["status"] == "failed" and by_name["broken.ply"]["error"]
    good = [row for row in rows if row["file"] != str(paths[-1].resolve())]
    assert all(row["status"] == "ok" and row["faces"] > 0 for row in good)
    assert all(Path(row["output"], "report.json").is_file() for row in good)
    assert all(row["worker"].startswith("tcp://") for row in rows)
    assert read_summary(tmp_path / "out") == rows
    assert (tmp_path / "out" / "summary.csv").is_file()
    assert (tmp_path / "out" / "summary.html").is_file()
    leftovers = [p for p in (tmp_path / "out" / "parts").iterdir() if p.name.startswith(".")]
    assert leftovers == []


def test_inspection_batch_against_a_nominal_fails_the_stretched_part(tmp_path):
    import pyarrow.parquet as pq

    from curvhist.io import write_ply

    paths = write_box_parts(tmp_path / "in", 5, stretched=3)
    nominal = tmp_path / "nominal.ply"
    write_ply(nominal, *chamfered_box())
    out = tmp_path / "out"
    rows = curvhist.batch([tmp_path / "in"], out, workers=2, html=False, nominal=nominal)
    assert [Path(row["file"]).name for row in rows] == [p.name for p in paths]  # scan order
    assert all(row["status"] == "ok" for row in rows)
    verdicts = [row["inspection_verdict"] for row in rows]
    assert verdicts[3] == "fail" and rows[3]["n_out_of_tolerance"] >= 1
    assert all(v != "fail" for i, v in enumerate(verdicts) if i != 3)
    assert [row["n_out_of_tolerance"] == 0 for row in rows] == [True, True, True, False, True]
    assert all(Path(row["output"], "inspect", "inspect.json").is_file() for row in rows)
    assert read_summary(out) == rows
    points = pq.read_table(out / "features.parquet").to_pylist()
    failed = [point for point in points if point["out_of_tolerance"]]
    assert {point["position"] for point in failed} == {3}
    # the 40 mm length, 1 mm too long (ISO 2768-1 m: +-0.3 mm)
    assert any(p["kind"] == "distance" and abs(p["deviation"] - 1.0) < 0.05 for p in failed)
    page = (out / "summary.html").read_text()
    fid = next(p["id"] for p in failed if p["kind"] == "distance")
    assert f"{fid}: out of tolerance: #3;" in page  # its chart marks part #3
    assert page.count("<svg") >= 3  # noise sigma, region count and the key features


@pytest.fixture
def external_cluster(tmp_path):
    """``dask scheduler`` and one ``dask worker`` on 127.0.0.1, as separate processes."""
    address = f"tcp://127.0.0.1:{free_port()}"
    port = address.rsplit(":", 1)[1]
    env = {**os.environ, "RAYON_NUM_THREADS": "1"}
    logs = open(tmp_path / "dask.log", "w")
    started = [
        subprocess.Popen(
            _dask_command("scheduler", "--host", "127.0.0.1", "--port", port, "--no-dashboard"),
            stdout=logs,
            stderr=logs,
            env=env,
        )
    ]
    try:
        started.append(
            subprocess.Popen(
                _dask_command("worker", address, "--nthreads", "1", "--no-dashboard"),
                stdout=logs,
                stderr=logs,
                env=env,
            )
        )
        yield address
    finally:
        for process in reversed(started):
            process.terminate()
        for process in started:
            try:
                process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait(timeout=20)
        logs.close()


def test_batch_on_a_separately_started_scheduler_and_worker(tmp_path, external_cluster):
    paths = write_parts(tmp_path / "in", 2)
    done = subprocess.run(
        _cli(
            *map(str, paths),
            "-o",
            str(tmp_path / "out"),
            "--scheduler",
            external_cluster,
            "--no-html",
        ),
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert done.returncode == 0, done.stderr
    assert "2 parts: 2 ok" in done.stdout
    rows = read_summary(tmp_path / "out")
    assert _files(rows) == sorted(p.name for p in paths)
    assert {row["worker"].rsplit(":", 1)[0] for row in rows} == {"tcp://127.0.0.1"}
    assert all(row["status"] == "ok" for row in rows)


def test_a_worker_killed_mid_batch_loses_no_part(tmp_path):
    from distributed import Client

    from curvhist.batching.engine import local_cluster

    paths = write_parts(tmp_path / "in", 6, size=96)  # ~10K faces each: about a second a part
    with local_cluster(2) as cluster, Client(cluster) as client:
        pids = client.run(os.getpid)
        rows: list = []
        runner = threading.Thread(
            target=lambda: rows.extend(
                curvhist.batch(
                    paths,
                    tmp_path / "out",
                    scheduler=cluster.scheduler_address,
                    html=False,
                    progress=False,
                )
            )
        )
        runner.start()
        busy: dict = {}
        _wait_for(
            lambda: busy.update({w: k for w, k in client.processing().items() if k}) or busy,
            120,
            "a busy worker",
        )
        victim, keys = next(iter(busy.items()))
        os.kill(pids[victim], signal.SIGKILL)
        runner.join(timeout=300)
    assert not runner.is_alive()
    assert _files(rows) == sorted(p.name for p in paths)  # every part exactly once
    assert all(row["status"] == "ok" for row in rows)
    hit = [row for row in rows if f"curvhist-part-{row['content_hash']}" in keys]
    assert hit and all(row["worker"] != victim for row in hit)  # redone on another worker


def test_interrupted_batch_resumes_without_recomputing(tmp_path):
    # Enough parts that the interrupt lands before the last one, however fast the worker.
    paths = write_parts(tmp_path / "in", 16, size=64)
    out = tmp_path / "out"
    running = subprocess.Popen(
        _cli(str(tmp_path / "in"), "-o", str(out), "--workers", "1", "--no-html"),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    parts = out / "parts"
    _wait_for(
        lambda: parts.is_dir() and _complete(parts),
        120,
        "a finished part",
    )
    running.send_signal(signal.SIGINT)
    _, stderr = running.communicate(timeout=60)
    assert running.returncode == 130, stderr
    assert (out / "summary.parquet").is_file()  # the summary of what had finished
    first = read_summary(out)
    assert len(first) < len(paths) and all(row["status"] == "ok" for row in first)
    done = {p / "report.json": (p / "report.json").stat().st_mtime_ns for p in _complete(parts)}
    assert done and {str(Path(row["output"], "report.json")) for row in first} <= set(
        map(str, done)
    )

    rows = curvhist.batch([tmp_path / "in"], out, workers=1, resume=True, html=False)
    assert _files(rows) == sorted(p.name for p in paths)
    resumed = {
        str(Path(row["output"], "report.json")) for row in rows if row["source"] == "resumed"
    }
    assert resumed == set(map(str, done))  # exactly the parts that had finished are taken
    assert all(report.stat().st_mtime_ns == stamp for report, stamp in done.items())


def _complete(parts: Path) -> list[Path]:
    """The part folders that got their final name (complete outputs)."""
    return [p for p in parts.iterdir() if not p.name.startswith(".")]


def test_watch_picks_up_new_files_and_stops_on_sigterm(tmp_path):
    source = write_parts(tmp_path / "made", 3)
    watched = tmp_path / "line"
    watched.mkdir()
    out = tmp_path / "out"
    running = subprocess.Popen(
        _cli("-o", str(out), "--watch", str(watched), "--workers", "1", "--no-html"),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        time.sleep(1.0)
        os.replace(source[0], watched / source[0].name)  # written elsewhere, renamed in
        with open(watched / source[1].name, "wb") as handle:  # written in place, in two goes
            data = source[1].read_bytes()
            handle.write(data[: len(data) // 2])
            handle.flush()
            time.sleep(0.2)
            handle.write(data[len(data) // 2 :])
        _wait_for(lambda: len(read_summary(out)) == 2, 120, "two parts in the summary")
    finally:
        running.send_signal(signal.SIGTERM)
        stdout, stderr = running.communicate(timeout=60)
    assert running.returncode == 0, stderr
    rows = read_summary(out)
    assert _files(rows) == sorted(p.name for p in source[:2])
    assert all(row["status"] == "ok" for row in rows)
    verdicts = [line for line in stdout.splitlines() if line.startswith("ok ")]
    assert len(verdicts) == 2


def test_watch_stop_on_fail_exits_3(tmp_path):
    watched = tmp_path / "line"
    write_parts(watched, 1, corrupt=True)
    done = subprocess.run(
        _cli(
            "-o",
            str(tmp_path / "out"),
            "--watch",
            str(watched),
            "--workers",
            "1",
            "--no-html",
            "--stop-on-fail",
            "-q",
        ),
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert done.returncode == 3, done.stderr
    assert "FAILED  broken.ply" in done.stdout
