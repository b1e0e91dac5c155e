"""Length units of a report and numbers rounded to what the mesh resolves.

Units: a mesh file rarely says its unit. Supported: a PLY header comment naming it
(``comment units mm``, ``comment unit: inch``, ``comment length_unit = m``; the first such
comment counts). STL, OBJ and OFF have no unit field (OBJ's ``mtllib`` and comments carry
none by convention), so their unit is the ``--units`` option, ``mm`` by default. The report
says where the unit came from.

Rounding: a length is shown to a resolution of :data:`RELATIVE_RESOLUTION` times the part's
bounding-box diagonal (a 100 mm part: 0.001 mm), never below the float noise of the
coordinates; unit-vector components to three decimals, with ``-0`` shown as ``0``.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

DEFAULT_UNIT = "mm"
"""The length unit when neither the file nor ``--units`` says one."""

#: Accepted spellings -> the unit's symbol.
UNIT_NAMES = {
    "mm": "mm",
    "millimeter": "mm",
    "millimeters": "mm",
    "millimetre": "mm",
    "millimetres": "mm",
    "cm": "cm",
    "m": "m",
    "meter": "m",
    "meters": "m",
    "metre": "m",
    "metres": "m",
    "um": "\u00b5m",
    "\u00b5m": "\u00b5m",
    "micron": "\u00b5m",
    "microns": "\u00b5m",
    "in": "in",
    "inch": "in",
    "inches": "in",
}

RELATIVE_RESOLUTION = 1e-5
"""Lengths are rounded to this share of the bounding-box diagonal."""

_PLY_UNIT = re.compile(r"^comment\s+(?:length_?)?units?\b\s*[:=]?\s*(\S+)", re.IGNORECASE)
_HEADER_LIMIT = 65536  # bytes of a PLY header searched for the comment


def unit_symbol(text: str) -> str:
    """The symbol of a unit name (``millimetres`` -> ``mm``); ValueError for an unknown one."""
    symbol = UNIT_NAMES.get(text.strip().lower())
    if symbol is None:
        known = ", ".join(sorted({"mm", "cm", "m", "um", "in"}))
        raise ValueError(f"unknown length unit {text!r} (known: {known})")
    return symbol


def declared_unit(path) -> str | None:
    """The unit a PLY file's header comment declares, or None (any other format: None)."""
    if path is None or Path(str(path)).suffix.lower() != ".ply":
        return None
    try:
        with open(path, "rb") as stream:
            head = stream.read(_HEADER_LIMIT)
    except OSError:
        return None
    for raw in head.split(b"\n"):
        line = raw.decode("latin-1").strip()
        if line == "end_header":
            break
        match = _PLY_UNIT.match(line)
        if match and match.group(1).lower() in UNIT_NAMES:
            return UNIT_NAMES[match.group(1).lower()]
    return None


def resolve_units(source, requested: str | None = None) -> dict:
    """The report's ``units`` section: ``length`` (symbol), ``source`` (``file``, ``option``
    or ``default``) and ``note`` (one sentence for the page). The file's declaration wins
    over ``requested`` (then the note says both)."""
    from_file = declared_unit(source)
    asked = unit_symbol(requested) if requested else None
    if from_file is not None:
        note = f"lengths in {from_file}, as the PLY header comment says"
        if asked is not None and asked != from_file:
            note += f" (--units {asked} ignored)"
        return {"length": from_file, "source": "file", "note": note}
    if asked is not None:
        return {"length": asked, "source": "option", "note": f"lengths in {asked} (--units)"}
    return {
        "length": DEFAULT_UNIT,
        "source": "default",
        "note": f"lengths in {DEFAULT_UNIT}: the file does not say its unit (assumed; "
        "set another with --units)",
    }


class Rounding:
    """Rounds lengths to what a part of diagonal ``size`` resolves."""

    def __init__(self, size: float):
        size = float(size) if size and math.isfinite(size) and size > 0 else 1.0
        self.step = size * RELATIVE_RESOLUTION
        self.decimals = max(0, -math.floor(math.log10(self.step)))
        self.step_shown = 10.0**-self.decimals  # the last decimal shown

    def length(self, value) -> float | None:
        """A length (or coordinate) rounded to the part's resolution; None stays None."""
        if value is None or not math.isfinite(float(value)):
            return None
        rounded = round(float(value), self.decimals)
        return 0.0 if rounded == 0 else rounded

    def text(self, value) -> str:
        """A length as text with the decimals the part resolves (no ``1e-11``)."""
        rounded = self.length(value)
        if rounded is None:
            return "\u2013"
        return f"{rounded:,.{self.decimals}f}"

    def point(self, values) -> str:
        return "(" + ", ".join(self.text(v) for v in values) + ")"


def unit_vector_text(values) -> str:
    """A unit vector's components to three decimals, ``-0.000`` shown as ``0``."""
    parts = []
    for value in values:
        rounded = round(float(value), 3)
        parts.append("0" if rounded == 0 else f"{rounded:.3f}".rstrip("0").rstrip("."))
    return "(" + ", ".join(parts) + ")"
