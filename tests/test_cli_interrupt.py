"""Ctrl-C at the end of a run has one of two defined outcomes, never a third.

Before the output folder is swapped in, the run is interrupted: exit 130, one line, the old
folder as it was (or none). From the swap on, the run has finished: Ctrl-C is ignored, exit 0
with the whole new folder. Seen in session 3 without this rule: a SIGINT at 0.9 of the last
stage, as the run was finishing, killed the process by the signal (exit -2) during the
interpreter's teardown, with the new folder in place; one just after the swap gave exit 130
with the new folder in place.

Each case runs ``curvhist analyze`` in a child whose :class:`OutputFolder` sends the child
SIGINT at one moment of the swap (the driver below), on the shipped sample.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys

import pytest

from support import SAMPLE

#: ``curvhist analyze`` with SIGINT sent to itself at ``MOMENT``: "before" the swap (after
#: every file is written), "during" it (between the two renames), "after" it (back in the
#: command) or "teardown" (in an atexit handler, after main has returned).
DRIVER = """
import atexit, os, signal, sys, time
import curvhist.output_folder as output_folder
from curvhist.cli import main

moment = sys.argv[1]
real_commit, real_rename = output_folder.OutputFolder.commit, os.rename

def interrupt():
    os.kill(os.getpid(), signal.SIGINT)
    time.sleep(0.2)  # the handler runs at the next bytecode: give it every chance

def rename(source, target):
    real_rename(source, target)
    if moment == "during" and str(target).endswith("-old"):  # old folder moved away
        interrupt()

def commit(self):
    if moment == "before":
        interrupt()
    real_commit(self)
    if moment == "after":
        interrupt()

output_folder.os.rename = rename
output_folder.OutputFolder.commit = commit
if moment == "teardown":
    atexit.register(interrupt)
sys.argv = ["curvhist", *sys.argv[2:]]
sys.exit(main())
"""


def analyze_interrupted(moment: str, out) -> subprocess.CompletedProcess:
    command = [sys.executable, "-c", DRIVER, moment, "analyze", str(SAMPLE), "-o", str(out)]
    return subprocess.run(command + ["-q", "--no-html"], capture_output=True, text=True)


def old_run(tmp_path):
    """A folder holding an earlier run's files (with HTML), to be replaced or kept."""
    out = tmp_path / "out"
    first = subprocess.run(
        [sys.executable, "-m", "curvhist", "analyze", str(SAMPLE), "-o", str(out), "-q"],
        capture_output=True,
        text=True,
    )
    assert first.returncode == 0, first.stderr
    assert (out / "report.html").exists()
    return out, sorted(p.name for p in out.iterdir())


def assert_whole(out) -> None:
    marker = json.loads((out / ".curvhist").read_text())
    assert sorted(p.name for p in out.iterdir()) == sorted(marker["files"] + [".curvhist"])
    assert "report.json" in marker["files"] and "report.html" not in marker["files"]
    json.loads((out / "report.json").read_text())


def no_leftovers(out) -> list[str]:
    return sorted(p.name for p in out.parent.iterdir() if p.name.startswith(f".{out.name}."))


@pytest.mark.parametrize("moment", ["during", "after", "teardown"])
def test_ctrl_c_from_the_swap_on_finishes_the_run(moment, tmp_path):
    out, _ = old_run(tmp_path)
    result = analyze_interrupted(moment, out)
    assert result.returncode == 0, (result.returncode, result.stderr)
    assert "interrupted" not in result.stderr and "Traceback" not in result.stderr
    assert_whole(out)  # the new run's files, without the old report.html
    assert no_leftovers(out) == []


def test_ctrl_c_before_the_swap_keeps_the_old_folder(tmp_path):
    out, before = old_run(tmp_path)
    result = analyze_interrupted("before", out)
    assert result.returncode == 130, (result.returncode, result.stderr)
    assert result.stderr.strip() == "curvhist: interrupted"
    assert sorted(p.name for p in out.iterdir()) == before
    assert no_leftovers(out) == []


def test_ctrl_c_before_the_swap_leaves_no_new_folder(tmp_path):
    out = tmp_path / "new"
    result = analyze_interrupted("before", out)
    assert result.returncode == 130, (result.returncode, result.stderr)
    assert not out.exists() and no_leftovers(out) == []


def test_a_command_called_from_python_gives_the_handler_back(tmp_path):
    from curvhist.cli import main

    before = signal.getsignal(signal.SIGINT)
    assert main(["analyze", str(SAMPLE), "-o", str(tmp_path / "out"), "-q", "--no-html"]) == 0
    assert signal.getsignal(signal.SIGINT) is before
