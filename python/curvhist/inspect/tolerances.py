"""Tolerances and decisions.

Defaults are the general tolerances of ISO 2768: part 1 (linear and angular sizes, classes f,
m, c, v; default m) and part 2 (geometrical tolerances, classes H, K, L; default K). A TOML file
(``--tolerances``) overrides them per feature id or per kind::

    [general]
    linear = "f"          # ISO 2768-1 class for sizes and angles
    geometric = "H"       # ISO 2768-2 class for form and orientation
    surface_band = 0.3    # +- mm band of the per-vertex deviation map

    [datums]              # 3-2-1 datum alignment (default: chosen automatically)
    A = "N3"              # nominal region labels (a plane or a cylinder axis)
    B = "N5"
    C = "N7"

    [kinds]
    flatness = 0.05       # every flatness feature: zone 0.05 mm

    [features."diameter:N3"]
    tolerance = 0.02      # +- 0.02 mm on that diameter

Decisions follow ISO 14253-1 with the expanded uncertainty U (k = 2): conformance is proven
when the value widened by U lies inside the tolerance, non-conformance when the value narrowed
by U lies outside, otherwise the decision is undecided.
"""

from __future__ import annotations

import bisect
import math
from pathlib import Path

from ..errors import MeshError

# ---- ISO 2768-1: linear sizes (Table 1), upper bounds of the nominal ranges in mm ---------

LINEAR_BOUNDS = (3.0, 6.0, 30.0, 120.0, 400.0, 1000.0, 2000.0, 4000.0)
#: Permissible deviations +- mm per class; the 0.5-3 mm range of class v has none (None).
LINEAR_DEVIATIONS = {
    "f": (0.05, 0.05, 0.1, 0.15, 0.2, 0.3, 0.5, None),
    "m": (0.1, 0.1, 0.2, 0.3, 0.5, 0.8, 1.2, 2.0),
    "c": (0.2, 0.3, 0.5, 0.8, 1.2, 2.0, 3.0, 4.0),
    "v": (None, 0.5, 1.0, 1.5, 2.5, 4.0, 6.0, 8.0),
}

# ---- ISO 2768-1: external radii and chamfer heights (Table 2, "broken edges") -------------

RADIUS_BOUNDS = (3.0, 6.0, math.inf)
#: Permissible deviations +- mm, from 0.5 mm (classes f and m share a row, c and v too).
RADIUS_DEVIATIONS = {
    "f": (0.2, 0.5, 1.0),
    "m": (0.2, 0.5, 1.0),
    "c": (0.4, 1.0, 2.0),
    "v": (0.4, 1.0, 2.0),
}

# ---- ISO 2768-1: angular sizes (Table 3), by the length of the shorter leg in mm -----------

ANGULAR_BOUNDS = (10.0, 50.0, 120.0, 400.0, math.inf)
#: Permissible deviations +- in degrees (1 deg, 0 deg 30', 0 deg 20', 0 deg 10', 0 deg 5' ...).
ANGULAR_DEVIATIONS = {
    "f": (1.0, 0.5, 20 / 60, 10 / 60, 5 / 60),
    "m": (1.0, 0.5, 20 / 60, 10 / 60, 5 / 60),
    "c": (1.5, 1.0, 0.5, 15 / 60, 10 / 60),
    "v": (3.0, 2.0, 1.0, 0.5, 20 / 60),
}

# ---- ISO 2768-2: straightness and flatness (Table 1), perpendicularity (Table 2), ------------
# ---- symmetry (Table 3), circular run-out (Table 4); zone widths in mm ----------------------

FLATNESS_BOUNDS = (10.0, 30.0, 100.0, 300.0, 1000.0, 3000.0)
FLATNESS = {
    "H": (0.02, 0.05, 0.1, 0.2, 0.3, 0.4),
    "K": (0.05, 0.1, 0.2, 0.4, 0.6, 0.8),
    "L": (0.1, 0.2, 0.4, 0.8, 1.2, 1.6),
}
PERPENDICULARITY_BOUNDS = (100.0, 300.0, 1000.0, 3000.0)
PERPENDICULARITY = {
    "H": (0.2, 0.3, 0.4, 0.5),
    "K": (0.4, 0.6, 0.8, 1.0),
    "L": (0.6, 1.0, 1.5, 2.0),
}
SYMMETRY = {
    "H": (0.5, 0.5, 0.5, 0.5),
    "K": (0.6, 0.6, 0.8, 1.0),
    "L": (0.6, 1.0, 1.5, 2.0),
}
RUN_OUT = {"H": 0.1, "K": 0.2, "L": 0.5}

DEFAULT_LINEAR_CLASS = "m"
DEFAULT_GEOMETRIC_CLASS = "K"


