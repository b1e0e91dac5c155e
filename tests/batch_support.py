"""Meshes for the batch tests: small analytic parts written as PLY, and a corrupt file."""

from __future__ import annotations

import socket
from pathlib import Path

from curvhist.io import write_ply
from support import cylinder_surface, icosphere, parametric_grid, torus_surface


def write_parts(folder: Path, count: int, *, corrupt: bool = False, size: int = 24) -> list[Path]:
    """``count`` small meshes (spheres, cylinders, tori of ~1-3K faces, varied sizes) in
    ``folder``, plus ``broken.ply`` (not a mesh) when ``corrupt``; returns the paths in order."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for index in range(count):
        kind = index % 3
        if kind == 0:
            vertices, faces = icosphere(radius=5.0 + index, subdivisions=3)
        elif kind == 1:
            surface = cylinder_surface(3.0 + index, 10.0)
            vertices, faces = parametric_grid(
                surface, size, size // 2, periodic_u=True, periodic_v=False
            )
        else:
            surface = torus_surface(8.0 + index, 2.0)
            vertices, faces = parametric_grid(
                surface, size, size // 2, periodic_u=True, periodic_v=True
            )
        path = folder / f"part{index:02d}.ply"
        write_ply(path, vertices, faces)
        paths.append(path)
    if corrupt:
        broken = folder / "broken.ply"
        broken.write_bytes(
            b"ply\nformat binary_little_endian 1.0\nelement vertex 99\nend_header\n\x00\x01"
        )
        paths.append(broken)
    return paths


def free_port() -> int:
    """A TCP port free on 127.0.0.1 right now."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


BOX = (40.0, 30.0, 20.0)


def chamfered_box(stretch: float = 0.0, edge: float = 2.0):
    """(vertices, faces) of a 40 x 30 x 20 mm box with its far corner cut by an 8 mm chamfer
    (seven planes, no symmetry), ``stretch`` mm longer along x, edges under ``edge`` mm."""
    import numpy as np
    import trimesh

    size = np.array([BOX[0] + stretch, BOX[1], BOX[2]])
    corners = [
        np.array([x, y, z]) for x in (0, size[0]) for y in (0, size[1]) for z in (0, size[2])
    ]
    cut = [c for c in corners if not np.allclose(c, size)]
    cut += [size - [8.0, 0, 0], size - [0, 8.0, 0], size - [0, 0, 8.0]]
    hull = trimesh.convex.convex_hull(np.array(cut, float))
    vertices, faces = trimesh.remesh.subdivide_to_size(hull.vertices, hull.faces, edge)
    return np.asarray(vertices, float), np.asarray(faces)


def write_box_parts(folder: Path, count: int, *, stretched: int, seed: int = 0) -> list[Path]:
    """``count`` scans of the chamfered box (noise 0.01 mm along the normals, each turned and
    moved at random) as PLY in ``folder``; part ``stretched`` is 1 mm too long along x (out of
    the ISO 2768-1 m tolerance of 40 mm, +-0.3 mm). Returns the paths in scan order."""
    import numpy as np
    import trimesh
    from scipy.spatial.transform import Rotation

    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    paths = []
    for index in range(count):
        vertices, faces = chamfered_box(1.0 if index == stretched else 0.0)
        normals = trimesh.Trimesh(vertices, faces, process=False).vertex_normals
        vertices = vertices + normals * rng.normal(0.0, 0.01, (len(vertices), 1))
        rotation = Rotation.random(random_state=int(rng.integers(1 << 30))).as_matrix()
        vertices = vertices @ rotation.T + rng.normal(0.0, 20.0, 3)
        path = folder / f"box{index:02d}.ply"
        write_ply(path, vertices, faces)
        paths.append(path)
    return paths
