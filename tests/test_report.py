"""report.json against its schema, the optional sections, labels and segments, decimation,
progress and the analyze command's output modes."""

from __future__ import annotations

import io
import json
import math
import os
import pty
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import curvhist
from conftest import SAMPLE, shared_path, torus_surface
from curvhist.cli import main
from curvhist.html_report import decimate
from curvhist.pipeline import label_regions
from curvhist.progress import Progress
from curvhist.report import SCHEMA_PATH, build_report, load_schema, write_analysis
from report_standins import attach_ground_truth, sector_labels

jsonschema = pytest.importorskip("jsonschema")

SIDECAR = SAMPLE.with_name("flat_target.segments.json")


def validate(document: dict) -> None:
    jsonschema.Draft202012Validator.check_schema(load_schema())
    jsonschema.Draft202012Validator(load_schema()).validate(document)


def strict_json(path: Path) -> dict:
    """Parse refusing NaN and Infinity, which are not JSON."""

    def refuse(name):
        raise ValueError(f"non-JSON constant {name} in {path}")

    return json.loads(path.read_text(), parse_constant=refuse)


@pytest.fixture(scope="module")
def sample_analysis():
    return curvhist.analyze(SAMPLE, segment_regions=False)


def test_schema_is_shipped_in_the_package():
    assert SCHEMA_PATH.parent == Path(curvhist.__file__).parent / "report"
    assert load_schema()["title"] == "curvhist report.json"


def test_sample_report_without_regions_validates(tmp_path, sample_analysis):
    written = write_analysis(sample_analysis, tmp_path)
    report = strict_json(written["report"])
    validate(report)
    assert report["regions"] is None and report["segmentation"] is None
    assert report["quality"] is None
    assert report["mesh"]["faces"] == 32112
    assert report["display"] == {
        "max_faces": 200000,
        "faces_drawn": 32112,
        "vertices_drawn": 16050,
        "decimated": False,
        "method": "none",
        "cell_size": None,
    }
    assert set(report["files"]) == {"report", "html", "curvature", "histograms"}
    assert not (tmp_path / "labels.npy").exists()
    for stage in ("load", "curvature", "histograms", "write_html", "write_png"):
        assert report["timings"][stage] >= 0
    assert not list(tmp_path.glob(".*tmp"))


def test_sample_report_with_regions_primitives_and_quality(tmp_path):
    analysis = attach_ground_truth(curvhist.analyze(SAMPLE, segment_regions=False), SIDECAR)
    written = write_analysis(analysis, tmp_path)
    report = strict_json(written["report"])
    validate(report)
    regions = report["regions"]
    truth = analysis.mesh.face_attributes["segment"]
    assert [r["label"] for r in regions] == sorted(set(truth.tolist()))
    assert sum(r["faces"] for r in regions) == 32112
    assert math.isclose(sum(r["area"] for r in regions), report["mesh"]["area"], rel_tol=1e-9)
    assert math.isclose(sum(r["area_share"] for r in regions), 1.0, rel_tol=1e-9)
    big = max(regions, key=lambda r: r["faces"])
    assert big["type"] == "plane" and abs(big["mean_curvature"]) < 0.05
    # primitives.json keys, NaN noise of region 0 written as null
    for key in ("type", "params", "rms", "inlier_share", "tolerances", "noise_sigma"):
        assert key in regions[0]
    assert regions[0]["noise_sigma"] is None
    assert report["quality"]["verdict"] == "good"
    assert report["segmentation"]["region_count"] == len(regions)
    labels = np.load(written["labels"])
    assert labels.dtype == np.int32 and np.array_equal(labels, truth)


