"""OFF: a keyword line, the counts 'vertices faces edges', one line per vertex and per face."""

from __future__ import annotations

import numpy as np

from ..errors import MeshError
from .shared import (
    RawMesh,
    as_indices,
    check_index_range,
    check_vertices,
    concatenated_ranges,
    fan_triangles,
    plural,
)
from .tokens import Tokens, blank_comments

_OFF_KEYWORDS = {"OFF", "COFF", "NOFF", "CNOFF", "STOFF", "STCOFF", "STNOFF", "STCNOFF"}


def read_off(data: bytes) -> RawMesh:
    """OFF: a keyword line, 'vertices faces edges', then one line per vertex and per face
    ('n i1 ... in', optionally followed by a colour)."""
    tokens = Tokens.of(blank_comments(data))
    keyword = tokens.text(0) if tokens.count else ""
    if keyword not in _OFF_KEYWORDS:
        raise MeshError(f"line 1: expected the keyword OFF, found {keyword!r}")
    # The counts follow the keyword, on its line or on the next one.
    counts_row = 1 if tokens.row_width[0] == 1 else 0
    if counts_row >= len(tokens.row_first):
        raise MeshError(f"the file ends after {keyword}, before the vertex and face counts")
    counts_first = int(tokens.row_first[counts_row]) + (1 - counts_row)
    counts_width = int(tokens.row_width[counts_row]) - (1 - counts_row)
    counts_line = int(tokens.row_line[counts_row])
    if counts_width not in (2, 3):
        raise MeshError(
            f"line {counts_line}: expected the counts 'vertices faces edges' after {keyword}"
        )
    values = tokens.numbers(np.arange(1, tokens.count))
    vertex_count, face_count = as_indices(
        values[counts_first - 1 : counts_first + 1], lambda k: f"line {counts_line}: the count"
    )
    rows = np.arange(counts_row + 1, len(tokens.row_first))
    declared = int(vertex_count) + int(face_count)
    if vertex_count < 0 or face_count < 0 or len(rows) != declared:
        raise MeshError(
            f"the counts on line {counts_line} declare "
            f"{plural(vertex_count, 'vertex', 'vertices')} and {plural(face_count, 'face')} "
            f"({declared} lines of data), the file has "
            f"{len(rows)} after them"
            + (": the file is truncated or the counts are wrong" if len(rows) < declared else "")
        )
    vertex_rows, face_rows = rows[:vertex_count], rows[vertex_count:]
    vertices = _off_vertices(tokens, values, vertex_rows)
    faces = _off_faces(tokens, values, face_rows, int(vertex_count))
    return RawMesh(vertices, faces)


def _off_vertices(tokens, values, rows) -> np.ndarray:
    widths = tokens.row_width[rows]
    bad = np.flatnonzero((widths < 3) | (widths != widths[:1]))
    if len(bad):
        i = bad[0]
        raise MeshError(
            f"line {tokens.row_line[rows[i]]}: vertex {i} has {widths[i]} values, the first "
            f"vertex has {widths[0]}"
        )
    positions = tokens.row_first[rows][:, None] + np.arange(3) - 1  # values skip the keyword
    vertices = values[positions]
    check_vertices(vertices, lambda i: f"line {tokens.row_line[rows[i]]}: vertex {i}")
    return vertices


def _off_faces(tokens, values, rows, vertex_count: int) -> np.ndarray:
    first = tokens.row_first[rows] - 1
    counts = as_indices(
        values[first], lambda i: f"line {tokens.row_line[rows[i]]}: the corner count"
    )
    widths = tokens.row_width[rows]
    bad = np.flatnonzero((counts < 3) | (widths < counts + 1) | (widths > counts + 5))
    if len(bad):
        i = bad[0]
        raise MeshError(
            f"line {tokens.row_line[rows[i]]}: face {i} has {widths[i]} values for "
            f"{counts[i]} corners (a face needs at least 3, then at most a colour)"
        )
    positions = np.repeat(first + 1, counts) + concatenated_ranges(counts)
    corners = as_indices(
        values[positions], lambda k: f"line {tokens.lines[positions[k] + 1]}: index"
    )
    triangles, polygon = fan_triangles(corners, counts)
    check_index_range(
        triangles, vertex_count, lambda f: f"line {tokens.row_line[rows[polygon[f]]]}: face"
    )
    return triangles
