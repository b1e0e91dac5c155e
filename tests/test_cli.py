"""The command line: subcommands, outputs, exit codes, and nothing written on failure."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from curvhist.cli import main


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "curvhist.cli", *args], capture_output=True, text=True, timeout=300
    )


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
