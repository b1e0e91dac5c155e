"""OBJ: 'v' and 'f' statements, 1-based and negative (counted back) indices; other
statements of the format allowed and ignored."""

from __future__ import annotations

import numpy as np

from ..errors import MeshError
from .shared import RawMesh, as_indices, check_vertices, concatenated_ranges, fan_triangles, plural
from .tokens import Tokens, blank_comments

_OBJ_OTHER = (
    "vt vn vp l p g o s mg usemtl mtllib maplib usemap lod shadow_obj trace_obj bevel c_interp "
    "d_interp cstype deg bmat step curv curv2 surf parm trim hole scrv sp end con ctech stech "
    "call csh"
).split()


def read_obj(data: bytes) -> RawMesh:
    """OBJ: 'v x y z' and 'f a b c ...' statements; corners 'i', 'i/t', 'i//n' or 'i/t/n',
    counted from 1, negative = counted back from the latest vertex."""
    tokens = Tokens.of(blank_comments(data))
    keywords = tokens.row_first
    is_vertex = tokens.is_word(keywords, b"v")
    is_face = tokens.is_word(keywords, b"f")
    _check_obj_statements(tokens, np.flatnonzero(~is_vertex & ~is_face))
    vertex_rows, face_rows = np.flatnonzero(is_vertex), np.flatnonzero(is_face)
    vertices = _obj_vertices(tokens, vertex_rows)
    faces = _obj_faces(tokens, face_rows, vertex_rows)
    return RawMesh(vertices, faces)


def _check_obj_statements(tokens, rows) -> None:
    known = np.zeros(len(rows), bool)
    for word in ("vt", "vn", "g", "o", "s", "usemtl", "mtllib"):  # the common ones, vectorized
        known |= tokens.is_word(tokens.row_first[rows], word.encode())
    for row in rows[~known].tolist():
        word = tokens.text(tokens.row_first[row])
        if word not in _OBJ_OTHER:
            raise MeshError(f"line {tokens.row_line[row]}: {word!r} is not an OBJ statement")


def _obj_vertices(tokens, rows) -> np.ndarray:
    widths = tokens.row_width[rows]
    bad = np.flatnonzero((widths < 4) | (widths > 8))
    if len(bad):
        i = bad[0]
        raise MeshError(
            f"line {tokens.row_line[rows[i]]}: a vertex needs 3 coordinates, found {widths[i] - 1}"
        )
    positions = (tokens.row_first[rows][:, None] + np.arange(1, 4)).ravel()
    vertices = tokens.numbers(positions).reshape(-1, 3)
    check_vertices(vertices, lambda i: f"line {tokens.row_line[rows[i]]}: vertex {i + 1}")
    return vertices


def _obj_faces(tokens, rows, vertex_rows) -> np.ndarray:
    counts = tokens.row_width[rows] - 1
    bad = np.flatnonzero(counts < 3)
    if len(bad):
        i = bad[0]
        raise MeshError(
            f"line {tokens.row_line[rows[i]]}: a face needs at least 3 corners, found {counts[i]}"
        )
    corner_tokens = np.repeat(tokens.row_first[rows] + 1, counts) + concatenated_ranges(counts)
    ends = _before_slash(tokens, corner_tokens)
    try:
        numbers = tokens.numbers(corner_tokens, ends)
    except MeshError as error:
        raise MeshError(f"{error} (a face corner is 'i', 'i/t', 'i//n' or 'i/t/n')") from None
    corner_line = tokens.lines[corner_tokens]
    indices = as_indices(numbers, lambda k: f"line {corner_line[k]}: vertex index")
    zero = np.flatnonzero(indices == 0)
    if len(zero):
        raise MeshError(f"line {corner_line[zero[0]]}: vertex index 0 (OBJ counts from 1)")
    # Negative indices count back from the latest vertex before the face's line.
    before = np.searchsorted(tokens.row_line[vertex_rows], corner_line)
    resolved = np.where(indices > 0, indices - 1, before + indices)
    out = np.flatnonzero((resolved < 0) | (resolved >= len(vertex_rows)))
    if len(out):
        k = out[0]
        raise MeshError(
            f"line {corner_line[k]}: a face refers to vertex {indices[k]}, but the file has "
            f"{plural(len(vertex_rows), 'vertex', 'vertices')}"
            + (" before this line" if indices[k] < 0 else " (counted from 1)")
        )
    triangles, _ = fan_triangles(resolved, counts)
    return triangles


def _before_slash(tokens, selected) -> np.ndarray:
    """End of each selected token, cut at its first '/'."""
    buf = np.frombuffer(tokens.data, np.uint8)
    slashes = np.flatnonzero(buf == ord("/"))
    ends = tokens.ends[selected]
    if len(slashes) == 0:
        return ends
    following = slashes[
        np.minimum(np.searchsorted(slashes, tokens.starts[selected]), len(slashes) - 1)
    ]
    return np.where((following >= tokens.starts[selected]) & (following < ends), following, ends)
