"""``inspect.html``: written with the folder, rendered in headless Chromium without errors, the
feature table matching ``inspect.json`` with its decision colours, the decimated view."""

from __future__ import annotations

import json
import re
from html.parser import HTMLParser

import numpy as np
import pytest

from curvhist.inspect import Tolerances, inspect_part
from curvhist.inspect.html import render_inspection
from curvhist.mesh import Mesh
from support import random_rotation
from test_inspect import SIZE, chamfered_box, noisy
from test_report_html import run_chromium


class Page(HTMLParser):
    def __init__(self):
        super().__init__()
        self.body, self.rows, self.errors, self._errors = {}, [], "", False

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "body":
            self.body = attrs
        elif tag == "tr" and "data-id" in attrs:
            self.rows.append((attrs["data-id"], attrs.get("class", "")))
        elif tag == "pre" and attrs.get("id") == "js-errors":
            self._errors = True

    def handle_endtag(self, tag):
        self._errors = self._errors and tag != "pre"

    def handle_data(self, data):
        if self._errors:
            self.errors += data


@pytest.fixture(scope="module")
def inspected(tmp_path_factory):
    vertices, faces, labels = chamfered_box()
    tilted = vertices.copy()
    side = np.isclose(vertices[:, 0], SIZE[0])
    tilted[side, 0] += (vertices[side, 1] - SIZE[1] / 2) * np.tan(np.radians(0.5))
    scan = Mesh(noisy(tilted, faces, 0.01, seed=41) @ random_rotation(42).T, faces)
    out = tmp_path_factory.mktemp("inspect")
    document = inspect_part(
        scan,
        Mesh(vertices, faces),
        Tolerances({"kinds": {"angle": 0.4}}),
        out_dir=out,
        scan_labels=labels,
        nominal_labels=labels,
    )
    return out, document, (vertices, faces, labels)


def test_page_renders_with_the_feature_table(inspected):
    out, document, _ = inspected
    assert {p.name for p in out.iterdir()} >= {
        "inspect.json",
        "inspect.html",
        "deviations.ply",
        "labels.npy",
        "surface_sample.npz",
    }
    result, _ = run_chromium(out / "inspect.html", out / "profile", "--dump-dom")
    assert result.returncode == 0, result.stderr[-2000:]
    page = Page()
    page.feed(result.stdout)
    assert page.body.get("data-state") == "ready", page.errors
    assert not page.errors.strip()
    assert [r[0] for r in page.rows] == [f["id"] for f in document["features"]]
    decisions = {f["id"]: f["decision"] for f in document["features"]}
    assert "fail" in decisions.values()
    for fid, css in page.rows:
        assert css == (decisions[fid] if decisions[fid] in ("pass", "fail", "undecided") else "")
    assert document["verdict"] in result.stdout


def test_page_is_self_contained_and_carries_the_deviations(inspected):
    out, document, _ = inspected
    text = (out / "inspect.html").read_text()
    assert not re.search(r"<script[^>]+src=", text) and not re.search(r"<link[^>]+href=", text)
    data = json.loads(re.search(r"const DATA = (\{.*?\});\n", text).group(1))
    assert data["band"] == pytest.approx(document["surface"]["band"])
    assert sum(data["histogram"]["counts"]) == document["mesh"]["vertices"]


def test_decimated_view_keeps_one_region_per_drawn_face(inspected):
    _, document, (vertices, faces, labels) = inspected
    page = render_inspection(document, vertices, faces, labels, None, max_faces=500)
    assert "decimated for display" in page
    data = json.loads(re.search(r"const DATA = (\{.*?\});\n", page).group(1))
    assert data["histogram"] is None and data["mesh"]["deviation"] is None
