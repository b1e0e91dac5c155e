"""The development-part generator (bench/parts) writes the shared synthetic format exactly.

Skips without gmsh (a bench-only dependency: ``.venv/bin/pip install -r bench/requirements.txt``).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

gmsh = pytest.importorskip("gmsh")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.parts import fit  # noqa: E402
from bench.parts.designs import Design  # noqa: E402
from bench.parts.generate import build_part  # noqa: E402

BOSS_RADIUS = 2.0


def _tiny_part() -> Design:
    """Box with a cylindrical boss (filleted top: a torus) and a countersunk hole (a cone)."""
    occ = gmsh.model.occ
    box = occ.addBox(0, 0, 0, 12, 8, 4)
    boss = occ.addCylinder(4, 4, 4, 0, 0, 3, BOSS_RADIUS)
    body = occ.fuse([(3, box)], [(3, boss)])[0][0][1]
    occ.synchronize()
    top_circle = [
        c
        for _, c in gmsh.model.getEntitiesInBoundingBox(1.9, 1.9, 6.9, 6.1, 6.1, 7.1, 1)
        if gmsh.model.getType(1, c) == "Circle"
    ]
    body = occ.fillet([body], top_circle, [0.6])[0][1]
    hole = occ.addCylinder(9, 4, -1, 0, 0, 6, 1.0)
    sink = occ.addCone(9, 4, 3.0, 0, 0, 1.0 + 1e-9, 1.0, 2.0)
    body = occ.cut([(3, body)], [(3, hole), (3, sink)])[0][0][1]
    occ.synchronize()
    return Design([(3, body)], 0.45, "tiny test part", covers=["test"])


@pytest.fixture(scope="module")
def part(tmp_path_factory):
    out = tmp_path_factory.mktemp("parts")
    truth = build_part("tiny", out, seed=7, builder=_tiny_part)
    return out, truth


def _read_ply(path: Path) -> tuple[np.ndarray, np.ndarray, str]:
    data = path.read_bytes()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode("ascii")
    n_vertices = int(header.split("element vertex ")[1].split()[0])
    n_faces = int(header.split("element face ")[1].split()[0])
    vertices = np.frombuffer(data, "<f8", n_vertices * 3, end).reshape(-1, 3)
    record = np.dtype([("n", "u1"), ("v", "<i4", (3,))])
    faces = np.frombuffer(data, record, n_faces, end + vertices.nbytes)
    assert np.all(faces["n"] == 3)
    return vertices, faces["v"].astype(np.int64), header


def test_files_follow_the_format(part):
    out, truth = part
    vertices, faces, header = _read_ply(out / "tiny.ply")
    assert "format binary_little_endian 1.0" in header
    assert "property double x" in header and "property list uchar int vertex_indices" in header
    labels = np.load(out / "tiny.labels.npy")
    assert labels.dtype == np.int32 and len(labels) == len(faces) == truth["mesh"]["faces"]
    assert set(np.unique(labels)) == set(range(len(truth["primitives"])))
    on_disk = json.loads((out / "tiny.gt.json").read_text())
    assert [v["file"] for v in on_disk["variants"]] == [
        "tiny.noise0.0.ply",
        "tiny.noise0.05.ply",
        "tiny.noise0.15.ply",
        "tiny.noise0.3.ply",
        "tiny.noise0.15s.ply",
    ]
    assert on_disk["cad_face_type_counts"] == {"plane": 7, "cylinder": 2, "torus": 1, "cone": 1}


def test_mesh_is_closed_and_outward(part):
    out, truth = part
    vertices, faces, _ = _read_ply(out / "tiny.ply")
    directed = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    keys = {tuple(e) for e in directed.tolist()}
    assert len(keys) == len(directed), "a directed edge repeats: faces not consistently oriented"
    assert all((b, a) in keys for a, b in keys), "an edge has no opposite half: mesh not closed"
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    volume = np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6
    box, boss = 12 * 8 * 4, np.pi * BOSS_RADIUS**2 * 3
    assert 0.9 * box < volume < box + boss  # positive = outward; hole and fillet take a little


def test_every_primitive_fits_its_clean_vertices(part):
    out, truth = part
    vertices, faces, _ = _read_ply(out / "tiny.ply")
    labels = np.load(out / "tiny.labels.npy")
    size = truth["mesh"]["bbox_diagonal"]
    for p in truth["primitives"]:
        points = vertices[np.unique(faces[labels == p["id"]])]
        residual = fit.residuals(p["type"], p["params"], points).max()
        assert residual < 1e-9 * size, (p["id"], p["type"], residual)
    cylinders = sorted(
        p["params"]["radius"] for p in truth["primitives"] if p["type"] == "cylinder"
    )
    assert cylinders == pytest.approx([1.0, BOSS_RADIUS], abs=1e-9)
    (torus,) = [p for p in truth["primitives"] if p["type"] == "torus"]
    assert torus["params"]["minor_radius"] == pytest.approx(0.6, abs=1e-9)
    assert torus["params"]["major_radius"] == pytest.approx(BOSS_RADIUS - 0.6, abs=1e-9)
    assert torus["convex"] is True


def test_noise_sigma_is_as_requested(part):
    out, truth = part
    clean, faces, _ = _read_ply(out / "tiny.ply")
    mean_edge = truth["mesh"]["mean_edge_length"]
    for variant in truth["variants"]:
        moved, moved_faces, _ = _read_ply(out / variant["file"])
        assert np.array_equal(moved_faces, faces)
        rms = np.sqrt(np.mean(np.sum((moved - clean) ** 2, axis=1)))
        requested = variant["s"] * mean_edge
        assert variant["sigma"] == pytest.approx(requested)
        if requested == 0:
            assert rms == 0
        else:
            assert abs(rms / requested - 1) < 0.1, (variant["file"], rms / requested)


def test_generation_is_deterministic(part, tmp_path):
    out, _ = part
    build_part("tiny", tmp_path, seed=7, builder=_tiny_part)
    for path in sorted(out.glob("tiny.*")):
        assert (tmp_path / path.name).read_bytes() == path.read_bytes(), path.name
