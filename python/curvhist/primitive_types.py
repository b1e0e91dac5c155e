"""The primitive types, defined once, in the one order every file uses.

The order is that of the synthetic benchmark's README (``../shared/data/synthetic/README.md``
beside the repository): the per-face ``type`` codes of ``segments.ply``, the confusion-matrix
rows of :mod:`curvhist.evaluate` and the report's type colours follow it. To add a type, append it
before ``other`` here and give it a colour in :data:`curvhist.report.style.TYPE_COLOURS`
(``docs/architecture.md``, "Adding a primitive type").
"""

from __future__ import annotations

#: Primitive type names; the index of a type is its code in ``segments.ply`` (-1 = none).
PRIMITIVE_TYPES = ("plane", "cylinder", "cone", "sphere", "torus", "other")

#: Real labelled meshes: PLY face property ``primitive`` codes (shared data MANIFEST.md,
#: "Conventions"); the same order.
PRIMITIVE_CODES = dict(enumerate(PRIMITIVE_TYPES[:-1]))


def type_or_other(kind) -> str:
    """``kind`` lower-cased when it is a known type, else ``"other"``."""
    kind = str(kind).lower()
    return kind if kind in PRIMITIVE_TYPES else "other"