def test_segments_ply_has_colours_labels_and_types(tmp_path):
    import trimesh

    analysis = attach_ground_truth(curvhist.analyze(SAMPLE, segment_regions=False), SIDECAR)
    written = write_analysis(analysis, tmp_path, html=False, png=False)
    loaded = trimesh.load(written["segments"], process=False)
    face = loaded.metadata["_ply_raw"]["face"]["data"]
    assert {"red", "green", "blue", "label", "type"} <= set(face.dtype.names)
    truth = analysis.mesh.face_attributes["segment"]
    assert np.array_equal(face["label"], truth)
    # one colour per region: faces with the same label share their colour
    colours = np.stack([face["red"], face["green"], face["blue"]], axis=1)
    for label in (1, 4):
        assert len(np.unique(colours[truth == label], axis=0)) == 1
    types = {p["label"]: p["type"] for p in analysis.primitives}
    assert face["type"][truth == 1][0] == ["plane", "cylinder", "cone"].index(types[1])


def test_real_labelled_mesh_report_validates(tmp_path):
    mesh_path = shared_path("real", "labelled_mesh", "occ_RookTargetv12.ply")
    analysis = attach_ground_truth(
        curvhist.analyze(mesh_path, segment_regions=False),
        mesh_path.with_name("occ_RookTargetv12.segments.json"),
    )
    written = write_analysis(analysis, tmp_path)
    report = strict_json(written["report"])
    validate(report)
    assert report["mesh"]["faces"] == analysis.mesh.face_count
    assert {r["type"] for r in report["regions"]} >= {"plane", "cylinder", "torus"}


def test_real_scan_report_validates(tmp_path):
    written = write_analysis(
        curvhist.analyze(shared_path("real", "scan", "bunny.ply"), segment_regions=False), tmp_path
    )
    validate(strict_json(written["report"]))


def test_segmentation_thresholds_land_on_the_driving_histogram(sample_analysis):
    class FakeSegmentation:
        labels = sample_analysis.mesh.face_attributes["segment"]
        regions = label_regions(sample_analysis.mesh, labels).regions
        options = {"curvature": "mean"}
        tree = [{"id": 0, "depth": 0, "thresholds": [[-0.05, 0.04], [0.04, 0.3]]}]

    sample_analysis.segmentation = FakeSegmentation()
    try:
        report = build_report(sample_analysis)
    finally:
        sample_analysis.segmentation = None
    validate(report)
    assert report["histograms"]["mean"]["thresholds"] == [-0.05, 0.04, 0.3]
    assert "thresholds" not in report["histograms"]["kmin"]
    assert report["segmentation"]["curvature"] == "mean"
    assert report["segmentation"]["tree_nodes"] == 1
    assert report["regions"][0]["type"] is None  # no primitives: keys present, null


def test_thresholds_on_another_curvature_get_its_histogram(tmp_path):
    """A segmentation driven by e.g. absmax: its histogram is added (same bins) with the
    thresholds, in the report, the PNG (five panels) and the HTML."""
    analysis = curvhist.analyze(SAMPLE, segment_regions=False)
    curv = analysis.curvature
    values = np.maximum(np.abs(curv.normalized("kmin")), np.abs(curv.normalized("kmax")))

    class AbsmaxSegmentation:
        labels = analysis.mesh.face_attributes["segment"]
        regions = label_regions(analysis.mesh, labels).regions
        options = {"curvature": "absmax"}
        tree = [{"id": 0, "depth": 0, "thresholds": [0.1]}]

    AbsmaxSegmentation.values = values
    analysis.segmentation = AbsmaxSegmentation()
    written = write_analysis(analysis, tmp_path)
    report = strict_json(written["report"])
    validate(report)
    assert report["histograms"]["absmax"]["thresholds"] == [0.1]
    assert report["histograms"]["absmax"]["bins"] == report["histograms"]["mean"]["bins"]
    assert '"name":"absmax"' in written["html"].read_text()
    from PIL import Image

    with Image.open(written["histograms"]) as figure:
        assert figure.size[1] > 1.4 * 792  # three rows of panels


def test_internal_error_exits_1(tmp_path, monkeypatch, capsys):
    import curvhist.report

    def broken(*args, **kwargs):
        raise RuntimeError("boom")

    monkeypatch.setattr(curvhist.report, "write_analysis", broken)
    assert main(["analyze", str(SAMPLE), "-o", str(tmp_path), "-q"]) == 1
    assert "internal error: RuntimeError: boom" in capsys.readouterr().err


