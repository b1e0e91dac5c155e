"""The ASCII STL reader's two paths agree: the fast one (bytes methods, one solid) accepts a
file only if the token reader, the one that names errors, accepts it with the same bits.

The fast path is cut into pieces after an 'endfacet'; the tests shrink the piece size so that
every small file is cut many times, at every kind of place.
"""

from __future__ import annotations

import numpy as np
import pytest

from curvhist.errors import MeshError
from curvhist.text_formats import read_ascii_stl, stl

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


def facet_text(corners: np.ndarray, indent: str = "  ") -> str:
    a, b, c = corners
    normal = np.cross(b - a, c - a).tolist()
    corners = corners.tolist()
    lines = [f"facet normal {normal[0]!r} {normal[1]!r} {normal[2]!r}", f"{indent}outer loop"]
    lines += [f"{indent * 2}vertex {x!r} {y!r} {z!r}" for x, y, z in corners]
    lines += [f"{indent}endloop", "endfacet"]
    return "\n".join(lines) + "\n"


def stl_text(facets: int, seed: int = 0, solids: int = 1, indent: str = "  ") -> bytes:
    rng = np.random.default_rng(seed)
    text = ""
    for solid in range(solids):
        body = "".join(facet_text(rng.normal(size=(3, 3)), indent) for _ in range(facets))
        text += f"solid part {solid}\n{body}endsolid part {solid}\n"
    return text.encode()


def token_reader(data: bytes):
    """The token reader's verdict: vertices, or the message it raises."""
    try:
        return stl._read_by_tokens(data).vertices
    except MeshError as error:
        return str(error)


@pytest.fixture
def small_pieces(monkeypatch):
    monkeypatch.setattr(stl, "_CHUNK_BYTES", 64)


@pytest.mark.parametrize(
    "data",
    [
        stl_text(7),
        stl_text(7, indent="\t"),
        stl_text(7).replace(b"\n", b"\r\n"),
        stl_text(7, indent=""),
        stl_text(3, solids=3),
        b"\n\n   " + stl_text(2) + b"\n\n  \n",
    ],
    ids=["plain", "tabs", "crlf", "no-indent", "three-solids", "blank-lines"],
)
def test_both_paths_read_valid_files_alike(data, small_pieces):
    fast = stl._one_solid_vertices(data)
    slow = token_reader(data)
    assert isinstance(slow, np.ndarray)
    assert fast is None or np.array_equal(fast, slow)
    assert np.array_equal(read_ascii_stl(data).vertices, slow)


def test_fast_path_takes_the_common_layout(small_pieces):
    data = stl_text(20)
    fast = stl._one_solid_vertices(data)
    assert fast is not None and fast.shape == (60, 3)
    assert np.array_equal(fast, token_reader(data))


@pytest.mark.parametrize(
    "old, new",
    [
        (b"endfacet\nfacet", b"endfacetfacet"),  # glued at a place the fast path may cut
        (b"endloop\nendfacet", b"endloopendfacet"),
        (b"vertex", b"vertexx"),
        (b"vertex 0", b"vertex 1_0"),  # float() would read it; numpy does not
        (b"outer loop", b"outerloop"),
        (b"facet normal", b"facet  normal  nan"),
        (b"endfacet\n", b"endfacet\nsolid x\n"),
    ],
)
def test_fast_path_refuses_what_the_token_reader_refuses(old, new, small_pieces):
    data = stl_text(5, seed=1).replace(b"vertex -", b"vertex 0-").replace(old, new, 1)
    verdict = token_reader(data)
    fast = stl._one_solid_vertices(data)
    if isinstance(verdict, str):
        assert fast is None
        with pytest.raises(MeshError, match="line"):
            read_ascii_stl(data)
    else:
        assert fast is None or np.array_equal(fast, verdict)


@st.composite
def edits(draw, data: bytes) -> bytes:
    """A valid file with a few bytes replaced, inserted or deleted, or keywords swapped."""
    data = bytearray(data)
    for _ in range(draw(st.integers(1, 3))):
        at = draw(st.integers(0, len(data) - 1))
        kind = draw(st.sampled_from(["replace", "insert", "delete", "word"]))
        if kind == "replace":
            data[at] = draw(st.sampled_from(b" \n\t\r0.-eEfnaxs/_"))
        elif kind == "insert":
            data[at:at] = draw(st.sampled_from([b" ", b"\n", b"0", b"vertex ", b"endfacet", b"x"]))
        elif kind == "delete":
            del data[at : at + draw(st.integers(1, 9))]
        else:
            word = draw(st.sampled_from([b"endfacet", b"vertex", b"endloop", b"solid"]))
            data[at:at] = word
    return bytes(data)


@settings(max_examples=300, deadline=None, database=None, derandomize=True)
@given(edits(stl_text(4, seed=2)), st.sampled_from([48, 64, 200, 1 << 22]))
def test_edited_files_fast_path_never_disagrees(data, piece_bytes):
    previous = stl._CHUNK_BYTES
    stl._CHUNK_BYTES = piece_bytes
    try:
        fast = stl._one_solid_vertices(data)
    finally:
        stl._CHUNK_BYTES = previous
    if fast is not None:
        verdict = token_reader(data)
        assert isinstance(verdict, np.ndarray), verdict
        assert np.array_equal(fast, verdict)
