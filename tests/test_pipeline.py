"""The pipeline (curvhist.pipeline): given regions, the whole run, and a result that the
writer leaves as it was."""

from __future__ import annotations

import numpy as np
import pytest

import curvhist
from curvhist.pipeline import label_regions
from curvhist.report import write_analysis
from support import (
    SAMPLE,
    absmax_segmentation,
    strict_json,
    validate_report,
)


@pytest.fixture(scope="module")
def sample_analysis():
    return curvhist.analyze(SAMPLE, segment_regions=False)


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


def test_the_whole_pipeline_fills_regions_primitives_and_quality(tmp_path):
    analysis = curvhist.analyze(SAMPLE)
    written = write_analysis(analysis, tmp_path)
    report = strict_json(written["report"])
    validate_report(report)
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


def test_writing_leaves_the_result_as_it_was(tmp_path):
    """The writer adds the driving curvature's histogram and its timings to a copy only."""
    result = curvhist.analyze(SAMPLE, segment_regions=False)
    result.segmentation = absmax_segmentation(result, [0.1])
    histograms, timings = dict(result.histograms), dict(result.timings)
    written = write_analysis(result, tmp_path, html=False)
    assert result.histograms == histograms and result.timings == timings
    assert "absmax" in strict_json(written["report"])["histograms"]
    assert set(written.timings) >= set(timings) | {"write_png", "report"}


def test_the_former_name_still_imports():
    from curvhist import Analysis, PipelineResult

    assert Analysis is PipelineResult