def _lookup(bounds, values, length: float, what: str):
    if not (length >= 0 and math.isfinite(length)):
        raise ValueError(f"{what}: length must be finite and >= 0, got {length}")
    index = bisect.bisect_left(bounds, length)
    if index >= len(values):
        raise ValueError(f"{what}: no tolerance above {bounds[-1]} mm")
    value = values[index]
    if value is None:
        raise ValueError(f"{what}: no tolerance for {length} mm in this class")
    return value


def linear_tolerance(size: float, grade: str = DEFAULT_LINEAR_CLASS) -> float:
    """ISO 2768-1 permissible deviation (+- mm) of a linear size ``size`` (mm). Sizes under
    0.5 mm take the 0.5-3 mm row (the standard says to state them explicitly)."""
    return _lookup(LINEAR_BOUNDS, LINEAR_DEVIATIONS[grade], abs(size), "ISO 2768-1 linear")


def blend_radius_tolerance(radius: float, grade: str = DEFAULT_LINEAR_CLASS) -> float:
    """ISO 2768-1 Table 2 permissible deviation (+- mm) of an external radius (a fillet or
    round: a torus's minor radius, a partial cylinder's radius) of ``radius`` mm."""
    return _lookup(RADIUS_BOUNDS, RADIUS_DEVIATIONS[grade], abs(radius), "ISO 2768-1 radius")


def angular_tolerance(shorter_leg: float, grade: str = DEFAULT_LINEAR_CLASS) -> float:
    """ISO 2768-1 permissible deviation (+- degrees) of an angle whose shorter leg is
    ``shorter_leg`` mm long."""
    return _lookup(ANGULAR_BOUNDS, ANGULAR_DEVIATIONS[grade], shorter_leg, "ISO 2768-1 angular")


def flatness_tolerance(length: float, grade: str = DEFAULT_GEOMETRIC_CLASS) -> float:
    """ISO 2768-2 straightness/flatness zone (mm) for a feature ``length`` mm long."""
    return _lookup(FLATNESS_BOUNDS, FLATNESS[grade], length, "ISO 2768-2 flatness")


def perpendicularity_tolerance(shorter: float, grade: str = DEFAULT_GEOMETRIC_CLASS) -> float:
    """ISO 2768-2 perpendicularity zone (mm), by the shorter of the two features (mm)."""
    return _lookup(
        PERPENDICULARITY_BOUNDS, PERPENDICULARITY[grade], shorter, "ISO 2768-2 perpendicularity"
    )


def symmetry_tolerance(length: float, grade: str = DEFAULT_GEOMETRIC_CLASS) -> float:
    """ISO 2768-2 symmetry zone (mm) by the length of the feature (mm)."""
    return _lookup(PERPENDICULARITY_BOUNDS, SYMMETRY[grade], length, "ISO 2768-2 symmetry")


def run_out_tolerance(grade: str = DEFAULT_GEOMETRIC_CLASS) -> float:
    """ISO 2768-2 circular run-out zone (mm)."""
    return RUN_OUT[grade]


# ---- the rule per feature kind -----------------------------------------------------------


#: How each kind is toleranced: "size" (+- around the nominal) or "zone" (value <= zone).
SIDES = {
    "diameter": "size",
    "radius": "size",
    "major_radius": "size",
    "minor_radius": "size",
    "half_angle": "size",
    "angle": "size",
    "distance": "size",
    "flatness": "zone",
    "cylindricity": "zone",
    "sphericity": "zone",
    "conicity": "zone",
    "torus_form": "zone",
    "perpendicularity": "zone",
    "parallelism": "zone",
    "coaxiality": "zone",
}


