"""JSON-safe conversion (curvhist.jsonsafe): the one conversion behind every JSON file."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np

from curvhist.jsonsafe import field_of, json_safe


@dataclass
class Point:
    x: float
    tags: tuple


class WithToDict:
    def to_dict(self):
        return {"kind": "custom", "value": np.float32(0.5)}


def test_numpy_nan_tuples_and_objects_become_strict_json():
    value = {
        1: np.int64(3),
        "array": np.array([1.0, np.nan, np.inf]),
        "flag": np.bool_(True),
        "point": Point(np.float64(2.0), (1, 2)),
        "custom": WithToDict(),
        "nan": math.nan,
    }
    plain = json_safe(value)
    assert plain == {
        "1": 3,
        "array": [1.0, None, None],
        "flag": True,
        "point": {"x": 2.0, "tags": [1, 2]},
        "custom": {"kind": "custom", "value": 0.5},
        "nan": None,
    }
    json.dumps(plain, allow_nan=False)  # raises if anything non-JSON were left
    assert type(plain["1"]) is int and type(plain["flag"]) is bool


def test_field_of_reads_objects_and_dicts_alike():
    assert field_of({"b": 2}, "a", "b") == 2
    assert field_of(Point(1.0, ()), "y", "x") == 1.0
    assert field_of({}, "a", default="none") == "none"
