"""report.json: its schema and sections (curvhist.report.document), written by
curvhist.report.write_analysis on the sample, on real meshes and with stand-in stages."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import curvhist
from curvhist.pipeline import label_regions
from curvhist.report import SCHEMA_PATH, build_report, load_schema, write_analysis
from support import (
    SAMPLE,
    SIDECAR,
    absmax_segmentation,
    attach_ground_truth,
    shared_path,
    strict_json,
    validate_report,
)


@pytest.fixture(scope="module")
def sample_analysis():
    return curvhist.analyze(SAMPLE, segment_regions=False)


def test_schema_is_shipped_in_the_package():
    assert SCHEMA_PATH.parent == Path(curvhist.__file__).parent / "report"
    assert load_schema()["title"] == "curvhist report.json"


def test_sample_report_without_regions_validates(tmp_path, sample_analysis):
    written = write_analysis(sample_analysis, tmp_path)
    report = strict_json(written["report"])
    validate_report(report)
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
    validate_report(report)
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


def test_real_labelled_mesh_report_validates(tmp_path):
    mesh_path = shared_path("real", "labelled_mesh", "occ_RookTargetv12.ply")
    analysis = attach_ground_truth(
        curvhist.analyze(mesh_path, segment_regions=False),
        mesh_path.with_name("occ_RookTargetv12.segments.json"),
    )
    written = write_analysis(analysis, tmp_path)
    report = strict_json(written["report"])
    validate_report(report)
    assert report["mesh"]["faces"] == analysis.mesh.face_count
    assert {r["type"] for r in report["regions"]} >= {"plane", "cylinder", "torus"}


def test_real_scan_report_validates(tmp_path):
    written = write_analysis(
        curvhist.analyze(shared_path("real", "scan", "bunny.ply"), segment_regions=False), tmp_path
    )
    validate_report(strict_json(written["report"]))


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
    validate_report(report)
    assert report["histograms"]["mean"]["thresholds"] == [-0.05, 0.04, 0.3]
    assert "thresholds" not in report["histograms"]["kmin"]
    assert report["segmentation"]["curvature"] == "mean"
    assert report["segmentation"]["tree_nodes"] == 1
    assert report["regions"][0]["type"] is None  # no primitives: keys present, null


def test_thresholds_on_another_curvature_get_its_histogram(tmp_path):
    """A segmentation driven by e.g. absmax: its histogram is added (same bins) with the
    thresholds, in the report, the PNG (five panels) and the HTML."""
    analysis = curvhist.analyze(SAMPLE, segment_regions=False)
    analysis.segmentation = absmax_segmentation(analysis, [0.1])
    written = write_analysis(analysis, tmp_path)
    report = strict_json(written["report"])
    validate_report(report)
    assert report["histograms"]["absmax"]["thresholds"] == [0.1]
    assert report["histograms"]["absmax"]["bins"] == report["histograms"]["mean"]["bins"]
    assert '"name":"absmax"' in written["html"].read_text()
    from PIL import Image

    with Image.open(written["histograms"]) as figure:
        assert figure.size[1] > 1.4 * 792  # three rows of panels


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
    validate_report(report)
    region = report["regions"][0]
    assert region["quality_coefficient"] == 0.02 and region["sigma_mean"] == 0.012
    assert region["params"] == {"normal": [0.0, 0.0, 1.0]} and region["sigma_max"] is None
    assert report["quality"]["verdict"] == "unknown" and report["quality"]["noise_sigma"] is None
    assert "region_table" not in report["quality"]
    assert 'data-verdict="unknown"' in (tmp_path / "report.html").read_text()


def test_face_mean_curvature_is_the_mean_of_the_finite_corners():
    from types import SimpleNamespace

    from curvhist.report.style import face_mean_curvature

    values = np.array([np.nan, np.nan, np.nan, 1.0, -2.0, 0.5])
    faces = np.array([[0, 1, 2], [1, 2, 3], [3, 4, 0], [3, 4, 5]], np.int32)
    corners = np.random.default_rng(3).normal(size=(6, 3))
    result = SimpleNamespace(
        mesh=curvhist.Mesh(corners, faces),
        curvature=SimpleNamespace(normalized=lambda name: values * 1.0),
    )
    expected = [np.nan, 1.0, -0.5, (1.0 - 2.0 + 0.5) / 3]
    np.testing.assert_array_equal(face_mean_curvature(result), expected)
    np.testing.assert_array_equal(face_mean_curvature(result, np.array([3, 1])), expected[:0:-2])
    assert np.isnan(values[:3]).all()  # the curvature itself is not changed
