"""Mesh files in and out: STL, PLY, OBJ, OFF.

Every reader is strict: what a header or a count declares must be what the file holds, or
:class:`MeshError` names the file, what the header says and what was found. Binary PLY and
binary STL, the formats of scanners and CAD exports, are parsed with numpy (one ``frombuffer``
call, no Python loop over elements); measured by ``bench/bench_load.py`` for 1M triangles on 2
cores: binary STL read + weld + repair 0.41 s against 2.19 s for ``trimesh.load`` with its
default processing. The text formats (ASCII PLY, ASCII STL, OBJ, OFF) are read by
:mod:`curvhist.text_formats` (one module per format), also vectorized. Welding and the other
repairs run in the Rust core (:func:`curvhist._core.repair_mesh`).

Outputs are written to a temporary name in the target folder and renamed, so a failure never
leaves a half-written file.
"""

from __future__ import annotations

import errno
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from .errors import MeshError
from .text_formats import (
    PlyElement,
    RawMesh,
    check_index_range,
    check_vertices,
    declared_elements,
    plural,
    read_ascii_ply,
    read_ascii_stl,
    read_obj,
    read_off,
)

__all__ = ["RawMesh", "read_mesh_file", "read_npy", "write_ply", "atomic_path"]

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


def read_mesh_file(path: str | os.PathLike, *, as_stored: bool = False) -> RawMesh:
    """Read vertex and face arrays from a mesh file, choosing the parser by suffix and content.

    Vertices are float64 and faces int64, or with ``as_stored`` the binary formats' own
    float32 coordinates and 32-bit indices where the file has them (what :func:`curvhist.load`
    hands to the core, which widens them while copying: no float64/int64 copy at load).

    Raises :class:`MeshError` for a missing, unreadable, truncated, inconsistent or unknown
    file; the message starts with the file name.
    """
    path = Path(path)
    data = _read_bytes(path)
    suffix = path.suffix.lower()
    try:
        if suffix == ".ply":
            return _read_ply(data, as_stored)
        if suffix == ".stl":
            if _stl_is_binary(data):
                return _read_binary_stl(data, as_stored)
            return read_ascii_stl(data)
        if suffix == ".obj":
            return read_obj(data)
        return read_off(data)
    except MeshError as error:
        raise MeshError(f"{path.name}: {error}") from None


def _read_bytes(path: Path) -> bytes:
    suffix = path.suffix.lower()
    if path.is_dir():
        raise MeshError(f"{path} is a folder, not a mesh file")
    if not path.exists():
        raise MeshError(f"mesh file not found: {path}")
    if suffix not in SUPPORTED_SUFFIXES:
        raise MeshError(
            f"{path.name}: unknown mesh format {suffix or '(no suffix)'!r}, "
            f"expected one of {', '.join(SUPPORTED_SUFFIXES)}"
        )
    try:
        data = path.read_bytes()
    except OSError as error:
        raise MeshError(f"cannot read {path}: {_os_reason(error)}") from None
    if not data:
        raise MeshError(f"{path.name}: the file is empty (0 bytes)")
    return data


def _os_reason(error: OSError) -> str:
    """An operating-system error in plain words."""
    reasons = {
        errno.EACCES: "permission denied (the file is not readable for this user)",
        errno.EPERM: "permission denied",
        errno.EISDIR: "it is a folder",
        errno.ENOENT: "it does not exist",
        errno.EIO: "input/output error (a damaged disk or a dropped network drive?)",
    }
    return reasons.get(error.errno, error.strerror or type(error).__name__)


def read_npy(path: str | os.PathLike, what: str = "labels") -> np.ndarray:
    """The array of a ``.npy`` file (no pickled objects), or :class:`MeshError` in plain
    words: a folder, a missing or unreadable file, or not a NumPy array file."""
    path = Path(path)
    if path.is_dir():
        raise MeshError(f"{path} is a folder, not a {what} file")
    if not path.exists():
        raise MeshError(f"{what} file not found: {path}")
    try:
        return np.load(path, allow_pickle=False)
    except OSError as error:
        raise MeshError(f"cannot read {what} {path}: {_os_reason(error)}") from None
    except (ValueError, EOFError):  # pickled objects, another format, an empty file
        raise MeshError(
            f"cannot read {what} {path}: not a NumPy .npy array of numbers ({what} are saved "
            f"with numpy.save(path, array), one integer per face)"
        ) from None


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


