"""Command-line conventions: --version, python -m curvhist, a progress bar whose total is
fixed and reaches 100 %, Ctrl-C answered inside the Rust stages, no matplotlib warning on
degenerate meshes, and report.json independent of the thread count."""

from __future__ import annotations

import io
import json
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import curvhist
from curvhist.cli import main
from curvhist.io import write_ply
from support import REPO, SAMPLE, run_cli

sys.path.insert(0, str(REPO / "bench"))


def test_version_and_python_dash_m():
    for command in (["-m", "curvhist", "--version"], ["-m", "curvhist.cli", "--version"]):
        result = subprocess.run([sys.executable, *command], capture_output=True, text=True)
        assert result.returncode == 0, result.stderr
        assert result.stdout.strip() == f"curvhist {curvhist.__version__}"
    result = subprocess.run([sys.executable, "-m", "curvhist"], capture_output=True, text=True)
    assert result.returncode == 2 and "curvhist: error:" in result.stderr


class FakeTerminal(io.StringIO):
    def isatty(self):
        return True


def test_the_progress_total_is_fixed_and_reaches_100_percent(tmp_path, monkeypatch):
    """analyze runs a stage more than once (the fitting curvature is timed as primitives):
    the bar's total must not grow, and the last line is the full bar."""
    screen = FakeTerminal()
    monkeypatch.setattr(sys, "stderr", screen)
    assert main(["analyze", str(SAMPLE), "-o", str(tmp_path / "out")]) == 0
    text = screen.getvalue()
    totals = {int(total) for total in re.findall(r"\] \d+/(\d+) ", text)}
    assert len(totals) == 1, f"the total changed: {sorted(totals)}"
    total = totals.pop()
    counts = [int(n) for n in re.findall(r"\] (\d+)/\d+ ", text)]
    assert counts == sorted(counts) and max(counts) == total
    assert f"[{'#' * 20}] {total}/{total} done" in text.splitlines()[-1]


SLOW_CURVATURE = """
import sys, numpy as np, curvhist
n = 700
u, v = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n), indexing="ij")
z = 0.1 * np.sin(6 * u) * np.cos(5 * v)
vertices = np.column_stack([u.ravel(), v.ravel(), z.ravel()])
index = np.arange(n * n).reshape(n, n)
a, b, c, d = (index[:-1, :-1], index[1:, :-1], index[1:, 1:], index[:-1, 1:])
faces = np.concatenate([np.column_stack([a.ravel(), b.ravel(), c.ravel()]),
                        np.column_stack([a.ravel(), c.ravel(), d.ravel()])])
mesh = curvhist.Mesh(vertices, faces)
mesh.topology
print("start", flush=True)
try:
    curvhist.curvature(mesh, rings=10)   # tens of seconds of Rust without a cancel flag
except KeyboardInterrupt:
    print("interrupted", flush=True)
    sys.exit(130)
print("finished", flush=True)
"""


def test_ctrl_c_is_answered_inside_a_rust_stage():
    """SIGINT during the curvature (one Rust call, GIL released): KeyboardInterrupt in well
    under the stage's time. The bound is loose for a loaded machine; measured 0.28 s."""
    with subprocess.Popen(
        [sys.executable, "-c", SLOW_CURVATURE], stdout=subprocess.PIPE, text=True
    ) as child:
        try:
            assert child.stdout.readline().strip() == "start"
            time.sleep(0.5)
            sent = time.perf_counter()
            child.send_signal(signal.SIGINT)
            rest = child.stdout.read()
            child.wait(timeout=60)
            answered = time.perf_counter() - sent
        finally:
            child.kill()
    assert rest.strip() == "interrupted" and child.returncode == 130
    assert answered < 3.0, f"Ctrl-C answered after {answered:.2f} s"


