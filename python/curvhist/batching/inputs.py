"""The parts of a batch: input files, folders and glob patterns expanded to mesh files, and the
content hash that names each part's output (so that a renamed copy of a scan is not analysed
twice, and ``--resume`` recognises finished work whatever the file is called now)."""

from __future__ import annotations

import glob
import hashlib
import os
from pathlib import Path

#: File suffixes taken as meshes when a folder or a pattern is expanded.
MESH_SUFFIXES = (".stl", ".ply", ".obj", ".off")

#: Characters of the SHA-256 hex digest kept in an output folder's name.
FOLDER_HASH_CHARS = 12


def is_mesh_file(path: Path) -> bool:
    """A visible file with a mesh suffix (hidden names are files still being written)."""
    return path.is_file() and path.suffix.lower() in MESH_SUFFIXES and not path.name.startswith(".")


def expand_inputs(inputs) -> list[Path]:
    """Files, folders (their mesh files, not recursive) and glob patterns, as a list of
    distinct files in the order given (each folder or pattern sorted by name). A named file is
    taken whatever its suffix; a name that matches nothing is a ``ValueError``."""
    found: list[Path] = []
    for item in inputs:
        path = Path(item)
        if path.is_file():
            matches = [path]
        elif path.is_dir():
            matches = sorted(p for p in path.iterdir() if is_mesh_file(p))
        else:
            matches = sorted(Path(p) for p in glob.glob(str(item), recursive=True))
            matches = [p for p in matches if is_mesh_file(p)]
            if not matches:
                raise ValueError(f"no mesh file matches {item}")
        found.extend(matches)
    unique = list(dict.fromkeys(p.resolve() for p in found))
    return unique


def content_hash(path: str | os.PathLike, chunk: int = 1 << 20) -> str:
    """SHA-256 of the file's bytes, as hex."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        while block := handle.read(chunk):
            digest.update(block)
    return digest.hexdigest()


def part_folder_name(path: str | os.PathLike, digest: str) -> str:
    """``<file stem>-<first hash characters>``: readable, and unique per content."""
    return f"{Path(path).stem}-{digest[:FOLDER_HASH_CHARS]}"
