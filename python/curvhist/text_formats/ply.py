"""The body of an ASCII PLY: one line per element, counts and value counts as the header says.

The header itself is parsed by :mod:`curvhist.io` (shared with binary PLY).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import MeshError
from .shared import (
    RawMesh,
    as_indices,
    check_vertices,
    concatenated_ranges,
    fan_triangles,
    plural,
    shown,
)
from .tokens import Tokens


@dataclass
class PlyElement:
    name: str
    count: int
    properties: list  # (name, numpy value type, numpy list count type or None)

    def noun(self, count: int | None = None) -> str:
        count = self.count if count is None else count
        forms = {"vertex": ("vertex", "vertices"), "face": ("face", "faces")}
        singular, plural_form = forms.get(self.name, (f"{self.name!r} element", None))
        return plural(count, singular, plural_form or f"{self.name!r} elements")

    @property
    def single(self) -> str:
        return {"vertex": "vertex", "face": "face"}.get(self.name, f"{self.name!r} element")


def declared_elements(elements: list[PlyElement]) -> str:
    """'42 vertices and 80 faces'."""
    words = [element.noun() for element in elements]
    return " and ".join(words) if len(words) <= 2 else ", ".join(words)


def read_ascii_ply(data: bytes, elements: list[PlyElement], first_line: int) -> RawMesh:
    """The body of an ASCII PLY (``data``, starting on file line ``first_line``): one line per
    element, counts and value counts exactly as the header declares."""
    tokens = Tokens.of(data, first_line)
    values = tokens.numbers()
    declared = sum(element.count for element in elements)
    if len(tokens.row_first) != declared:
        raise MeshError(_ply_count_mismatch(tokens, values, elements, declared))
    vertices, faces, attributes, row = None, None, {}, 0
    for element in elements:
        rows = np.arange(row, row + element.count)
        row += element.count
        if element.name == "face":
            faces, attributes = _ascii_ply_faces(tokens, values, element, rows)
        elif element.name == "vertex":
            table = _ascii_ply_table(tokens, values, element, rows)
            # Rounded to the declared type (e.g. float32), as the binary reader reads them.
            columns = {
                name: (i, value_type) for i, (name, value_type, _) in enumerate(element.properties)
            }
            vertices = np.stack(
                [table[:, columns[a][0]].astype(columns[a][1]) for a in "xyz"], axis=1
            ).astype(np.float64)
            check_vertices(vertices, lambda i: f"line {tokens.row_line[i]}: vertex {i}")
        else:
            _walk_rows(tokens, values, element, rows)  # checked, then ignored
    return RawMesh(vertices, faces, face_attributes=attributes)


def _ply_count_mismatch(tokens, values, elements, declared) -> str:
    found = len(tokens.row_first)
    message = (
        f"the header declares {declared_elements(elements)} ({declared} lines of data), "
        f"the file has {found} lines after the header"
    )
    misfit = _first_misfit(tokens, values, elements)
    if misfit:
        return f"{message}; {misfit}"
    if found < declared:
        return f"{message}: the file is truncated or the header's counts are wrong"
    return f"{message}: {found - declared} lines after the last {elements[-1].single} are extra"


def _first_misfit(tokens, values, elements) -> str | None:
    """The first line that cannot be the element the header's counts make it."""
    row = 0
    for element in elements:
        rows = np.arange(row, min(row + element.count, len(tokens.row_first)))
        row += element.count
        problem = _row_problem(tokens, values, element, rows)
        if problem is not None:
            index, reason = problem
            line = tokens.row_line[rows[index]]
            return f"line {line} would be {element.single} {index} but {reason}"
        if row >= len(tokens.row_first):
            return None
    return None


def _split_list(element: PlyElement) -> tuple[int, int] | None:
    """(scalars before, scalars after) the element's one list property; None if it has not
    exactly one."""
    lists = [i for i, (_, _, count_type) in enumerate(element.properties) if count_type]
    if len(lists) != 1:
        return None
    return lists[0], len(element.properties) - lists[0] - 1


def _row_problem(tokens, values, element, rows) -> tuple[int, str] | None:
    """(position in ``rows``, reason) of the first row with the wrong number of values."""
    widths = tokens.row_width[rows]
    if not any(count_type for _, _, count_type in element.properties):
        expected = len(element.properties)
        bad = np.flatnonzero(widths != expected)
        if len(bad):
            return int(bad[0]), f"has {widths[bad[0]]} values, a {element.single} has {expected}"
        return None
    split = _split_list(element)
    if split is None:
        return None  # several lists: checked row by row in _walk_rows
    before, after = split
    counts = values[np.minimum(tokens.row_first[rows] + before, len(values) - 1)]
    bad = np.flatnonzero(
        (widths <= before)
        | (counts != np.floor(counts))
        | (counts < 0)
        | (widths != before + 1 + counts + after)
    )
    if len(bad):
        i = int(bad[0])
        if widths[i] <= before or counts[i] != np.floor(counts[i]) or counts[i] < 0:
            return i, f"its list length {shown(counts[i])} is not a count"
        return i, (
            f"has {widths[i]} values where its list length {int(counts[i])} needs "
            f"{before + 1 + int(counts[i]) + after}"
        )
    return None


