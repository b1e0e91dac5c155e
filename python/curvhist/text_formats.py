"""Strict readers of the text mesh formats: ASCII PLY, OFF, OBJ and ASCII STL.

trimesh reads these leniently: a PLY header that declares more vertices than there are makes
face lines into vertices, missing faces are not noticed, an OBJ index 0 becomes the last vertex.
These readers check every count a format states against what the file holds and raise
:class:`MeshError` naming the file, the line and what was expected.

No Python loop per line: one numpy pass finds every whitespace-separated token with its line
number (:class:`Tokens`), and one ``numpy.fromstring`` call converts the selected tokens to
numbers. Only when that conversion fails does a loop look for the first bad token, to name it.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import MeshError

_SEPARATOR = np.zeros(256, bool)
_SEPARATOR[[9, 10, 11, 12, 13, 32]] = True  # tab, newline, vertical tab, form feed, CR, space

_NUMBER = re.compile(rb"[+-]?((\d+\.?\d*|\.\d+)([eE][+-]?\d+)?|inf|infinity|nan)", re.IGNORECASE)


@dataclass
class Tokens:
    """Whitespace-separated tokens of a text: byte ranges, file line numbers and row table.

    ``first_line`` is the file line number of the text's first byte. A *row* is a line with at
    least one token; ``row_first`` is the index of its first token, ``row_width`` its token
    count and ``row_line`` its file line number.
    """

    data: bytes
    starts: np.ndarray
    ends: np.ndarray
    lines: np.ndarray
    row_first: np.ndarray
    row_width: np.ndarray
    row_line: np.ndarray

    @classmethod
    def of(cls, data: bytes, first_line: int = 1) -> Tokens:
        buf = np.frombuffer(data, np.uint8)
        separator = _SEPARATOR[buf]
        before = np.concatenate(([True], separator[:-1]))
        after = np.concatenate((separator[1:], [True]))
        starts = np.flatnonzero(~separator & before)
        ends = np.flatnonzero(~separator & after) + 1
        newlines = np.flatnonzero(buf == 10)
        lines = np.searchsorted(newlines, starts) + first_line
        row_first = np.flatnonzero(np.diff(lines, prepend=-1)) if len(lines) else lines
        row_width = np.diff(np.append(row_first, len(lines)))
        return cls(data, starts, ends, lines, row_first, row_width, lines[row_first])

    @property
    def count(self) -> int:
        return len(self.starts)

    def text(self, token: int, limit: int = 24) -> str:
        raw = self.data[self.starts[token] : self.ends[token]]
        shown = raw[:limit].decode("utf-8", errors="replace")
        return shown + ("..." if len(raw) > limit else "")

    def is_word(self, tokens: np.ndarray, word: bytes) -> np.ndarray:
        """Which of ``tokens`` (indices) are exactly ``word``."""
        buf = np.frombuffer(self.data, np.uint8)
        starts = self.starts[tokens]
        match = (self.ends[tokens] - starts) == len(word)
        for offset, byte in enumerate(word):
            position = np.minimum(starts + offset, len(buf) - 1)
            match &= buf[position] == byte
        return match

    def numbers(self, tokens: np.ndarray | None = None, ends: np.ndarray | None = None):
        """The selected tokens (all when None) as float64; ``ends`` may cut each token short
        (e.g. at the first ``/`` of an OBJ corner). Raises :class:`MeshError` naming the
        line of the first token that is not a number (see :func:`_report_bad_number`)."""
        whole = tokens is None and ends is None
        starts = self.starts if tokens is None else self.starts[tokens]
        if ends is None:
            ends = self.ends if tokens is None else self.ends[tokens]
        if len(starts) == 0:
            return np.empty(0)
        text = self.data if whole else _keep_ranges(self.data, starts, ends)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            try:
                values = np.fromstring(text, dtype=np.float64, sep=" ")
            except (ValueError, DeprecationWarning):
                values = None
        if values is None or len(values) != len(starts):
            raise self._bad_number(starts, ends)
        return values

    def numbers_except(self, skipped: np.ndarray) -> np.ndarray:
        """Every token but the ``skipped`` ones (indices, e.g. keywords already checked) as
        float64, in order. The skipped tokens' bytes are blanked in a copy of the text, which
        is parsed in one call: no gather of the kept tokens (3x faster than :meth:`numbers`
        for an ASCII STL, whose numbers are 12 of every 21 tokens). Raises as :meth:`numbers`
        does when a kept token is not a number."""
        inside = np.zeros(len(self.data) + 1, np.int8)
        inside[self.starts[skipped]] = 1
        inside[self.ends[skipped]] = -1  # tokens never touch: no end is another's start
        text = np.frombuffer(self.data, np.uint8).copy()
        text[np.cumsum(inside[:-1], dtype=np.int8).view(bool)] = ord(" ")
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            try:
                values = np.fromstring(text.tobytes(), dtype=np.float64, sep=" ")
            except (ValueError, DeprecationWarning):
                values = None
        if values is None or len(values) != self.count - len(skipped):
            kept = np.setdiff1d(np.arange(self.count), skipped, assume_unique=True)
            return self.numbers(kept)  # raises, naming the line of the first bad token
        return values

    def _bad_number(self, starts: np.ndarray, ends: np.ndarray) -> MeshError:
        for start, end in zip(starts.tolist(), ends.tolist()):
            word = self.data[start:end]
            if not _NUMBER.fullmatch(word):
                line = int(np.searchsorted(self.starts, start, side="right") - 1)
                shown = word[:24].decode("utf-8", errors="replace") or "(nothing)"
                return MeshError(f"line {int(self.lines[line])}: {shown!r} is not a number")
        return MeshError("a value could not be read as a number")  # not reached in practice


def _keep_ranges(data: bytes, starts: np.ndarray, ends: np.ndarray) -> bytes:
    """The byte ranges [start, end) of ``data``, each followed by a space: one gather, in time
    proportional to the bytes kept."""
    index = np.int32 if len(data) < 2**31 - 1 else np.int64  # half the memory when it fits
    starts, ends = starts.astype(index), ends.astype(index)
    lengths = ends - starts
    spans = lengths + 1  # each range and its space
    offsets = np.cumsum(spans, dtype=np.int64).astype(index) - spans
    gather = np.repeat(starts - offsets, spans) + np.arange(int(spans.sum()), dtype=index)
    gather[offsets + lengths] = len(data)  # the appended space
    return np.append(np.frombuffer(data, np.uint8), np.uint8(32))[gather].tobytes()


def blank_comments(data: bytes, marker: int = ord("#")) -> bytes:
    """Replace every comment (from ``marker`` to the end of its line) with spaces."""
    buf = np.frombuffer(data, np.uint8)
    hashes = np.flatnonzero(buf == marker)
    if len(hashes) == 0:
        return data
    # Each comment ends at the next newline, or at the end of the text after the last one.
    newlines = np.append(np.flatnonzero(buf == 10), len(buf))
    line_ends = newlines[np.searchsorted(newlines, hashes)]
    keep = np.ones(len(buf), bool)
    if len(hashes) < 10_000:  # usually a few header lines: no pass over every byte
        for start, end in zip(hashes.tolist(), line_ends.tolist()):
            keep[start:end] = False
    else:
        marks = np.zeros(len(buf) + 1, np.int64)
        np.add.at(marks, hashes, 1)
        np.add.at(marks, line_ends, -1)
        keep = np.cumsum(marks[:-1]) == 0
    return np.where(keep, buf, np.uint8(32)).tobytes()


# ---- shared checks ----------------------------------------------------------------------------


def as_indices(values: np.ndarray, what) -> np.ndarray:
    """Integral float values as int64; ``what(i)`` describes value ``i`` for the message."""
    bad = np.flatnonzero(
        (values != np.floor(values)) | ~np.isfinite(values) | (np.abs(values) > 2**53)
    )
    if len(bad):
        raise MeshError(f"{what(bad[0])}: {_shown(values[bad[0]])} is not a whole number")
    return values.astype(np.int64)


def _shown(value: float) -> str:
    return f"{value:g}"


def fan_triangles(corners: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Triangulate polygons as fans: corners of all polygons concatenated, ``counts`` corners
    each. Returns (triangles, polygon of each triangle)."""
    polygon = np.repeat(np.arange(len(counts)), counts - 2)
    first = (np.cumsum(counts) - counts)[polygon]
    step = np.arange(len(polygon)) - (np.cumsum(counts - 2) - (counts - 2))[polygon]
    triangles = np.stack(
        [corners[first], corners[first + step + 1], corners[first + step + 2]], axis=1
    )
    return triangles, polygon