def test_ctrl_c_in_every_stage_of_analyze(tmp_path):
    """SIGINT to ``curvhist analyze`` (a 100K-triangle noisy torus) a third of the way into
    each stage, measured first: exit 130 within 0.5 s (a late stage is tried once more), one
    line, no output folder nor staging folder left. Measured under load 15 on 2 cores
    (bench/bench_cancel.py, 200K): 0.02-0.19 s, median 0.08 s; on the old main 0.3-2.6 s
    (teardown of the interpreter and the Rust loops without a check: repair, topology, KDE,
    a region's fits, the refinement)."""
    from bench_cancel import interrupt, stage_times, write_torus

    mesh = write_torus(tmp_path / "torus.ply", 100_000)
    stages = stage_times(mesh, tmp_path)
    assert [name for name, _ in stages][:4] == ["load", "topology", "curvature", "histograms"]
    answers = []
    for occurrence, (name, seconds) in enumerate(stages):
        # A stage answering late is tried once more: on a shared machine one run can be
        # descheduled at the wrong moment, a missing check is late every time.
        latencies = []
        for attempt in range(2):
            out = tmp_path / f"run{occurrence}-{attempt}" / "out"
            out.parent.mkdir()
            answer = interrupt(mesh, out, occurrence, seconds / 3)
            if answer["outcome"] == "finished":  # past the swap of the last stage: exit 0
                assert occurrence == len(stages) - 1, answer
                break
            assert answer["returncode"] == 130, answer
            assert answer["stderr"] == "curvhist: interrupted", answer
            assert answer["leftovers"] == [], answer
            latencies.append(answer["latency"])
            if answer["latency"] < 0.5:
                break
        answers.append((name, min(latencies, default=0.0)))
    slow = [(name, latency) for name, latency in answers if latency >= 0.5]
    assert not slow, f"Ctrl-C answered after 0.5 s or more: {slow} (all: {answers})"


def test_no_matplotlib_warning_on_a_degenerate_mesh(tmp_path):
    """A tetrahedron (closed, four vertices): its Gaussian curvature lies outside the
    histogram's range, so that histogram is empty; the run says nothing but its summary
    (matplotlib warned about log scales of empty histograms before). This test used a lone
    quad, which is now refused (no vertex surrounded by faces, see the next test)."""
    corners = np.array([[1.0, 1, 1], [-1, -1, 1], [-1, 1, -1], [1, -1, -1]])
    mesh = tmp_path / "tetra.ply"
    write_ply(mesh, corners, np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], np.int32))
    result = run_cli("analyze", str(mesh), "-o", str(tmp_path / "out"), "-q")
    assert result.returncode == 0 and result.stderr == ""
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert report["histograms"]["gauss"]["mean"] is None  # its 4 values lie out of range
    result = run_cli("histogram", str(mesh), "--plot", str(tmp_path / "h.png"))
    assert result.returncode == 0 and result.stderr == ""


def _strip(columns: int) -> tuple[np.ndarray, np.ndarray]:
    """A flat strip one quad high and ``columns`` quads long: every vertex on the boundary."""
    x = np.arange(columns + 1, dtype=float)
    vertices = np.concatenate([np.c_[x, 0 * x, 0 * x], np.c_[x, 1 + 0 * x, 0 * x]])
    low, high = np.arange(columns), np.arange(columns) + columns + 1
    faces = np.concatenate([np.c_[low, low + 1, high + 1], np.c_[low, high + 1, high]])
    return vertices, faces.astype(np.int32)