def _read_binary_stl(data: bytes, as_stored: bool = False) -> RawMesh:
    if len(data) < 84:
        raise MeshError(
            f"a binary STL starts with 84 bytes (header and triangle count), the file has "
            f"{len(data)}"
        )
    count = int(np.frombuffer(data, "<u4", 1, 80)[0])
    held = (len(data) - 84) // _STL_RECORD.itemsize
    if held != count:  # fewer than 50 bytes after the last triangle are padding
        raise MeshError(
            f"the header says {plural(count, 'triangle')}, the file holds {held} "
            f"({len(data)} bytes; 84 + 50 per triangle)"
            + (": the file is truncated" if held < count else "")
        )
    records = np.frombuffer(data, _STL_RECORD, count, 84)
    vertices = records["corners"].reshape(-1, 3).astype(np.float32 if as_stored else np.float64)
    check_vertices(vertices, lambda i: f"triangle {i // 3 + 1}, corner {i % 3 + 1},")
    narrow = as_stored and 3 * count <= np.iinfo(np.int32).max
    faces = np.arange(3 * count, dtype=np.int32 if narrow else np.int64).reshape(-1, 3)
    return RawMesh(vertices, faces, is_soup=True)


# ---- PLY -----------------------------------------------------------------------------------


def _read_ply(data: bytes, as_stored: bool = False) -> RawMesh:
    encoding, elements, body_start, header_lines = _parse_ply_header(data)
    names = [element.name for element in elements]
    if "vertex" not in names:
        raise MeshError("the PLY header declares no vertex element")
    if "face" not in names or elements[names.index("face")].count == 0:
        raise MeshError("it has no faces: a point cloud, but curvhist needs a triangle mesh")
    if encoding == "ascii":
        raw = read_ascii_ply(data[body_start:], elements, header_lines + 1)
    else:
        order = ">" if "big" in encoding else "<"
        raw = _read_binary_ply(data, elements, body_start, order, as_stored)
    vertex_count = elements[names.index("vertex")].count
    check_index_range(raw.faces, vertex_count, lambda f: f"triangle {f}")
    return raw


_PLY_FORMATS = ("ascii", "binary_little_endian", "binary_big_endian")


def _parse_ply_header(data: bytes) -> tuple[str, list[PlyElement], int, int]:
    """(format, elements, offset of the body, number of header lines)."""
    if not data.startswith(b"ply"):
        raise MeshError("not a PLY file: it does not start with 'ply'")
    end = data.find(b"end_header")
    if end < 0:
        raise MeshError("the PLY header has no end_header line: not a PLY file, or truncated")
    newline = data.find(b"\n", end)
    body_start = len(data) if newline < 0 else newline + 1
    lines = data[:end].decode("ascii", errors="replace").splitlines()
    encoding, elements = None, []
    for number, line in enumerate(lines, start=1):
        words = line.split()
        if not words or words[0] in ("ply", "comment", "obj_info"):
            continue
        if words[0] == "format":
            if len(words) < 2 or words[1] not in _PLY_FORMATS:
                raise MeshError(f"header line {number}: unknown PLY format {line.strip()!r}")
            encoding = words[1]
        elif words[0] == "element":
            elements.append(_ply_element(words, number))
        elif words[0] == "property":
            if not elements:
                raise MeshError(f"header line {number}: a property before any element")
            elements[-1].properties.append(_ply_property(words, number))
        else:
            raise MeshError(f"header line {number}: unknown PLY keyword {words[0]!r}")
    if encoding is None:
        raise MeshError("the PLY header has no format line")
    for element in elements:
        if element.name == "vertex":
            missing = set("xyz") - {name for name, _, _ in element.properties}
            if missing:
                raise MeshError(f"the vertex element has no {', '.join(sorted(missing))} property")
    return encoding, elements, body_start, len(lines) + 1


