"""The report for a metrology engineer: units (from a PLY comment, --units, default mm),
diameters, half-angles and unit vectors rounded to the part's size, plain words, and a verdict
that tells an exact tessellation from scan noise."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

import curvhist
from curvhist.cli import main
from curvhist.pipeline import label_regions
from curvhist.report import write_analysis
from curvhist.report.units import Rounding, declared_unit, resolve_units, unit_vector_text
from support import SAMPLE, icosphere, rng, validate_report


def ply_with_comment(path, comment: str) -> None:
    """The sample's geometry as an ASCII PLY with one header comment."""
    mesh = curvhist.load(SAMPLE)
    lines = [
        "ply",
        "format ascii 1.0",
        comment,
        f"element vertex {mesh.vertex_count}",
        "property double x",
        "property double y",
        "property double z",
        f"element face {mesh.face_count}",
        "property list uchar int vertex_indices",
        "end_header",
    ]
    lines += [" ".join(repr(float(c)) for c in v) for v in mesh.vertices]
    lines += ["3 " + " ".join(str(int(i)) for i in f) for f in mesh.faces]
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize(
    "comment, unit",
    [("comment units mm", "mm"), ("comment unit: inch", "in"), ("comment length_unit = m", "m")],
)
def test_a_ply_comment_gives_the_unit(tmp_path, comment, unit):
    path = tmp_path / "part.ply"
    path.write_text(f"ply\nformat ascii 1.0\n{comment}\nelement vertex 0\nend_header\n")
    assert declared_unit(path) == unit
    assert resolve_units(path, "cm")["source"] == "file"
    assert "--units cm ignored" in resolve_units(path, "cm")["note"] or unit == "cm"


def test_units_in_report_and_page(tmp_path):
    """The PLY comment's unit reaches report.json and the page; without one, --units or mm."""
    part = tmp_path / "part.ply"
    ply_with_comment(part, "comment units inch")
    assert main(["analyze", str(part), "-o", str(tmp_path / "a"), "-q"]) == 0
    report = json.loads((tmp_path / "a" / "report.json").read_text())
    assert report["units"] == {
        "length": "in",
        "source": "file",
        "note": "lengths in in, as the PLY header comment says",
    }
    validate_report(report)
    page = (tmp_path / "a" / "report.html").read_text()
    assert "lengths in in, as the PLY header comment says" in page
    assert "mean edge length</th><td>1.955 in" in page
    assert main(["analyze", str(SAMPLE), "-o", str(tmp_path / "b"), "-q", "--units", "m"]) == 0
    assert json.loads((tmp_path / "b" / "report.json").read_text())["units"]["length"] == "m"
    assert main(["analyze", str(SAMPLE), "-o", str(tmp_path / "c"), "-q", "--no-html"]) == 0
    default = json.loads((tmp_path / "c" / "report.json").read_text())["units"]
    assert default["length"] == "mm" and default["source"] == "default"
    assert main(["analyze", str(SAMPLE), "-o", str(tmp_path / "d"), "--units", "furlong"]) == 2


def test_rounding_follows_the_part_size():
    part = Rounding(212.0)  # the sample's diagonal, mm: resolution 0.002 mm, 3 decimals
    assert part.text(1.1014283494302372e-06) == "0.000"
    assert part.text(150.00000000003) == "150.000"
    assert Rounding(0.13).text(0.0821) == "0.082100"  # a part in metres keeps micrometres
    assert unit_vector_text([-8.05e-09, 7.1e-09, -1.0]) == "(0, 0, -1)"
    assert unit_vector_text([0.70710678, -0.70710678, 1e-11]) == "(0.707, -0.707, 0)"


def stand_in_primitives(result):
    """Regions of the sample's ground truth; four with primitives of known sizes, their unit
    vectors with 1e-11 components as fits give them."""
    labels = result.mesh.face_attributes["segment"]
    result.segmentation = label_regions(result.mesh, labels, source="ground truth")
    shapes = [
        ("cylinder", {"axis": [1e-11, -2e-12, 1.0], "point": [24.2, 125.8, 3e-11], "radius": 3.5}),
        ("sphere", {"center": [75.0, 75.0, 5.0], "radius": 12.25}),
        ("cone", {"apex": [1.0, 2.0, 3.0], "axis": [0.0, 0.0, -1.0], "half_angle": np.pi / 6}),
        ("plane", {"normal": [4.6e-11, -4.5e-11, 1.0], "offset": 9.999999998, "point": [0, 0, 10]}),
    ]
    result.primitives = [
        {"label": k, "type": kind, "params": params, "rms": 1e-9, "noise_sigma": 0.0123}
        for k, (kind, params) in enumerate(shapes)
    ]
    return result


def region_table(page: str) -> str:
    return page[page.index('<table id="regions"') : page.index("</table>", page.index("regions"))]


def test_page_shows_diameters_half_angles_and_rounded_vectors(tmp_path):
    written = write_analysis(stand_in_primitives(curvhist.analyze(SAMPLE)), tmp_path / "out")
    table = region_table(written["html"].read_text())
    assert "\u2300 7.000 mm" in table and "\u2300 24.500 mm" in table
    assert "half-angle 30.00\u00b0" in table
    assert "axis (0, 0, 1)" in table and "normal (0, 0, 1)" in table
    assert "offset 10.000 mm" in table
    assert "noise \u03c3 (mm)" in table and "area (mm\u00b2)" in table
    assert "&lt; 0.001" in table  # rms 1e-9 mm: below the resolution, not a bare 0
    shown = " ".join(re.findall(r">([^<]*)<", table))  # the cells' text, not the sort keys
    assert not re.search(r"\de-\d", shown), "a number in exponent notation in the table"
    assert "tolerances" not in table  # internals are in the details table
    page = written["html"].read_text()
    assert 'id="region-details"' in page and "<b>Q</b>" in page and "<b>verdict</b>" in page


def test_an_exact_tessellation_is_not_called_bad(tmp_path):
    """The sample is a CAD tessellation: noise ~1e-7 edge; the page says so in words."""
    written = write_analysis(curvhist.analyze(SAMPLE), tmp_path / "out")
    quality = json.loads(written["report"].read_text())["quality"]
    assert quality["surface"]["kind"] == "tessellation"
    assert quality["verdict"] in ("good", "middle", "bad")  # the eq. 10 key is kept
    page = written["html"].read_text()
    banner = page[page.index('id="verdict"') : page.index("</div>", page.index('id="verdict"'))]
    assert "exact tessellation (no scan noise)" in banner
    assert "noise_sigma" not in banner and "verdict_without" not in banner  # no JSON keys


def test_a_noisy_scan_is_rated_as_noise(tmp_path):
    vertices, faces = icosphere(10.0, 4)
    normals = vertices / np.linalg.norm(vertices, axis=1, keepdims=True)
    edge = curvhist.Mesh(vertices, faces).mean_edge_length
    noisy = vertices + normals * rng(3).normal(0.0, 0.1 * edge, (len(vertices), 1))
    written = write_analysis(curvhist.analyze(curvhist.Mesh(noisy, faces)), tmp_path / "out")
    quality = json.loads(written["report"].read_text())["quality"]
    assert quality["surface"]["kind"] == "noise"
    assert "scan noise" in quality["surface"]["explanation"]