@pytest.mark.parametrize("columns", [1, 5])
def test_a_mesh_without_an_interior_vertex_is_refused(tmp_path, columns):
    """A lone quad (two triangles) or a strip of quads: no vertex is surrounded by faces, so
    no curvature is defined (before, the quad gave exit 0 and a report of a 2-vertex
    histogram and null noise figures). Exit 2, one line naming the file and the reason, no
    output folder; ``analyze`` of the in-memory mesh raises the same error. A lone triangle
    (no shared edge) and collinear points (every face degenerate) are refused too."""
    vertices, faces = _strip(columns)
    path = tmp_path / "strip.ply"
    write_ply(path, vertices, faces)
    for command, target in (("analyze", "-o"), ("segment", "-o"), ("histogram", "--plot")):
        out = tmp_path / command
        result = run_cli(command, str(path), target, str(out))
        assert result.returncode == 2, (command, result.stderr)
        assert result.stderr.strip() == (
            f"curvhist: error: strip.ply: no curvature is defined: all {len(vertices)} "
            f"vertices of its {len(faces)} triangles lie on the surface's boundary, none is "
            "surrounded by faces"
        )
        assert not out.exists()
    with pytest.raises(curvhist.MeshError, match="the mesh: no curvature is defined"):
        curvhist.analyze(curvhist.Mesh(vertices, faces))
    lone = tmp_path / "triangle.ply"
    write_ply(lone, np.eye(3), np.array([[0, 1, 2]], dtype=np.int32))
    collinear = tmp_path / "collinear.ply"
    write_ply(
        collinear,
        np.c_[np.arange(4.0), np.zeros(4), np.zeros(4)],
        np.array([[0, 1, 2], [1, 2, 3]], dtype=np.int32),
    )
    for path, reason in ((lone, "share an edge"), (collinear, "degenerate")):
        refused = run_cli("analyze", str(path), "-o", str(tmp_path / "refused"), "-q")
        assert refused.returncode == 2 and reason in refused.stderr
        assert len(refused.stderr.strip().splitlines()) == 1


def test_one_interior_vertex_is_enough(tmp_path):
    """A hexagonal fan around one vertex: that vertex is surrounded, the mesh is analysed."""
    angles = np.linspace(0, 2 * np.pi, 7)[:-1]
    vertices = np.vstack([[0, 0, 0], np.c_[np.cos(angles), np.sin(angles), 0 * angles]])
    faces = np.array([[0, 1 + i, 1 + (i + 1) % 6] for i in range(6)], np.int32)
    path = tmp_path / "fan.ply"
    write_ply(path, vertices, faces)
    result = run_cli("analyze", str(path), "-o", str(tmp_path / "out"), "-q", "--no-html")
    assert result.returncode == 0, result.stderr


def without_timings(path) -> dict:
    report = json.loads(path.read_text())
    report.pop("timings")
    return report


@pytest.mark.parametrize("threads", ["2", "4"])
def test_report_json_is_the_same_for_every_thread_count(tmp_path, threads):
    """report.json of the sample with RAYON_NUM_THREADS=1 and 2 or 4: identical but for the
    timings (compared as text, so every digit counts)."""
    reports = {}
    for count in ("1", threads):
        env = {**os.environ, "RAYON_NUM_THREADS": count}
        out = tmp_path / f"t{count}"
        result = run_cli("analyze", str(SAMPLE), "-o", str(out), "-q", "--no-html", env=env)
        assert result.returncode == 0, result.stderr
        reports[count] = json.dumps(without_timings(out / "report.json"), indent=1)
    assert reports["1"] == reports[threads]
    labels = [np.load(tmp_path / f"t{c}" / "labels.npy") for c in ("1", threads)]
    assert np.array_equal(*labels)


def test_make_demo_says_only_its_summary(tmp_path):
    """`make demo` runs `curvhist analyze $(SAMPLE) -o out`: off a terminal (no progress bar)
    it prints the summary on standard output and nothing on standard error (no warning of
    numpy, matplotlib or the repairs)."""
    recipe = (REPO / "Makefile").read_text().split("\ndemo:", 1)[1].splitlines()[1]
    assert recipe.strip() == "@$(VENV)/bin/curvhist analyze $(SAMPLE) -o out"
    result = run_cli("analyze", str(SAMPLE), "-o", str(tmp_path / "out"))
    assert result.returncode == 0 and result.stderr == "", result.stderr
    assert "report.json" in result.stdout
