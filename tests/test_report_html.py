"""report.html in a real browser: headless Chromium (Debian's package, installed by
``make browser``) renders the page; the test reads the DOM after the scripts ran
(``--dump-dom``) and looks at screenshots of the 3D view in each colouring and of the
histograms. Skips, saying why, only when no Chromium can be found."""

from __future__ import annotations

import json
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

import curvhist
from curvhist.report import write_analysis
from support import SAMPLE, attach_ground_truth

WIDTH, HEIGHT = 1400, 2600


def chromium_executable() -> str:
    for name in ("chromium", "chromium-browser"):
        found = shutil.which(name)
        if found:
            return found
    pytest.skip(
        "Chromium not found: `make browser` installs Debian's chromium package (needs root "
        "and apt-get); without it the HTML report is not checked in a browser"
    )


def run_chromium(page: Path, profile: Path, *extra: str, fragment: str = ""):
    command = [
        chromium_executable(),
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        # WebGL on the CPU (SwiftShader): Chromium no longer falls back to it silently.
        "--enable-unsafe-swiftshader",
        "--hide-scrollbars",
        f"--window-size={WIDTH},{HEIGHT}",
        # Run the page's timers and rendering for up to 30 s of virtual time before output.
        "--virtual-time-budget=30000",
        "--enable-logging=stderr",
        "--v=0",
        f"--user-data-dir={profile}",
        *extra,
        page.as_uri() + fragment,
    ]
    result = subprocess.run(command, capture_output=True, text=True, timeout=180)
    console = [line for line in result.stderr.splitlines() if ":CONSOLE" in line]
    return result, console


class PageParser(HTMLParser):
    """The body's data attributes, the error box and the region table's rows."""

    def __init__(self):
        super().__init__()
        self.body: dict = {}
        self.rows: list[int] = []
        self.buttons: dict[str, bool] = {}
        self.errors = ""
        self._in_errors = False
        self._in_table = False

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "body":
            self.body = attrs
        elif tag == "pre" and attrs.get("id") == "js-errors":
            self._in_errors = True
        elif tag == "table" and attrs.get("id") == "regions":
            self._in_table = True
        elif tag == "tr" and self._in_table and "data-label" in attrs:
            self.rows.append(int(attrs["data-label"]))
        elif tag == "button" and "data-mode" in attrs:
            self.buttons[attrs["data-mode"]] = "disabled" not in attrs

    def handle_endtag(self, tag):
        if tag == "pre":
            self._in_errors = False
        elif tag == "table":
            self._in_table = False

    def handle_data(self, data):
        if self._in_errors:
            self.errors += data


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    """The sample's report with ground-truth regions, its DOM after rendering, its console."""
    out = tmp_path_factory.mktemp("report")
    analysis = attach_ground_truth(
        curvhist.analyze(SAMPLE, segment_regions=False),
        SAMPLE.with_name("flat_target.segments.json"),
    )
    written = write_analysis(analysis, out)
    result, console = run_chromium(written["html"], out / "profile", "--dump-dom")
    assert result.returncode == 0, result.stderr[-2000:]
    page = PageParser()
    page.feed(result.stdout)
    report = json.loads(written["report"].read_text())
    return {"html": written["html"], "out": out, "page": page, "console": console, "report": report}


def test_page_renders_without_javascript_errors(rendered):
    page, console = rendered["page"], rendered["console"]
    assert page.body.get("data-rendered") == "yes", f"plots did not finish: {console}"
    assert page.errors.strip() == "", page.errors
    uncaught = [line for line in console if "Uncaught" in line or "Error" in line]
    assert not uncaught, uncaught


def test_region_table_lists_the_reports_regions(rendered):
    labels = [r["label"] for r in rendered["report"]["regions"]]
    assert len(labels) == 38
    assert rendered["page"].rows == labels
    assert rendered["page"].buttons == {"region": True, "type": True, "curvature": True}


def test_region_table_sorts_in_the_page(rendered):
    """#sort=2 runs the page's sort on column 2 (faces), as a click on its header does."""
    result, _ = run_chromium(
        rendered["html"], rendered["out"] / "profile-sort", "--dump-dom", fragment="#sort=2"
    )
    page = PageParser()
    page.feed(result.stdout)
    faces = {r["label"]: r["faces"] for r in rendered["report"]["regions"]}
    assert sorted(page.rows) == sorted(faces)
    ordered = [faces[label] for label in page.rows]
    assert ordered == sorted(ordered) and page.rows != sorted(page.rows)