def _ply_element(words: list[str], number: int) -> PlyElement:
    if len(words) != 3 or not words[2].isdigit():
        raise MeshError(
            f"header line {number}: expected 'element <name> <count>', found {' '.join(words)!r}"
        )
    return PlyElement(words[1], int(words[2]), [])


def _ply_property(words: list[str], number: int) -> tuple[str, str, str | None]:
    if len(words) == 5 and words[1] == "list":
        return words[4], _ply_type(words[3], number), _ply_type(words[2], number)
    if len(words) == 3 and words[1] != "list":
        return words[2], _ply_type(words[1], number), None
    raise MeshError(f"header line {number}: cannot read the property {' '.join(words)!r}")


def _ply_type(name: str, number: int) -> str:
    if name not in _PLY_TYPES:
        raise MeshError(f"header line {number}: unknown PLY property type {name!r}")
    return _PLY_TYPES[name]


def _read_binary_ply(
    data: bytes, elements, offset: int, byte_order: str, as_stored: bool = False
) -> RawMesh:
    vertices = faces = None
    face_attributes: dict[str, np.ndarray] = {}
    for index, element in enumerate(elements):
        dtype = _fixed_record_dtype(element, byte_order)
        if dtype is None:
            if element.name == "face":  # e.g. texture coordinates per corner: let trimesh read
                return _read_ply_with_trimesh(data, elements)
            raise MeshError(
                f"the {element.single} element has lists curvhist cannot read in a binary PLY"
            )
        size = dtype.itemsize * element.count
        if offset + size > len(data):
            raise MeshError(_binary_ply_short(data, elements, index, offset, dtype))
        records = np.frombuffer(data, dtype, element.count, offset)
        offset += size
        if element.name == "vertex":
            vertices = _ply_vertices(records, as_stored)
            check_vertices(vertices, lambda i: f"vertex {i}")
        elif element.name == "face":
            faces, face_attributes = _ply_faces(records, as_stored)
    leftover = len(data) - offset
    if leftover >= _fixed_record_dtype(elements[-1], byte_order).itemsize:
        raise MeshError(
            f"the header declares {declared_elements(elements)}, but {leftover} bytes follow the "
            f"last {elements[-1].single}: the header's counts are too small"
        )
    return RawMesh(vertices, faces, face_attributes=face_attributes)


def _read_ply_with_trimesh(data: bytes, elements: list[PlyElement]) -> RawMesh:
    """Binary PLY layouts numpy cannot read in one call, read by trimesh and checked against
    the header's counts (trimesh drops what does not fit without a word)."""
    import io

    import trimesh

    try:
        loaded = trimesh.load(io.BytesIO(data), file_type="ply", process=False, force="mesh")
    except Exception:  # noqa: BLE001 - trimesh raises many kinds on bad files
        raise MeshError("the binary PLY body does not match its header") from None
    vertices = np.asarray(getattr(loaded, "vertices", np.empty((0, 3))), np.float64)
    faces = np.asarray(getattr(loaded, "faces", np.empty((0, 3))), np.int64).reshape(-1, 3)
    counts = {element.name: element.count for element in elements}
    if len(vertices) != counts["vertex"] or len(faces) < counts["face"]:
        raise MeshError(
            f"the header declares {declared_elements(elements)}, the file holds "
            f"{plural(len(vertices), 'vertex', 'vertices')} and {plural(len(faces), 'triangle')}"
        )
    return RawMesh(vertices.reshape(-1, 3), faces)


def _binary_ply_short(data, elements, index, offset, dtype) -> str:
    element = elements[index]
    left = max(len(data) - offset, 0)
    return (
        f"the header declares {declared_elements(elements)}, but the file ends "
        f"{left} bytes into the {element.noun(element.count).split(' ', 1)[1]} "
        f"(room for {element.noun(left // dtype.itemsize)} of {dtype.itemsize} bytes): "
        f"the file is truncated or the header's counts are wrong"
    )


def _fixed_record_dtype(element: PlyElement, byte_order: str) -> np.dtype | None:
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
    return np.dtype(fields)


