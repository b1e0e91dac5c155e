"""The measured nominal kept on disk (``inspect --nominal-cache``): the second run reads it back
and gives the same inspection; another nominal does not read it; a bad folder is bad input."""

from __future__ import annotations

import json

import numpy as np
import trimesh

from curvhist.inspect import inspect_part
from curvhist.inspect.cache import nominal_key
from curvhist.mesh import Mesh
from support import run_cli
from test_inspect import chamfered_box, noisy


def _rows(document):
    return [(r["id"], r["measured"], r["U"], r["decision"]) for r in document["features"]]


def test_a_cached_nominal_is_read_back_and_gives_the_same_inspection(tmp_path):
    vertices, faces, _ = chamfered_box(edge=3.0)
    scan = Mesh(noisy(vertices, faces, 0.01, seed=1), faces)
    cache = tmp_path / "cache"
    first = inspect_part(scan, Mesh(vertices, faces), nominal_cache=cache)
    assert "cache_write" in first["nominal"]["timings"]
    assert len(list(cache.glob("*.pickle"))) == 1 and not list(cache.glob(".*tmp"))
    second = inspect_part(scan, Mesh(vertices, faces), nominal_cache=cache)
    assert set(second["nominal"]["timings"]) == {"cache_read"}
    assert _rows(second) == _rows(first)
    assert second["alignment"]["transform"] == first["alignment"]["transform"]
    moved = vertices + [0.0, 0.0, 0.5]
    third = inspect_part(scan, Mesh(moved, faces), nominal_cache=cache)
    assert "cache_write" in third["nominal"]["timings"]
    assert len(list(cache.glob("*.pickle"))) == 2


def test_the_key_follows_the_arrays_and_the_labels():
    vertices, faces, labels = chamfered_box(edge=4.0)
    mesh = Mesh(vertices, faces)
    assert nominal_key(mesh) == nominal_key(Mesh(vertices.copy(), faces.copy()))
    assert nominal_key(mesh) != nominal_key(mesh, labels)
    assert nominal_key(mesh, labels) != nominal_key(mesh, np.roll(labels, 1))


def test_an_unreadable_entry_is_measured_again_and_a_bad_folder_is_bad_input(tmp_path):
    vertices, faces, _ = chamfered_box(edge=4.0)
    nominal = tmp_path / "nominal.ply"
    trimesh.Trimesh(vertices, faces, process=False).export(nominal)
    scan = tmp_path / "scan.ply"
    trimesh.Trimesh(noisy(vertices, faces, 0.01), faces, process=False).export(scan)
    cache = tmp_path / "cache"
    args = ("inspect", str(scan), "--nominal", str(nominal), "--nominal-cache", str(cache))
    first = run_cli(*args, "-o", str(tmp_path / "a"), "-q")
    assert first.returncode == 0, first.stderr
    (entry,) = cache.glob("*.pickle")
    entry.write_bytes(b"not a pickle")
    again = run_cli(*args, "-o", str(tmp_path / "b"), "-q")
    assert again.returncode == 0, again.stderr
    written = json.loads((tmp_path / "b" / "inspect.json").read_text())
    assert "cache_write" in written["nominal"]["timings"]
    blocked = tmp_path / "file"
    blocked.write_text("")
    bad = run_cli(*args[:-1], str(blocked / "sub"), "-o", str(tmp_path / "c"))
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1, bad.stderr
    assert not (tmp_path / "c" / "inspect.json").exists()