def test_objects_shaped_like_the_primitives_stage_render(tmp_path):
    """Dataclasses with the fields of the primitives branch (``quality`` as the eq. 11
    coefficient, sigma_* as properties, an iterable set, a Quality with ``to_dict``)."""
    from dataclasses import dataclass, field

    @dataclass
    class Primitive:
        label: int
        type: str
        params: dict
        rms: float
        inlier_share: float
        tolerances: dict
        noise_sigma: float
        quality: float
        type_reason: str = ""
        stats: dict = field(default_factory=lambda: {"kmin_std": 0.01, "mean_std": 0.012})

        @property
        def sigma_min(self):
            return self.stats["kmin_std"]

        @property
        def sigma_mean(self):
            return self.stats["mean_std"]

    class PrimitiveSet(list):
        noise_sigma = 0.002

    @dataclass
    class Quality:
        bandwidth: float
        verdict: str
        noise_sigma: float

        def to_dict(self):
            return {**self.__dict__, "region_table": [{"label": 0}], "mixture": {"stds": [0.01]}}

    analysis = curvhist.analyze(SAMPLE, segment_regions=False)
    analysis.segmentation = label_regions(analysis.mesh, analysis.mesh.face_attributes["segment"])
    analysis.primitives = PrimitiveSet(
        Primitive(r.label, "plane", {"normal": np.array([0, 0, 1.0])}, 0.01, 0.97, {}, 0.002, 0.02)
        for r in analysis.segmentation.regions
    )
    analysis.quality = Quality(0.01, "unknown", float("nan"))
    report = strict_json(write_analysis(analysis, tmp_path, png=False)["report"])
    validate(report)
    region = report["regions"][0]
    assert region["quality_coefficient"] == 0.02 and region["sigma_mean"] == 0.012
    assert region["params"] == {"normal": [0.0, 0.0, 1.0]} and region["sigma_max"] is None
    assert report["quality"]["verdict"] == "unknown" and report["quality"]["noise_sigma"] is None
    assert "region_table" not in report["quality"]
    assert 'data-verdict="unknown"' in (tmp_path / "report.html").read_text()