def _ply_vertices(records: np.ndarray, as_stored: bool) -> np.ndarray:
    """(n, 3) coordinates: float64, or float32 when ``as_stored`` and the file's are."""
    stored = np.result_type(*(records.dtype[c] for c in "xyz"))
    narrow = as_stored and stored.kind == "f" and stored.itemsize <= 4
    dtype = np.float32 if narrow else np.float64
    vertices = np.empty((len(records), 3), dtype)
    for axis, name in enumerate("xyz"):
        vertices[:, axis] = records[name]
    return vertices


def _ply_faces(
    records: np.ndarray, as_stored: bool = False
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    if "_indices" not in records.dtype.names:
        raise MeshError("the face element has no vertex_indices list")
    wrong = np.flatnonzero(records["_count"] != 3)
    if len(wrong):
        raise MeshError(
            f"face {wrong[0]} has {records['_count'][wrong[0]]} corners; curvhist reads binary "
            f"PLY faces with 3 (triangles) only"
        )
    stored = records.dtype["_indices"].base
    fits = stored.itemsize < 4 or (stored.kind == "i" and stored.itemsize == 4)  # in int32
    faces = records["_indices"].astype(np.int32 if as_stored and fits else np.int64)
    attributes = {
        name: np.array(records[name]) for name in records.dtype.names if not name.startswith("_")
    }
    return faces, attributes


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
    uint8 -> uchar); the file is readable by MeshLab, trimesh and this module. The records
    are built and written :data:`_RECORDS_PER_WRITE` rows at a time, so that the only
    temporary is one block (a whole-file record of 1M faces was 21 MB, beside the faces'
    int32 copy).
    """
    vertex_columns = {
        "x": vertices[:, 0],
        "y": vertices[:, 1],
        "z": vertices[:, 2],
        **(vertex_properties or {}),
    }
    face_columns = {
        "_count": np.full(min(len(faces), _RECORDS_PER_WRITE), 3, np.uint8),
        "_indices": faces,
        **(face_properties or {}),
    }
    vertex_dtype = _record_dtype(vertex_columns)
    face_dtype = _record_dtype({**face_columns, "_indices": faces.astype("<i4", copy=False)[:0]})
    header = ["ply", "format binary_little_endian 1.0", "comment written by curvhist"]
    header.append(f"element vertex {len(vertices)}")
    header += [f"property {_ply_name(vertex_dtype[n])} {n}" for n in vertex_dtype.names]
    header.append(f"element face {len(faces)}")
    header.append("property list uchar int vertex_indices")
    header += [
        f"property {_ply_name(face_dtype[n])} {n}"
        for n in face_dtype.names
        if not n.startswith("_")
    ]
    header.append("end_header\n")
    with atomic_path(path) as temporary, open(temporary, "wb") as stream:
        stream.write("\n".join(header).encode("ascii"))
        _write_records(stream, vertex_columns, vertex_dtype, len(vertices))
        _write_records(stream, face_columns, face_dtype, len(faces), constant=("_count",))


#: Rows of a PLY element built and written at once by :func:`write_ply`.
_RECORDS_PER_WRITE = 1 << 16


def _record_dtype(columns: dict[str, np.ndarray]) -> np.dtype:
    return np.dtype(
        [
            (name, values.dtype.newbyteorder("<"), values.shape[1:])
            for name, values in columns.items()
        ]
    )


def _write_records(stream, columns: dict, dtype: np.dtype, rows: int, constant=()) -> None:
    """The rows of ``columns`` as records of ``dtype``, one block at a time; the columns named
    in ``constant`` hold one block's worth of a repeated value."""
    block = np.empty(min(rows, _RECORDS_PER_WRITE), dtype)
    for name in constant:
        block[name] = columns[name][: len(block)]
    for start in range(0, rows, _RECORDS_PER_WRITE):
        stop = min(start + _RECORDS_PER_WRITE, rows)
        part = block[: stop - start]
        for name, values in columns.items():
            if name not in constant:
                part[name] = values[start:stop]
        stream.write(part.data)  # the block's own memory, not a copy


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