def test_a_selected_region_is_shown_alone(rendered):
    """#select=4 runs the row-click handler on the fifth row (label 4, the plate's top face):
    the row is marked and the 3D view shows that region in its colour, the others grey."""
    shot = rendered["out"] / "screenshot-select.png"
    fragment = "#select=4"
    result, console = run_chromium(
        rendered["html"], rendered["out"] / "profile-select", "--dump-dom", fragment=fragment
    )
    assert 'class="selected"' in result.stdout and 'data-selected="4"' in result.stdout
    run_chromium(
        rendered["html"],
        rendered["out"] / "profile-select-shot",
        f"--screenshot={shot}",
        fragment=fragment,
    )
    view = pixels(shot, json.loads(rendered["page"].body["data-layout"])["view"])
    grey = np.all(np.abs(view - view.mean(axis=2, keepdims=True)) < 6, axis=2) & (
        view.min(axis=2) < 235
    )
    coloured = view.max(axis=2) - view.min(axis=2) > 40
    assert grey.mean() > 0.02 and coloured.mean() > 0.15, shot


def test_page_is_self_contained(rendered):
    text = rendered["html"].read_text()
    assert "<script src=" not in text and "<link" not in text
    size = rendered["html"].stat().st_size
    assert size < 8_000_000, f"report.html is {size} bytes for a 32K-face mesh"


def pixels(path: Path, box) -> np.ndarray:
    from PIL import Image

    left, top, width, height = box
    with Image.open(path) as screenshot:
        image = np.asarray(screenshot.convert("RGB"), dtype=np.int16)
    return image[top : top + height, left : left + width]


def drawn_share(area: np.ndarray) -> float:
    """Share of pixels darker or more coloured than the scene's white and light-grey grid."""
    return float(np.mean(area.min(axis=2) < 200))


def distinct_colours(area: np.ndarray) -> int:
    quantized = (area // 16).reshape(-1, 3)
    return len(np.unique(quantized[:, 0] * 256 + quantized[:, 1] * 16 + quantized[:, 2]))


@pytest.mark.parametrize("mode", ["region", "type", "curvature"])
def test_3d_view_and_histograms_are_drawn(rendered, mode):
    shot = rendered["out"] / f"screenshot-{mode}.png"
    result, console = run_chromium(
        rendered["html"],
        rendered["out"] / f"profile-{mode}",
        f"--screenshot={shot}",
        fragment=f"#mode={mode}",
    )
    assert result.returncode == 0 and shot.exists(), result.stderr[-2000:]
    assert not [line for line in console if "Uncaught" in line], console
    layout = json.loads(rendered["page"].body["data-layout"])
    view = pixels(shot, layout["view"])
    # The mesh fills a good part of the view; an empty plotly scene is white with a light
    # grey grid and a little axis text (measured: 0.06% drawn pixels, 9 colours), so a blank
    # or failed WebGL canvas fails both checks (the sample's views: about 40%, 79-247 colours).
    assert drawn_share(view) > 0.15, f"3D view looks blank in {shot}"
    assert distinct_colours(view) > 30, f"3D view has too few colours in {shot}"
    for box in layout["histograms"]:
        area = pixels(shot, box)
        line = np.all(np.abs(area - np.array([0x1F, 0x4E, 0x79])) < 40, axis=2)
        peaks = np.all(np.abs(area - np.array([0xC0, 0x00, 0x00])) < 50, axis=2)
        assert line.sum() > 150 and peaks.sum() > 20, f"histogram {box} looks empty in {shot}"


def test_decimated_view_renders(tmp_path):
    """A mesh above the display limit: the page draws the decimated copy and says so."""
    from curvhist.pipeline import label_regions
    from support import parametric_grid, sector_labels, torus_surface

    vertices, faces = parametric_grid(
        torus_surface(10.0, 3.0), 300, 100, periodic_u=True, periodic_v=True, jitter=0.1
    )
    analysis = curvhist.analyze(curvhist.Mesh(vertices, faces), segment_regions=False)
    analysis.segmentation = label_regions(analysis.mesh, sector_labels(vertices, faces, 12))
    written = write_analysis(analysis, tmp_path, max_display_faces=20_000, png=False)
    result, console = run_chromium(written["html"], tmp_path / "profile", "--dump-dom")
    page = PageParser()
    page.feed(result.stdout)
    assert page.body.get("data-rendered") == "yes" and page.errors.strip() == "", console
    assert "Display decimated" in result.stdout and page.rows == list(range(12))
    shot = tmp_path / "screenshot.png"
    run_chromium(written["html"], tmp_path / "profile-shot", f"--screenshot={shot}")
    view = pixels(shot, json.loads(page.body["data-layout"])["view"])
    assert drawn_share(view) > 0.1 and distinct_colours(view) > 30, shot
