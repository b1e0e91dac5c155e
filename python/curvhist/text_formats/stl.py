"""ASCII STL: 'solid', facets of exactly three vertices, 'endsolid'; a file cut short is
named by its line, facet and the first missing keyword.

Two readers with one verdict. A valid file of one solid, the common case, is read by
:func:`_one_solid_vertices` with bytes methods (``split``, list slices, ``float``: C loops over
Python's own tokens, no per-byte numpy pass); it checks the same grammar, token by token, and
answers None for anything else. Then :func:`_read_by_tokens` reads the file again with
:class:`Tokens`, which knows every token's line: it accepts what the fast path leaves to it
(several solids, 4 KB of white space at either end) or raises naming the line,
facet and keyword. Both convert numbers with Python's correctly rounded dtoa (``float``,
``numpy.fromstring``), so a file both accept gives the same bits. Measured by
``bench/bench_load.py --ascii-stl``.
"""

from __future__ import annotations

import numpy as np

from ..errors import MeshError
from .shared import RawMesh, check_vertices
from .tokens import Tokens

_FACET = (
    [b"facet", b"normal", None, None, None, b"outer", b"loop"]
    + [b"vertex", None, None, None] * 3
    + [
        b"endloop",
        b"endfacet",
    ]
)


_KEYWORDS = [(position, word) for position, word in enumerate(_FACET) if word is not None]
_NUMBERS = [position for position, word in enumerate(_FACET) if word is None]

#: Bytes of text split at a time by the fast reader: bounds its Python token objects (about
#: 60 bytes each) to a few times this, whatever the file's size.
_CHUNK_BYTES = 1 << 22


def read_ascii_stl(data: bytes) -> RawMesh:
    """ASCII STL: 'solid name', facets of exactly three vertices, 'endsolid name' (repeated
    for several solids). A missing 'endsolid' means the file was cut short."""
    vertices = _one_solid_vertices(data)
    if vertices is None:
        return _read_by_tokens(data)
    faces = np.arange(len(vertices), dtype=np.int64).reshape(-1, 3)
    return RawMesh(vertices, faces, is_soup=True)


def _one_solid_vertices(data: bytes) -> np.ndarray | None:
    """The vertices of a valid file holding one solid: the first line with a token starts with
    'solid', the last with 'endsolid', no other line holds 'solid', and the tokens between are
    whole facets with finite vertices. None when any of this fails (or may fail)."""
    body = _one_solid_body(data)
    if body is None:
        return None
    start, end = body
    pieces = []
    while start < end:  # pieces cut just after an 'endfacet'
        cut = data.find(b"endfacet", min(start + _CHUNK_BYTES, end), end)
        cut = end if cut < 0 else cut + len(b"endfacet")
        if cut < end and not data[cut : cut + 1].isspace():
            return None  # 'endfacet' begins a longer token: not a place to cut
        values = _facet_values(data[start:cut])
        if values is None:
            return None
        pieces.append(values[:, 3:])  # the normals are checked, not kept
        start = cut
    vertices = np.concatenate(pieces).reshape(-1, 3) if pieces else np.empty((0, 3))
    return vertices if len(vertices) and np.isfinite(vertices).all() else None


def _one_solid_body(data: bytes) -> tuple[int, int] | None:
    """Byte range of the lines between a first 'solid' line and a last 'endsolid' line, when
    no line between them may start with either (no 'solid' bytes at all)."""
    head, tail = data[:4096], data[-4096:]  # white space at either end is short
    leading, trailing = len(head) - len(head.lstrip()), len(tail) - len(tail.rstrip())
    first_newline = data.find(b"\n", leading)
    last_newline = data.rfind(b"\n", 0, len(data) - trailing)
    if leading == len(head) or first_newline < 0 or last_newline <= first_newline:
        return None
    first = data[leading:first_newline].split()[:1]
    last = data[last_newline + 1 : len(data) - trailing].split()[:1]
    if first != [b"solid"] or last != [b"endsolid"]:
        return None
    if data.find(b"solid", first_newline, last_newline) >= 0:
        return None
    return first_newline + 1, last_newline + 1


def _facet_values(text: bytes) -> np.ndarray | None:
    """The (facets, 12) numbers of a text of whole facets, keywords checked in place; None if
    it is not exactly that. ``bytes.split`` splits at the same six white-space bytes as
    :class:`Tokens`; ``float`` reads a number as ``numpy.fromstring`` does (both round with
    Python's dtoa) except that it also takes '_' between digits, refused beforehand."""
    words = text.split()
    facet_count, rest = divmod(len(words), len(_FACET))
    if rest or b"_" in text:
        return None
    for position, word in _KEYWORDS:
        if words[position :: len(_FACET)].count(word) != facet_count:
            return None
    values = np.empty((facet_count, len(_NUMBERS)))
    try:
        for column, position in enumerate(_NUMBERS):
            values[:, column] = np.fromiter(
                map(float, words[position :: len(_FACET)]), np.float64, facet_count
            )
    except ValueError:  # not a number
        return None
    return values


def _read_by_tokens(data: bytes) -> RawMesh:
    """Every token with its line: the reader that names what is wrong."""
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