def _ascii_ply_table(tokens, values, element, rows) -> np.ndarray:
    """(count, properties) values of an element with scalar properties only."""
    problem = _row_problem(tokens, values, element, rows)
    if problem is not None:
        index, reason = problem
        raise MeshError(f"line {tokens.row_line[rows[index]]}: {element.single} {index} {reason}")
    width = len(element.properties)
    if len(rows) == 0:
        return np.empty((0, width))
    start = tokens.row_first[rows[0]]
    return values[start : start + width * len(rows)].reshape(len(rows), width)


def _ascii_ply_faces(tokens, values, element, rows):
    split = _split_list(element)
    names = [name for name, _, _ in element.properties]
    if split is None or names[split[0]] not in ("vertex_indices", "vertex_index"):
        if "vertex_indices" not in names and "vertex_index" not in names:
            raise MeshError("the face element has no vertex_indices list")
        return _walk_faces(tokens, values, element, rows)
    problem = _row_problem(tokens, values, element, rows)
    if problem is not None:
        index, reason = problem
        raise MeshError(f"line {tokens.row_line[rows[index]]}: face {index} {reason}")
    before, after = split
    first = tokens.row_first[rows]
    counts = values[first + before].astype(np.int64)
    small = np.flatnonzero(counts < 3)
    if len(small):
        i = small[0]
        raise MeshError(
            f"line {tokens.row_line[rows[i]]}: face {i} has {counts[i]} corners, a face needs 3"
        )
    corner_positions = np.repeat(first + before + 1, counts) + concatenated_ranges(counts)
    corners = as_indices(
        values[corner_positions],
        lambda k: f"line {tokens.lines[corner_positions[k]]}: vertex index",
    )
    triangles, polygon = fan_triangles(corners, counts)
    attributes = {}
    for offset, (name, value_type, _) in enumerate(element.properties):
        if offset == before:
            continue
        position = (
            first + offset if offset < before else first + before + 1 + counts + offset - before - 1
        )
        attributes[name] = values[position].astype(value_type)[polygon]
    return triangles, attributes


def _walk_rows(tokens, values, element, rows) -> list[list[np.ndarray]]:
    """Element values row by row, for layouts with several lists (rare: a Python loop)."""
    table = []
    for position, row in enumerate(rows.tolist()):
        at, end = int(tokens.row_first[row]), int(tokens.row_first[row] + tokens.row_width[row])
        fields = []
        for _, _, count_type in element.properties:
            if count_type is None:
                fields.append(values[at : at + 1])
                at += 1
                continue
            count = values[at] if at < end else -1
            if count != int(count) or count < 0:
                raise MeshError(
                    f"line {tokens.row_line[row]}: {element.single} {position} has a list length "
                    f"that is not a count"
                )
            fields.append(values[at + 1 : at + 1 + int(count)])
            at += 1 + int(count)
        if at != end:
            raise MeshError(
                f"line {tokens.row_line[row]}: {element.single} {position} has "
                f"{tokens.row_width[row]} values, its properties take {at - tokens.row_first[row]}"
            )
        table.append(fields)
    return table


def _walk_faces(tokens, values, element, rows):
    names = [name for name, _, _ in element.properties]
    column = names.index("vertex_indices" if "vertex_indices" in names else "vertex_index")
    table = _walk_rows(tokens, values, element, rows)
    polygons = [fields[column] for fields in table]
    counts = np.array([len(p) for p in polygons], np.int64)
    small = np.flatnonzero(counts < 3)
    if len(small):
        i = small[0]
        raise MeshError(
            f"line {tokens.row_line[rows[i]]}: face {i} has {counts[i]} corners, a face needs 3"
        )
    corners = np.concatenate(polygons) if polygons else np.empty(0)
    corners = as_indices(corners, lambda k: "a face's vertex index")
    triangles, polygon = fan_triangles(corners, counts)
    attributes = {
        name: np.array([fields[i][0] for fields in table]).astype(value_type)[polygon]
        for i, (name, value_type, count_type) in enumerate(element.properties)
        if count_type is None
    }
    return triangles, attributes
