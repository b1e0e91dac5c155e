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