def check_vertices(vertices: np.ndarray, where) -> None:
    """Finite coordinates; ``where(i)`` names vertex ``i`` for the message."""
    bad = np.flatnonzero(~np.isfinite(vertices).all(axis=1))
    if len(bad):
        raise MeshError(f"{where(bad[0])} has a NaN or infinite coordinate")


def check_index_range(faces: np.ndarray, vertex_count: int, where, base: int = 0) -> None:
    """Every index in [0, vertex_count); ``where(f)`` names face ``f``, indices shown + base."""
    bad = np.flatnonzero(((faces < 0) | (faces >= vertex_count)).any(axis=1))
    if len(bad):
        index = faces[bad[0]][(faces[bad[0]] < 0) | (faces[bad[0]] >= vertex_count)][0]
        raise MeshError(
            f"{where(bad[0])} refers to vertex {index + base}, but there are {vertex_count} "
            f"vertices (numbered {base} to {vertex_count - 1 + base})"
        )


def plural(count: int, singular: str, plural_form: str | None = None) -> str:
    word = singular if count == 1 else (plural_form or singular + "s")
    return f"{count} {word}"


def prefixed(path: Path, error: MeshError) -> MeshError:
    """The error with the file name in front."""
    return MeshError(f"{path.name}: {error}")


@dataclass
class RawMesh:
    """Arrays as read from a file, before validation and repair.

    ``face_attributes`` holds per-face scalar properties of a PLY file (e.g. ``segment``), in
    the order of ``faces`` (a polygon's value repeated for each of its triangles).
    """

    vertices: np.ndarray
    faces: np.ndarray
    is_soup: bool = False
    face_attributes: dict = None

    def __post_init__(self):
        if self.face_attributes is None:
            self.face_attributes = {}


