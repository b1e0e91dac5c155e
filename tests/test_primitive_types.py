"""The primitive types (curvhist.primitive_types): one list, the same types as the Rust core's."""

from __future__ import annotations

from curvhist import _core
from curvhist.primitive_types import PRIMITIVE_CODES, PRIMITIVE_TYPES, type_or_other
from curvhist.report.style import TYPE_COLOURS


def test_python_and_rust_name_the_same_types():
    assert set(PRIMITIVE_TYPES) == set(_core.primitive_types())
    assert PRIMITIVE_TYPES[-1] == "other" and set(TYPE_COLOURS) == {*PRIMITIVE_TYPES, None}


def test_codes_and_unknown_types():
    assert [PRIMITIVE_CODES[k] for k in range(5)] == list(PRIMITIVE_TYPES[:5])
    assert type_or_other("Cylinder") == "cylinder" and type_or_other("bspline") == "other"
