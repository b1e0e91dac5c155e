"""The report's files (curvhist.report.files): labels.npy and segments.ply."""

from __future__ import annotations

import numpy as np

import curvhist
from curvhist.report import write_analysis
from support import (
    SAMPLE,
    SIDECAR,
    attach_ground_truth,
)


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