# ---- ASCII PLY ---------------------------------------------------------------------------------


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
            return i, f"its list length {_shown(counts[i])} is not a count"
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
    corner_positions = np.repeat(first + before + 1, counts) + _ranges(counts)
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


def _ranges(counts: np.ndarray) -> np.ndarray:
    """0..n-1 for each n of ``counts``, concatenated."""
    starts = np.cumsum(counts) - counts
    return np.arange(int(counts.sum())) - np.repeat(starts, counts)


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


# ---- OFF ---------------------------------------------------------------------------------------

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
    positions = np.repeat(first + 1, counts) + _ranges(counts)
    corners = as_indices(
        values[positions], lambda k: f"line {tokens.lines[positions[k] + 1]}: index"
    )
    triangles, polygon = fan_triangles(corners, counts)
    check_index_range(
        triangles, vertex_count, lambda f: f"line {tokens.row_line[rows[polygon[f]]]}: face"
    )
    return triangles


# ---- OBJ ---------------------------------------------------------------------------------------

#: Statements of the OBJ format other than 'v' and 'f': allowed and ignored.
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
    corner_tokens = np.repeat(tokens.row_first[rows] + 1, counts) + _ranges(counts)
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


# ---- ASCII STL ---------------------------------------------------------------------------------

#: The 21 tokens of one facet; None marks a number.
_FACET = (
    [b"facet", b"normal", None, None, None, b"outer", b"loop"]
    + [b"vertex", None, None, None] * 3
    + [
        b"endloop",
        b"endfacet",
    ]
)