class Tolerances:
    """The tolerance of every feature: the TOML overrides, else the ISO 2768 defaults."""

    def __init__(self, document: dict | None = None):
        document = document or {}
        general = document.get("general", {})
        self.linear_class = general.get("linear", DEFAULT_LINEAR_CLASS)
        self.geometric_class = general.get("geometric", DEFAULT_GEOMETRIC_CLASS)
        if self.linear_class not in LINEAR_DEVIATIONS:
            raise MeshError(f"tolerances: linear class must be f, m, c or v: {self.linear_class}")
        if self.geometric_class not in FLATNESS:
            raise MeshError(
                f"tolerances: geometric class must be H, K or L: {self.geometric_class}"
            )
        self.surface_band = general.get("surface_band")
        self.datums = _datums(document.get("datums", {}))
        self.kinds = {k: _number(v, f"kinds.{k}") for k, v in document.get("kinds", {}).items()}
        self.features = {
            k: _number(v.get("tolerance") if isinstance(v, dict) else v, f"features.{k}")
            for k, v in document.get("features", {}).items()
        }

    def describe(self) -> dict:
        return {
            "linear": f"ISO 2768-1 class {self.linear_class}",
            "geometric": f"ISO 2768-2 class {self.geometric_class}",
            "overrides": {"kinds": self.kinds, "features": self.features},
            "datums": [f"N{k}" for k in self.datums],
            "decision": "ISO 14253-1, expanded uncertainty k = 2",
        }

    def tolerance(self, feature_id: str, kind: str, nominal, length: float) -> tuple[float, str]:
        """``(tolerance, source)`` of one feature: +- for sizes, the zone width for form and
        orientation. ``length``: the feature's extent (mm) the ISO tables are indexed by."""
        if feature_id in self.features:
            return self.features[feature_id], "tolerance file (feature)"
        if kind in self.kinds:
            return self.kinds[kind], "tolerance file (kind)"
        return self._default(kind, nominal, length)

    def _default(self, kind, nominal, length):
        linear, geometric = self.linear_class, self.geometric_class
        if kind in ("radius", "minor_radius"):
            return blend_radius_tolerance(nominal, linear), f"ISO 2768-1 {linear} radius"
        if kind in ("diameter", "major_radius", "distance"):
            return linear_tolerance(nominal, linear), f"ISO 2768-1 {linear} linear"
        if kind in ("angle", "half_angle"):
            return angular_tolerance(length, linear), f"ISO 2768-1 {linear} angular"
        if kind == "flatness":
            return flatness_tolerance(length, geometric), f"ISO 2768-2 {geometric} flatness"
        if kind in ("perpendicularity", "parallelism"):
            # Parallelism: ISO 2768-2 takes the size or flatness tolerance, whichever is the
            # larger; perpendicularity has its own table.
            if kind == "parallelism":
                return flatness_tolerance(length, geometric), f"ISO 2768-2 {geometric} flatness"
            return perpendicularity_tolerance(length, geometric), (
                f"ISO 2768-2 {geometric} perpendicularity"
            )
        if kind == "coaxiality":
            return run_out_tolerance(geometric), f"ISO 2768-2 {geometric} circular run-out"
        # Cylindricity, sphericity and other form: ISO 2768-2 bounds circularity by the
        # circular run-out and straightness by the flatness table; the smaller of the two.
        zone = min(run_out_tolerance(geometric), flatness_tolerance(length, geometric))
        return zone, f"ISO 2768-2 {geometric} run-out / straightness"


def _datums(table: dict) -> list[int]:
    """``[datums] A = "N3", B = "N5", C = "N7"``: nominal region labels in order A, B, C."""
    if not isinstance(table, dict) or set(table) - set("ABC"):
        raise MeshError("tolerances: [datums] takes A, B and C only")
    labels = []
    for name in sorted(table):
        text = str(table[name])
        digits = text[1:] if text[:1] in ("N", "n") else text
        if not digits.isdigit():
            raise MeshError(f'tolerances: datums.{name} must name a nominal region ("N3")')
        labels.append(int(digits))
    return labels


def _number(value, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
        raise MeshError(f"tolerances: {where} must be a positive number, got {value!r}")
    return float(value)


def read_tolerances(path: str | None) -> Tolerances:
    """The tolerances of a TOML file (``None``: the ISO 2768 defaults)."""
    import tomllib

    if path is None:
        return Tolerances()
    try:
        document = tomllib.loads(Path(path).read_text())
    except FileNotFoundError:
        raise MeshError(f"tolerance file not found: {path}") from None
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as error:
        raise MeshError(f"cannot read tolerance file {path}: {error}") from None
    return Tolerances(document)


def decide(kind: str, deviation: float, expanded: float, tolerance: float) -> str:
    """ISO 14253-1 decision: ``pass``, ``fail`` or ``undecided``. ``deviation``: measured -
    nominal for sizes, the measured zone for form and orientation; ``expanded``: U (k = 2).

    A measurement whose U exceeds the tolerance is not capable of a decision (it can never
    prove conformity; measurement-capability rules such as ISO 22514-7 ask U well under T):
    it stays ``undecided`` instead of failing. Measured (issue 11): the four false failures
    left on unchanged parts were all such fits on regions one ring deep (39 to 578 points: a
    3 mm fillet fitted as 16.6 +- 11.4 mm, a chamfer cone degenerated to 89.8 +- 1.4 deg
    against 45, a fillet radius 0.53 +- 0.25 mm off, a torus form 0.14 +- 0.06 mm), whose
    linearised U understates what a one-ring border does to them."""
    value = abs(deviation) if SIDES[kind] == "size" else deviation
    if value + expanded <= tolerance:
        return "pass"
    if value - expanded > tolerance and expanded <= tolerance:
        return "fail"
    return "undecided"
