"""Display decimation (curvhist.report.display) and the report that says so."""

from __future__ import annotations

import numpy as np

import curvhist
from curvhist.pipeline import label_regions
from curvhist.report import decimate, write_analysis
from support import (
    parametric_grid,
    sector_labels,
    strict_json,
    torus_surface,
    validate_report,
)


def _torus(faces: int):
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
    validate_report(report)
    assert report["display"]["decimated"] and report["display"]["faces_drawn"] <= 20_000
    assert "Display decimated" in written["html"].read_text()
    assert len(report["regions"]) == 12 and report["mesh"]["source"] is None