def read_ascii_stl(data: bytes) -> RawMesh:
    """ASCII STL: 'solid name', facets of exactly three vertices, 'endsolid name' (repeated
    for several solids). A missing 'endsolid' means the file was cut short."""
    tokens = Tokens.of(data)
    if tokens.count == 0:
        raise MeshError("the file holds only white space")
    heads = tokens.row_first
    is_solid = tokens.is_word(heads, b"solid")
    is_end = tokens.is_word(heads, b"endsolid")
    if not is_solid[0]:
        raise MeshError(f"line {tokens.row_line[0]}: an ASCII STL starts with 'solid'")
    if not is_end[-1]:
        raise MeshError(_cut_short(tokens, is_solid))
    markers = np.flatnonzero(is_solid | is_end)
    if not (
        np.all(is_solid[markers[0::2]]) and np.all(is_end[markers[1::2]]) and len(markers) % 2 == 0
    ):
        raise MeshError("'solid' and 'endsolid' lines do not pair up")
    row_of_token = np.repeat(np.arange(len(heads)), tokens.row_width)
    body_mask = ~(is_solid | is_end)[row_of_token]
    body = np.flatnonzero(body_mask)
    facet_count = len(body) // len(_FACET)
    facets = body[: facet_count * len(_FACET)].reshape(facet_count, len(_FACET))
    for position, word in enumerate(_FACET):
        if word is None:
            continue
        wrong = np.flatnonzero(~tokens.is_word(facets[:, position], word))
        if len(wrong):
            token = facets[wrong[0], position]
            raise MeshError(
                f"line {tokens.lines[token]}: facet {wrong[0] + 1} has {tokens.text(token)!r} "
                f"where {word.decode()!r} belongs (a facet has exactly 3 vertices)"
            )
    if len(body) % len(_FACET):
        token = body[facet_count * len(_FACET)]
        raise MeshError(f"line {tokens.lines[token]}: facet {facet_count + 1} is incomplete")
    numbers = [position for position, word in enumerate(_FACET) if word is None]
    words = [position for position, word in enumerate(_FACET) if word is not None]
    skipped = np.sort(np.concatenate([np.flatnonzero(~body_mask), facets[:, words].ravel()]))
    values = tokens.numbers_except(skipped).reshape(facet_count, len(numbers))
    vertices = values[:, 3:].reshape(-1, 3)
    check_vertices(
        vertices, lambda i: f"line {tokens.lines[facets[i // 3, 8 + 4 * (i % 3)]]}: vertex"
    )
    faces = np.arange(len(vertices), dtype=np.int64).reshape(-1, 3)
    return RawMesh(vertices, faces, is_soup=True)


def _cut_short(tokens: Tokens, is_solid: np.ndarray) -> str:
    """What a file without its last 'endsolid' is missing: the end of the facet it stops in
    (the first keyword of the facet's 21 tokens not reached) and the 'endsolid'."""
    last_solid = int(np.flatnonzero(is_solid)[-1])
    body = tokens.count - (tokens.row_first[last_solid] + tokens.row_width[last_solid])
    complete, reached = divmod(int(body), len(_FACET))
    where = f"the file is truncated: it ends on line {tokens.row_line[-1]}"
    if reached == 0:
        return f"{where} after facet {complete} of its last solid, without 'endsolid'"
    missing = next(word for word in _FACET[reached:] if word is not None).decode()
    return f"{where} inside facet {complete + 1} (no '{missing}'), without 'endsolid'"
