"""One JSON-safe conversion for every file curvhist writes (report.json, primitives.json,
segments.json, evaluation scores): strict JSON, no NaN, no numpy types."""

from __future__ import annotations

import dataclasses
import math

import numpy as np


def json_safe(value):
    """JSON-ready copy of ``value``.

    numpy arrays become lists and numpy scalars Python numbers; tuples become lists; NaN and
    infinities become ``None`` (strict JSON has no NaN); dict keys become strings. Objects with
    a ``to_dict`` method, dataclasses and other objects (their public attributes) become dicts;
    anything else its ``str``.
    """
    kind = type(value)  # the common exact types first: reports hold tens of thousands
    if kind is float:
        return value if math.isfinite(value) else None
    if kind is dict:
        return {str(k): json_safe(v) for k, v in value.items()}
    if kind is list:
        return [json_safe(v) for v in value]
    if kind is int or kind is str or kind is bool or value is None:
        return value
    if isinstance(value, (bool, str)):
        return value
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return value if math.isfinite(value) else None
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.ndarray):
        return json_safe(value.tolist())
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if hasattr(value, "to_dict") or hasattr(value, "__dict__"):  # dataclasses included
        return json_safe(public_fields(value))
    return str(value)


def public_fields(value) -> dict:
    """The fields of a dict, of an object with ``to_dict``, of a dataclass, or an object's
    public attributes, as a dict (values unconverted)."""
    if isinstance(value, dict):
        return value
    if hasattr(value, "to_dict"):
        return value.to_dict()
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: getattr(value, f.name) for f in dataclasses.fields(value)}
    return {k: v for k, v in vars(value).items() if not k.startswith("_")}


def field_of(obj, *names, default=None):
    """The first of ``names`` present on an object or in a dict, else ``default``."""
    for name in names:
        if isinstance(obj, dict):
            if name in obj:
                return obj[name]
        elif hasattr(obj, name):
            return getattr(obj, name)
    return default