def test_label_regions_counts_and_rejects_bad_labels(sample_analysis):
    mesh = sample_analysis.mesh
    labels = np.zeros(mesh.face_count, np.int64)
    labels[:10] = 3
    labels[10:20] = -1
    seg = label_regions(mesh, labels)
    assert [r.label for r in seg.regions] == [0, 3]
    assert [r.face_count for r in seg.regions] == [mesh.face_count - 20, 10]
    truth = mesh.face_attributes["segment"].astype(np.int64)
    truth[::7] = -1
    inside = truth >= 0
    pairs = np.unique(truth[inside][:, None] * mesh.vertex_count + mesh.faces[inside])
    brute = np.bincount(pairs // mesh.vertex_count)
    assert [r.vertex_count for r in label_regions(mesh, truth).regions] == list(brute[brute > 0])
    with pytest.raises(ValueError, match="one integer per face"):
        label_regions(mesh, labels[:-1])
    with pytest.raises(ValueError, match="integers"):
        label_regions(mesh, labels + 0.5)


def _torus(faces: int):
    from conftest import parametric_grid

    nv = int(np.sqrt(faces / 2 / 3))
    return parametric_grid(
        torus_surface(10.0, 3.0), 3 * nv, nv, periodic_u=True, periodic_v=True, jitter=0.1
    )


def test_decimate_bounds_faces_and_keeps_winding():
    vertices, faces = _torus(300_000)
    drawn_v, drawn_f, source, cell = decimate(vertices, faces, 50_000)
    assert 30_000 < len(drawn_f) <= 50_000 and cell > 0
    assert drawn_v.dtype == np.float32 and drawn_f.dtype == np.int32
    assert drawn_f.min() == 0 and drawn_f.max() == len(drawn_v) - 1
    assert np.all(np.diff(source) > 0) and source.max() < len(faces)

    def normals(v, f):
        n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
        return n / np.linalg.norm(n, axis=1, keepdims=True)

    agree = np.einsum(
        "ij,ij->i", normals(drawn_v.astype(float), drawn_f), normals(vertices, faces[source])
    )
    assert np.mean(agree > 0.5) > 0.97
    # within a cell of the surface: every drawn vertex stays near the torus
    radial = np.hypot(drawn_v[:, 0], drawn_v[:, 1]) - 10.0
    assert np.max(np.abs(np.hypot(radial, drawn_v[:, 2]) - 3.0)) < cell
    small_v, small_f, index, none = decimate(vertices, faces, len(faces))
    assert (
        none is None and len(small_f) == len(faces) and np.array_equal(index, np.arange(len(faces)))
    )


def test_decimated_report_says_so(tmp_path):
    vertices, faces = _torus(60_000)
    analysis = curvhist.analyze(curvhist.Mesh(vertices, faces), segment_regions=False)
    analysis.segmentation = label_regions(analysis.mesh, sector_labels(vertices, faces, 12))
    written = write_analysis(analysis, tmp_path, max_display_faces=20_000, png=False)
    report = strict_json(written["report"])
    validate(report)
    assert report["display"]["decimated"] and report["display"]["faces_drawn"] <= 20_000
    assert "Display decimated" in written["html"].read_text()
    assert len(report["regions"]) == 12 and report["mesh"]["source"] is None


class FakeTerminal(io.StringIO):
    def isatty(self):
        return True


def test_progress_draws_on_a_terminal_only():
    screen = FakeTerminal()
    with Progress(["a", "b"], stream=screen, interval=0.01) as progress:
        progress.start("a")
        progress.finish("a", 0.5)
        progress.start("b")
    text = screen.getvalue()
    assert "[##########----------] 2/2 b" in text
    assert re.search(r"\n?\r\x1b\[2K  a +0\.500 s\n", text)
    assert "stopped" in text  # b never finished
    pipe = io.StringIO()
    with Progress(["a"], stream=pipe) as progress:
        progress.start("a")
        progress.finish("a", 0.1)
    assert pipe.getvalue() == ""
    quiet = FakeTerminal()
    with Progress(["a"], stream=quiet, enabled=False) as progress:
        progress.start("a")
    assert quiet.getvalue() == ""


def run_cli(*args: str, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "curvhist.cli", *args],
        capture_output=True,
        text=True,
        timeout=300,
        **kwargs,
    )


def test_analyze_json_goes_to_stdout_and_nothing_to_stderr(tmp_path):
    result = run_cli("analyze", str(SAMPLE), "-o", str(tmp_path), "--json")
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""  # not a terminal: no progress
    printed = json.loads(result.stdout)
    assert printed == strict_json(tmp_path / "report.json")
    validate(printed)


def test_analyze_quiet_prints_nothing(tmp_path, capsys):
    assert main(["analyze", str(SAMPLE), "-o", str(tmp_path), "-q"]) == 0
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == ""
    assert (tmp_path / "report.html").exists()


def test_analyze_summary_fits_one_screen(tmp_path, capsys):
    labels = tmp_path / "labels_in.npy"
    np.save(labels, curvhist.load(SAMPLE).face_attributes["segment"])
    primitives = tmp_path / "primitives.json"
    from report_standins import primitives_from_sidecar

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


def test_the_whole_pipeline_fills_regions_primitives_and_quality(tmp_path):
    analysis = curvhist.analyze(SAMPLE)
    written = write_analysis(analysis, tmp_path)
    report = strict_json(written["report"])
    validate(report)
    labels = np.load(tmp_path / "labels.npy")
    assert labels.shape == (32112,) and labels.min() >= 0  # a partition: no edge faces left
    regions = report["regions"]
    assert len(regions) == len(np.unique(labels)) > 1
    assert {r["label"] for r in regions} == set(np.unique(labels).tolist())
    assert all(
        r["type"] in ("plane", "cylinder", "cone", "sphere", "torus", "other") for r in regions
    )
    assert report["quality"]["verdict"] in ("good", "middle", "bad", "unknown")
    for stage in ("segmentation", "primitives", "quality"):
        assert report["timings"][stage] >= 0
