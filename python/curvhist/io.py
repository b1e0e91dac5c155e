"""Mesh files in and out: STL, PLY, OBJ, OFF.

Binary PLY and binary STL, the formats of scanners and CAD exports, are parsed here with numpy
(one ``frombuffer`` call, no Python loop over elements). Measured by ``bench/bench_load.py``
for 1M triangles on 2 cores: binary STL read + weld + repair 0.41 s against 2.19 s for
``trimesh.load`` with its default processing; binary PLY 0.26 s against 0.36 s. ASCII PLY, ASCII
STL, OBJ and OFF go through trimesh with ``process=False`` so that the file's vertex order is
kept. Welding and the other repairs run in the Rust core (:func:`curvhist._core.repair_mesh`).

Outputs are written to a temporary name in the target folder and renamed, so a failure never
leaves a half-written file.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import MeshError

SUPPORTED_SUFFIXES = (".stl", ".ply", ".obj", ".off")

_PLY_TYPES = {
    "char": "i1",
    "int8": "i1",
    "uchar": "u1",
    "uint8": "u1",
    "short": "i2",
    "int16": "i2",
    "ushort": "u2",
    "uint16": "u2",
    "int": "i4",
    "int32": "i4",
    "uint": "u4",
    "uint32": "u4",
    "float": "f4",
    "float32": "f4",
    "double": "f8",
    "float64": "f8",
}


@dataclass
class RawMesh:
    """Arrays as read from a file, before validation and repair.

    ``face_attributes`` holds per-face scalar properties of a PLY file (e.g. ``segment``), in
    the file's face order.
    """

    vertices: np.ndarray
    faces: np.ndarray
    is_soup: bool = False
    face_attributes: dict[str, np.ndarray] = field(default_factory=dict)


def read_mesh_file(path: str | os.PathLike) -> RawMesh:
    """Read vertex and face arrays from a mesh file, choosing the parser by content.

    Raises :class:`MeshError` for a missing, unreadable, truncated or unknown file.
    """
    path = Path(path)
    if not path.is_file():
        raise MeshError(f"mesh file not found: {path}")
    suffix = path.suffix.lower()
    if suffix not in SUPPORTED_SUFFIXES:
        raise MeshError(
            f"unknown mesh format {suffix or '(no suffix)'!r} of {path.name}: "
            f"expected one of {', '.join(SUPPORTED_SUFFIXES)}"
        )
    data = path.read_bytes()
    if not data:
        raise MeshError(f"mesh file is empty: {path}")
    if suffix == ".ply" and _ply_is_binary(data):
        return _read_binary_ply(data, path)
    if suffix == ".stl" and _stl_is_binary(data):
        return _read_binary_stl(data, path)
    return _read_with_trimesh(path, suffix)


# ---- binary STL ----------------------------------------------------------------------------

_STL_RECORD = np.dtype([("normal", "<f4", 3), ("corners", "<f4", (3, 3)), ("attribute", "<u2")])


def _stl_is_binary(data: bytes) -> bool:
    if len(data) < 84:
        return not data.lstrip().startswith(b"solid")
    count = int(np.frombuffer(data, "<u4", 1, 80)[0])
    if len(data) == 84 + 50 * count:
        return True
    # ASCII files start with "solid"; a binary header may too, so only trust it with "facet".
    return not (data.lstrip().startswith(b"solid") and b"facet" in data[:1024])


def _read_binary_stl(data: bytes, path: Path) -> RawMesh:
    if len(data) < 84:
        raise MeshError(f"truncated binary STL {path.name}: {len(data)} bytes, header needs 84")
    count = int(np.frombuffer(data, "<u4", 1, 80)[0])
    expected = 84 + 50 * count
    if len(data) < expected:
        raise MeshError(
            f"truncated binary STL {path.name}: header says {count} triangles "
            f"({expected} bytes), file has {len(data)} bytes"
        )
    records = np.frombuffer(data, _STL_RECORD, count, 84)
    vertices = records["corners"].reshape(-1, 3).astype(np.float64)
    faces = np.arange(3 * count, dtype=np.int64).reshape(-1, 3)
    return RawMesh(vertices, faces, is_soup=True)


# ---- binary PLY ----------------------------------------------------------------------------


@dataclass
class _PlyElement:
    name: str
    count: int
    properties: list[tuple[str, str, str | None]]  # (name, value type, list count type or None)


def _ply_is_binary(data: bytes) -> bool:
    head = data[:4096]
    return b"format binary_" in head


def _parse_ply_header(data: bytes, path: Path) -> tuple[str, list[_PlyElement], int]:
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        raise MeshError(f"not a PLY file or header incomplete: {path.name}")
    body_start = data.index(b"\n", end) + 1
    byte_order, elements = "<", []
    for raw_line in data[:end].decode("ascii", errors="replace").splitlines():
        words = raw_line.split()
        if not words:
            continue
        if words[0] == "format":
            byte_order = ">" if words[1] == "binary_big_endian" else "<"
        elif words[0] == "element":
            elements.append(_PlyElement(words[1], int(words[2]), []))
        elif words[0] == "property" and elements:
            if words[1] == "list":
                elements[-1].properties.append(
                    (words[4], _ply_type(words[3], path), _ply_type(words[2], path))
                )
            else:
                elements[-1].properties.append((words[2], _ply_type(words[1], path), None))
    return byte_order, elements, body_start


def _ply_type(name: str, path: Path) -> str:
    if name not in _PLY_TYPES:
        raise MeshError(f"unknown PLY property type {name!r} in {path.name}")
    return _PLY_TYPES[name]


def _read_binary_ply(data: bytes, path: Path) -> RawMesh:
    byte_order, elements, offset = _parse_ply_header(data, path)
    vertices = faces = None
    face_attributes: dict[str, np.ndarray] = {}
    for element in elements:
        dtype = _fixed_record_dtype(element, byte_order)
        if dtype is None:
            if element.name == "face":
                return _read_with_trimesh(path, ".ply")  # polygons: let trimesh triangulate
            raise MeshError(f"PLY element {element.name!r} with list properties is not supported")
        size = dtype.itemsize * element.count
        if offset + size > len(data):
            raise MeshError(
                f"truncated PLY {path.name}: element {element.name!r} needs {size} bytes, "
                f"{max(len(data) - offset, 0)} left"
            )
        records = np.frombuffer(data, dtype, element.count, offset)
        offset += size
        if element.name == "vertex":
            vertices = np.stack([records[c] for c in ("x", "y", "z")], axis=1).astype(np.float64)
        elif element.name == "face":
            faces, face_attributes = _ply_faces(records, path)
    if vertices is None:
        raise MeshError(f"PLY {path.name} has no vertex element")
    if faces is None or len(faces) == 0:
        raise MeshError(
            f"PLY {path.name} has no faces: a point cloud, but curvhist needs a triangle mesh"
        )
    return RawMesh(vertices, faces, face_attributes=face_attributes)


def _fixed_record_dtype(element: _PlyElement, byte_order: str) -> np.dtype | None:
    """Record dtype of an element; faces are read as triangles (count field checked later)."""
    fields = []
    for name, value_type, count_type in element.properties:
        if count_type is None:
            fields.append((name, byte_order + value_type))
        elif element.name == "face" and name in ("vertex_indices", "vertex_index"):
            fields.append(("_count", byte_order + count_type))
            fields.append(("_indices", byte_order + value_type, 3))
        else:
            return None
    if element.name == "vertex" and not {"x", "y", "z"} <= {f[0] for f in fields}:
        raise MeshError("PLY vertex element lacks x, y or z")
    return np.dtype(fields)


def _ply_faces(records: np.ndarray, path: Path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    if "_indices" not in records.dtype.names:
        raise MeshError(f"PLY face element of {path.name} has no vertex_indices list")
    if len(records) and not np.all(records["_count"] == 3):
        raise MeshError(f"PLY {path.name}: non-triangle faces in a fixed-size layout")
    faces = records["_indices"].astype(np.int64)
    attributes = {
        name: np.array(records[name]) for name in records.dtype.names if not name.startswith("_")
    }
    return faces, attributes


# ---- everything else: trimesh ----------------------------------------------------------------


def _read_with_trimesh(path: Path, suffix: str) -> RawMesh:
    import trimesh

    try:
        loaded = trimesh.load(str(path), file_type=suffix[1:], process=False, force="mesh")
    except Exception as error:  # trimesh raises many kinds on bad files
        raise MeshError(f"cannot read {path.name}: {error}".splitlines()[0]) from None
    vertices = np.asarray(getattr(loaded, "vertices", np.empty((0, 3))), dtype=np.float64)
    faces = np.asarray(getattr(loaded, "faces", np.empty((0, 3))), dtype=np.int64)
    return RawMesh(vertices.reshape(-1, 3), faces.reshape(-1, 3), is_soup=suffix == ".stl")


# ---- writing -------------------------------------------------------------------------------


@contextmanager
def atomic_path(target: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``target``; rename it onto ``target`` on success."""
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(
        prefix=f".{target.name}.", suffix=".tmp", dir=target.parent
    )
    os.close(handle)
    try:
        yield Path(temporary)
        os.chmod(temporary, 0o666 & ~_current_umask())  # mkstemp makes it private (0600)
        os.replace(temporary, target)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def _current_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_ply(
    path: str | os.PathLike,
    vertices: np.ndarray,
    faces: np.ndarray,
    vertex_properties: dict[str, np.ndarray] | None = None,
    face_properties: dict[str, np.ndarray] | None = None,
) -> None:
    """Write a binary little-endian PLY with extra per-vertex and per-face scalar properties.

    Property arrays are written with their own dtype (float64 -> double, int32 -> int,
    uint8 -> uchar); the file is readable by MeshLab, trimesh and this module.
    """
    vertex_properties = vertex_properties or {}
    face_properties = face_properties or {}
    vertex_record = _record(
        {"x": vertices[:, 0], "y": vertices[:, 1], "z": vertices[:, 2], **vertex_properties}
    )
    face_fields = {"_count": np.full(len(faces), 3, np.uint8), "_indices": faces.astype("<i4")}
    face_record = _record({**face_fields, **face_properties})
    header = ["ply", "format binary_little_endian 1.0", "comment written by curvhist"]
    header.append(f"element vertex {len(vertices)}")
    header += [
        f"property {_ply_name(vertex_record.dtype[n])} {n}" for n in vertex_record.dtype.names
    ]
    header.append(f"element face {len(faces)}")
    header.append("property list uchar int vertex_indices")
    header += [
        f"property {_ply_name(face_record.dtype[n])} {n}"
        for n in face_record.dtype.names
        if not n.startswith("_")
    ]
    header.append("end_header\n")
    with atomic_path(path) as temporary, open(temporary, "wb") as stream:
        stream.write("\n".join(header).encode("ascii"))
        stream.write(vertex_record.tobytes())
        stream.write(face_record.tobytes())


def _record(columns: dict[str, np.ndarray]) -> np.ndarray:
    first = next(iter(columns.values()))
    dtype = np.dtype(
        [
            (name, values.dtype.newbyteorder("<"), values.shape[1:])
            for name, values in columns.items()
        ]
    )
    record = np.empty(len(first), dtype)
    for name, values in columns.items():
        record[name] = values
    return record


_PLY_NAMES = {
    "f8": "double",
    "f4": "float",
    "i4": "int",
    "u4": "uint",
    "i2": "short",
    "u2": "ushort",
    "i1": "char",
    "u1": "uchar",
}


def _ply_name(dtype: np.dtype) -> str:
    key = f"{dtype.kind}{dtype.itemsize}"
    if key not in _PLY_NAMES:
        raise ValueError(f"dtype {dtype} cannot be written to PLY")
    return _PLY_NAMES[key]
