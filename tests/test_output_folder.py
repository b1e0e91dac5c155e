"""Output folders hold one run's complete set or nothing of it (curvhist.output_folder):
reruns leave no stale file, an interrupted run leaves the old folder, a second run into a
folder in use is refused, a folder of someone else's files is never replaced, and an
unwritable folder fails before the analysis."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import curvhist
from curvhist.cli import main
from curvhist.output_folder import MARKER, OutputFolder, OutputFolderError
from curvhist.report import write_analysis
from support import SAMPLE, icosphere


def names(folder) -> set[str]:
    return {entry.name for entry in folder.iterdir()}


def leftovers(parent) -> list[str]:
    """Staging folders and locks left beside the outputs."""
    return [entry.name for entry in parent.iterdir() if ".curvhist-" in entry.name]


def test_a_rerun_without_html_leaves_no_stale_report_html(tmp_path):
    out = tmp_path / "out"
    assert main(["analyze", str(SAMPLE), "-o", str(out), "-q"]) == 0
    assert "report.html" in names(out)
    assert main(["analyze", str(SAMPLE), "-o", str(out), "-q", "--no-html"]) == 0
    report = json.loads((out / "report.json").read_text())
    assert "report.html" not in names(out)
    assert names(out) == set(report["files"].values()) | {MARKER}
    assert leftovers(tmp_path) == []


def test_segment_and_primitives_replace_the_whole_folder(tmp_path):
    out = tmp_path / "out"
    assert main(["analyze", str(SAMPLE), "-o", str(out), "-q", "--no-html"]) == 0
    assert main(["segment", str(SAMPLE), "-o", str(out), "-q"]) == 0
    assert names(out) == {"labels.npy", "segments.ply", "segments.json", MARKER}
    assert main(["primitives", str(SAMPLE), "-o", str(out), "-q"]) == 0
    assert names(out) == {"labels.npy", "primitives.json", MARKER}
    assert leftovers(tmp_path) == []


def sphere_result():
    vertices, faces = icosphere(10.0, 3)
    return curvhist.analyze(curvhist.Mesh(vertices, faces))


def test_an_interrupted_write_leaves_the_old_folder_whole(tmp_path, monkeypatch):
    """Ctrl-C while writing the second run's files: the folder still holds the first run's
    complete set, byte for byte, and nothing of the second."""
    out = tmp_path / "out"
    write_analysis(curvhist.analyze(SAMPLE), out)
    before = {name: (out / name).read_bytes() for name in names(out)}

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("curvhist.report.writer.write_html", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_analysis(sphere_result(), out)
    assert {name: (out / name).read_bytes() for name in names(out)} == before
    assert np.load(out / "labels.npy").shape == (32112,)  # the sample's, not the sphere's
    assert leftovers(tmp_path) == []


def test_a_second_run_into_a_folder_in_use_is_refused(tmp_path, capsys):
    out = tmp_path / "out"
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (tmp_path / ".out.curvhist-lock").write_text(f"{sleeper.pid}\n")
        assert main(["analyze", str(SAMPLE), "-o", str(out), "-q"]) == 2
        error = capsys.readouterr().err.strip()
        assert error.count("\n") == 0
        assert f"another curvhist run (process {sleeper.pid})" in error and str(out) in error
        assert not out.exists()
    finally:
        sleeper.kill()
        sleeper.wait()
    # the lock of a process that has gone is stale: taken over, and removed after the run
    assert main(["analyze", str(SAMPLE), "-o", str(out), "-q", "--no-html"]) == 0
    assert (out / "report.json").is_file() and leftovers(tmp_path) == []


def test_the_lock_is_exclusive_within_a_process_too(tmp_path):
    with OutputFolder(tmp_path / "out"):
        # another process id in the lock file stands for another run
        lock = tmp_path / ".out.curvhist-lock"
        assert lock.read_text().strip() == str(os.getpid())
    assert not lock.exists()


def test_a_folder_of_other_files_is_refused_and_kept(tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("my notes")
    assert main(["analyze", str(SAMPLE), "-o", str(out), "-q"]) == 2
    error = capsys.readouterr().err
    assert "files curvhist did not write (notes.txt)" in error
    assert names(out) == {"notes.txt"} and (out / "notes.txt").read_text() == "my notes"
    assert leftovers(tmp_path) == []


def test_an_unwritable_folder_fails_before_the_analysis(tmp_path, monkeypatch, capsys):
    """A path under a file cannot be a folder: refused at once (the analysis would fail if it
    started), one line naming the folder, no temporary file name and no errno number."""

    def no_analysis(*args, **kwargs):
        raise AssertionError("the analysis started")

    monkeypatch.setattr("curvhist.pipeline.analyze", no_analysis)
    monkeypatch.setattr("curvhist.mesh.load", no_analysis)
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    for command in ("analyze", "segment", "primitives"):
        target = blocker / "out"
        assert main([command, str(SAMPLE), "-o", str(target), "-q"]) == 2, command
        error = capsys.readouterr().err.strip()
        expected = f"cannot write output folder {target}: {blocker} is a file, not a folder"
        assert error == f"curvhist: error: {expected}"
        assert ".tmp" not in error and "Errno" not in error


def test_staging_of_a_killed_run_is_removed(tmp_path):
    """A staging folder whose process has gone (the run was killed) is cleaned up."""
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"],
        capture_output=True,
        text=True,
        check=True,
    )
    abandoned = tmp_path / f".out.curvhist-{dead.stdout.strip()}-abc123"
    abandoned.mkdir()
    (abandoned / "report.json").write_text("{}")
    with OutputFolder(tmp_path / "out") as folder:
        (folder.staging / "report.json").write_text("{}")
        folder.commit()
    assert not abandoned.exists()
    assert names(tmp_path / "out") == {"report.json", MARKER}


def test_a_file_as_output_folder_is_refused(tmp_path):
    target = tmp_path / "report.json"
    target.write_text("{}")
    with pytest.raises(OutputFolderError, match="it is a file, not a folder"):
        with OutputFolder(target):
            pass
