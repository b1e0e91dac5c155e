"""ASCII STL: 'solid', facets of exactly three vertices, 'endsolid'; a file cut short is
named by its line, facet and the first missing keyword."""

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
