"""The command line: subcommands, outputs, exit codes, and nothing written on failure."""

from __future__ import annotations

import json
import os
import pty
import subprocess
import sys

import numpy as np
import pytest

import curvhist
from curvhist.cli import main
from support import SAMPLE, SIDECAR, primitives_from_sidecar, run_cli, strict_json, validate_report


@pytest.mark.parametrize("command", ["analyze", "curvature", "histogram"])
def test_every_subcommand_has_help(command, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main([command, "--help"])
    assert exit_info.value.code == 0
    assert command in capsys.readouterr().out


def test_analyze_writes_report_curvature_and_figure(tmp_path, sample_mesh_path, capsys):
    assert main(["analyze", str(sample_mesh_path), "-o", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert "16050 vertices" in out and "peaks" in out
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert report["mesh"]["faces"] == 32112
    assert set(report["histograms"]) == {"mean", "kmin", "kmax", "gauss"}
    arrays = np.load(tmp_path / "out" / "curvature.npz")
    assert arrays["kmin"].shape == (16050,) and arrays["dmin"].shape == (16050, 3)
    assert (tmp_path / "out" / "histograms.png").read_bytes()[:4] == b"\x89PNG"
    assert not list((tmp_path / "out").glob(".*tmp"))


def test_curvature_to_ply_has_vertex_properties(tmp_path, sample_mesh_path):
    import trimesh

    target = tmp_path / "curv.ply"
    assert main(["curvature", str(sample_mesh_path), "-o", str(target)]) == 0
    loaded = trimesh.load(target, process=False)
    properties = loaded.metadata["_ply_raw"]["vertex"]["data"].dtype.names
    assert {"kmin", "kmax", "mean", "gauss"} <= set(properties)


def test_histogram_json_and_plot(tmp_path, sample_mesh_path, capsys):
    plot = tmp_path / "h.png"
    assert (
        main(
            [
                "histogram",
                str(sample_mesh_path),
                "--curvature",
                "kmax",
                "--json",
                "--plot",
                str(plot),
            ]
        )
        == 0
    )
    summary = json.loads(capsys.readouterr().out)
    assert summary["bins"] == 1001 and summary["peaks"]
    assert plot.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize(
    "args,message",
    [
        (["analyze", "does-not-exist.ply", "-o", "OUT"], "not found"),
        (["analyze", "MESH.xyz", "-o", "OUT"], "unknown mesh format"),
        (["curvature", "SAMPLE", "-o", "OUT.txt"], "must end in .npz or .ply"),
        (["analyze", "SAMPLE", "-o", "OUT", "--bandwidth", "0"], "bandwidth"),
    ],
)
def test_bad_input_exits_2_with_one_line_and_writes_nothing(
    tmp_path, sample_mesh_path, args, message
):
    (tmp_path / "MESH.xyz").write_text("0 0 0\n")
    replace = {
        "OUT": str(tmp_path / "out"),
        "OUT.txt": str(tmp_path / "out.txt"),
        "SAMPLE": str(sample_mesh_path),
        "MESH.xyz": str(tmp_path / "MESH.xyz"),
    }
    result = run_cli(*[replace.get(a, a) for a in args])
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("curvhist: error:") and message in lines[0]
    assert "Traceback" not in result.stderr
    assert not (tmp_path / "out").exists() and not (tmp_path / "out.txt").exists()


def test_truncated_file_exits_2(tmp_path, sample_mesh_path):
    data = sample_mesh_path.read_bytes()
    cut = tmp_path / "cut.ply"
    cut.write_bytes(data[: len(data) // 2])
    result = run_cli("analyze", str(cut), "-o", str(tmp_path / "out"))
    assert result.returncode == 2 and "truncated" in result.stderr
    assert not (tmp_path / "out").exists()


def test_unknown_option_exits_2():
    result = run_cli("analyze", "--no-such-option")
    assert result.returncode == 2


# ---- analyze: output modes, bad inputs, progress ----------------------------------------------


def test_internal_error_exits_1(tmp_path, monkeypatch, capsys):
    import curvhist.report

    def broken(*args, **kwargs):
        raise RuntimeError("boom")

    monkeypatch.setattr(curvhist.report, "write_analysis", broken)
    assert main(["analyze", str(SAMPLE), "-o", str(tmp_path), "-q"]) == 1
    assert "internal error: RuntimeError: boom" in capsys.readouterr().err


def test_analyze_json_goes_to_stdout_and_nothing_to_stderr(tmp_path):
    result = run_cli("analyze", str(SAMPLE), "-o", str(tmp_path), "--json")
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""  # not a terminal: no progress
    printed = json.loads(result.stdout)
    assert printed == strict_json(tmp_path / "report.json")
    validate_report(printed)


def test_analyze_quiet_prints_nothing(tmp_path, capsys):
    assert main(["analyze", str(SAMPLE), "-o", str(tmp_path), "-q"]) == 0
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == ""
    assert (tmp_path / "report.html").exists()


def test_analyze_summary_fits_one_screen(tmp_path, capsys):
    labels = tmp_path / "labels_in.npy"
    np.save(labels, curvhist.load(SAMPLE).face_attributes["segment"])
    primitives = tmp_path / "primitives.json"
    primitives.write_text(
        json.dumps({"regions": primitives_from_sidecar(SIDECAR)}).replace("NaN", "null")
    )
    out = tmp_path / "out"
    argv = ["analyze", str(SAMPLE), "-o", str(out), "--labels", str(labels)]
    assert main([*argv, "--primitives", str(primitives)]) == 0
    summary = capsys.readouterr().out
    lines = summary.splitlines()
    assert len(lines) <= 24
    assert max(len(line) for line in lines if str(tmp_path) not in line) <= 120
    assert "regions    38 (" in summary and "plane" in summary
    assert "report.html" in summary
    report = strict_json(out / "report.json")
    assert len(report["regions"]) == 38 and report["regions"][1]["type"] == "plane"
    assert report["segmentation"]["source"] == "labels file labels_in.npy"


@pytest.mark.parametrize(
    "extra,message",
    [
        (["--labels", "missing.npy"], "labels file not found"),
        (["--labels", "WRONG"], "one integer per face"),
        (["--labels", "EMPTY"], "cannot read labels"),
        (["--labels", "TEXT"], "cannot read labels"),
        (["--labels", "FLOATS"], "must be integers"),
        (["--labels", "SAMPLE_LABELS", "--primitives", "BADJSON"], "cannot read primitives"),
        (["--labels", "SAMPLE_LABELS", "--primitives", "NOREGIONS"], "expected"),
        (["--primitives", "x.json"], "needs --labels"),
        (["--max-display-faces", "0"], "must be positive"),
    ],
)
def test_analyze_bad_inputs_exit_2(tmp_path, extra, message):
    files = {name: tmp_path / f"{name.lower()}.npy" for name in ("WRONG", "FLOATS", "EMPTY")}
    np.save(files["WRONG"], np.zeros(7, np.int32))
    np.save(files["FLOATS"], np.full(32112, 0.5))
    files["EMPTY"].write_bytes(b"")
    files["TEXT"] = tmp_path / "text.npy"
    files["TEXT"].write_text("not numpy")
    files["SAMPLE_LABELS"] = tmp_path / "labels.npy"
    np.save(files["SAMPLE_LABELS"], np.zeros(32112, np.int32))
    files["BADJSON"] = tmp_path / "bad.json"
    files["BADJSON"].write_text("{")
    files["NOREGIONS"] = tmp_path / "noregions.json"
    files["NOREGIONS"].write_text('{"regions": [{"type": "plane"}]}')
    extra = [str(files[e]) if e in files else e for e in extra]
    result = run_cli("analyze", str(SAMPLE), "-o", str(tmp_path / "out"), *extra, cwd=tmp_path)
    assert result.returncode == 2
    assert message in result.stderr and result.stderr.count("\n") == 1
    assert not (tmp_path / "out" / "report.json").exists()


def test_analyze_shows_progress_on_a_terminal(tmp_path):
    """stderr on a pseudo-terminal: a bar per stage; stdout still gets the summary."""
    leader, follower = pty.openpty()
    process = subprocess.Popen(
        [sys.executable, "-m", "curvhist.cli", "analyze", str(SAMPLE), "-o", str(tmp_path)],
        stdout=subprocess.PIPE,
        stderr=follower,
        text=True,
    )
    os.close(follower)
    screen = b""
    while True:
        try:
            chunk = os.read(leader, 4096)
        except OSError:  # the child closed the terminal
            break
        if not chunk:
            break
        screen += chunk
    out, _ = process.communicate(timeout=300)
    os.close(leader)
    assert process.returncode == 0
    text = screen.decode()
    assert "curvature" in text and "write html" in text and "[" in text and " s" in text
    assert "mesh       flat_target.ply" in out


# ---- the parser: option types and defaults ------------------------------------------------------


@pytest.mark.parametrize(
    "argv,message",
    [
        (["analyze", "m.ply", "-o", "out", "--rings", "0"], "--rings: must be at least 1, got 0"),
        (["segment", "m.ply", "-o", "out", "--min-region-faces", "x"], "expected an integer"),
        (["curvature", "m.ply", "-o", "out.txt"], "must end in .npz or .ply"),
        (["analyze", "m.ply", "-o", "out", "--max-display-faces", "0"], "must be positive"),
    ],
)
def test_bad_options_stop_in_the_parser_with_one_line(argv, message, capsys):
    assert main(argv) == 2
    error = capsys.readouterr().err
    assert error.startswith("curvhist: error:") and message in error and error.count("\n") == 1


def test_defaults_are_the_librarys():
    from curvhist.cli import build_parser
    from curvhist.primitives import DEFAULT_RINGS
    from curvhist.report import MAX_DISPLAY_FACES

    parser = build_parser()
    assert parser.parse_args(["analyze", "m", "-o", "o"]).max_display_faces == MAX_DISPLAY_FACES
    assert parser.parse_args(["primitives", "m", "-o", "o"]).rings == DEFAULT_RINGS
    assert parser.parse_args(["quality", "m"]).rings == DEFAULT_RINGS
    assert parser.parse_args(["segment", "m", "-o", "o"]).rings is None
