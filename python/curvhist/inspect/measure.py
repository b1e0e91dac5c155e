"""The measurement sheet of one part: per region its size, form error, area and point count;
per pair of related regions their angles, orientation zones and distances (ISO 1101 terms).

Form error net of scan noise (issue 11, item 6), per region:

* residuals ``r`` to the least-squares fit; each smoothed by the mean over its
  :data:`SMOOTHING_NEIGHBOURS` nearest region vertices (``s``);
* noise sigma = std(r - s) * sqrt(k / (k - 1)) (what smoothing removes is noise; a bend or
  a taper survives it), reported per region;
* RMS form = sqrt(rms(r)^2 - sigma^2) (noise removed in quadrature);
* peak-to-valley form = the 0.5 % .. 99.5 % quantile range of ``s`` (0.5 % trimmed each side),
  with the range pure smoothed noise would give, 2 z_0.995 sigma / sqrt(k), removed in
  quadrature. Its standard uncertainty: that of the smoothed range, u_s = sqrt(2) sigma /
  sqrt(k) (two extremes of the smoothed residual), carried through the quadrature removal by
  half the difference of its values at range +- u_s: where the floor is a large part of the
  range, the removal magnifies u_s (by range / value to first order), which u_s alone missed;
  never below u_s (under the floor the removal's slope is zero, and the value is only bounded
  there, not known better than the range it comes from).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .fit import Fit, least_squares_fit, signed_distance, uncertainty_terms, with_extra_covariance
from .regions import FAST_TREE, RegionIndex, query_workers

#: Neighbours averaged by the form-error smoothing (noise falls by sqrt(k) ~ 5.7).
SMOOTHING_NEIGHBOURS = 32
#: Points at most where the smoothed residual is evaluated (a stride; the neighbours are taken
#: among all the region's points): the quantiles and the noise sigma of 20,000 values are as
#: good as of a million, and the neighbour queries were most of a 1M-face region's time.
FORM_POINTS = 20000
#: Share trimmed from each end of the smoothed residuals for the peak-to-valley.
PV_TRIM = 0.005
#: Residuals beyond this many robust sigmas are outliers (region borders) and refitted without.
OUTLIER_SIGMAS = 3.0
#: Two directions are parallel (or perpendicular) for the choice of relations within this.
RELATION_ANGLE_DEG = 2.0
#: Expansion factor of the reported uncertainties (ISO 14253-1 uses U = k u).
COVERAGE = 2.0

FORM_KINDS = {
    "plane": ("flatness", "flatness"),
    "cylinder": ("cylindricity", "cylindricity"),
    "sphere": ("sphericity", "profile of a surface"),
    "cone": ("conicity", "profile of a surface"),
    "torus": ("torus_form", "profile of a surface"),
}
AXIS_TYPES = ("cylinder", "cone", "torus")


#: Rings of border vertices left out of a region's fit: segment borders on tangent-continuous
#: blends (a fillet meeting a plane) are uncertain by about a ring, and a second ring keeps the
#: flat run-out of the plane out of the fillet's radius.
BORDER_RINGS = 2


@dataclass
class RegionMeasure:
    """One region's least-squares fit and the quantities measured on it."""

    label: int
    type: str
    fit: Fit
    area: float
    points: np.ndarray = field(repr=False)
    length: float
    width: float
    noise_sigma: float
    form: dict
    #: Border rings left out of the fit (BORDER_RINGS, fewer on a region too narrow for it;
    #: none: it is measured from its border only, and judged on nothing).
    rings: int = BORDER_RINGS

    @property
    def border_only(self) -> bool:
        """No vertex of the region is a ring away from its border."""
        return self.rings == 0

    @property
    def extremes(self) -> np.ndarray:
        """The two points of the region farthest apart along its fitted axis."""
        if not hasattr(self, "_extremes"):
            params = self.fit.params
            h = (self.points - _axis_origin(self.type, params)) @ params["axis"]
            self._extremes = self.points[[int(np.argmin(h)), int(np.argmax(h))]]
        return self._extremes

    @property
    def axis(self):
        return None if self.type not in AXIS_TYPES else self.fit.params["axis"]


def interior_vertices(
    faces: np.ndarray, labels: np.ndarray, label: int, rings: int = BORDER_RINGS
) -> np.ndarray:
    """The region's vertices at least ``rings`` rings from any other region's faces (fewer
    rings when that would leave under 30 % of them, or under 20). One region of one mesh;
    for many, build one :class:`~.regions.RegionIndex` and ask it."""
    return RegionIndex(faces, labels).interior(label, rings)[0]


def border_covariance(fit: Fit, kind: str, points: np.ndarray, inner: np.ndarray) -> np.ndarray:
    """Type-B covariance of where the region ends (ISO 14253-1 counts every contribution):
    the region's parameters refitted on ``inner`` (its vertices one ring further from its
    border, or one ring nearer on a narrow region) differ from the fit by d; d d^T is the
    covariance of a segment border that is uncertain by a ring (a blend's run-out, a bleed of
    the neighbour). Zero when the other set is the same or too small to fit.

    Net of noise: part of d is the scatter of two fits on nested point sets, whose
    covariance is the difference D of their covariances: noise, not where the border lies.
    With H = d^T D^+ d (Hausman's statistic; about chi^2 with p = rank D degrees of freedom
    when the border shifts nothing), the systematic share of d d^T is estimated as
    max(0, 1 - p / H) (the positive-part James-Stein factor); measured at noise 0.15 edge,
    the border term was as large as the fit term on faces whose border is exact."""
    from .fit import refit_with_covariance

    size = len(fit.theta)
    if len(inner) == len(points) or len(inner) <= 3 * size:
        return np.zeros((size, size))
    try:
        theta, cov = refit_with_covariance(fit, inner)
    except (ValueError, np.linalg.LinAlgError):
        return np.zeros((size, size))
    delta = theta - fit.theta
    return _systematic_share(delta, cov - fit.cov) * np.outer(delta, delta)


def _systematic_share(delta: np.ndarray, difference: np.ndarray) -> float:
    """max(0, 1 - p / H), H = delta^T |D|^+ delta over the p directions where the nested
    fits' covariance difference D is resolved (1 when D is zero: nothing to remove)."""
    values, vectors = np.linalg.eigh(0.5 * (difference + difference.T))
    values = np.abs(values)
    kept = values > 1e-9 * max(float(values.max()), 1e-300)
    if not kept.any():
        return 1.0
    projected = vectors[:, kept].T @ delta
    statistic = float(np.sum(projected**2 / values[kept]))
    if statistic <= 0:
        return 0.0
    return max(0.0, 1.0 - int(kept.sum()) / statistic)


def _robust_sigma(values: np.ndarray) -> float:
    return float(1.4826 * np.median(np.abs(values - np.median(values))))


def _outlier_limit(fit: Fit) -> float:
    return OUTLIER_SIGMAS * max(fit.sigma, 1e-12) * 1.5


def fit_region(kind: str, points: np.ndarray, start: dict) -> tuple[Fit, np.ndarray]:
    """Least-squares fit, refitted once without the points beyond OUTLIER_SIGMAS robust
    sigmas; returns the fit and the points it rests on."""
    fit = least_squares_fit(kind, points, start)
    residuals = signed_distance(kind, fit.params, points)
    keep = np.abs(residuals) <= OUTLIER_SIGMAS * max(_robust_sigma(residuals), 1e-12)
    if keep.sum() > 20 and not keep.all():
        points = points[keep]
        fit = least_squares_fit(kind, points, fit.params)
    return fit, points


def _normal_quantile(p: float) -> float:
    """The standard normal quantile (the standard library's: importing scipy.stats for
    ``norm.ppf`` took 2.5-3.5 s here, on every ``curvhist inspect``)."""
    from statistics import NormalDist

    return NormalDist().inv_cdf(p)


def form_error(kind: str, fit: Fit, points: np.ndarray) -> tuple[dict, float]:
    """Form error net of noise (module docstring) and the region's noise sigma."""
    from scipy.spatial import cKDTree

    residuals = signed_distance(kind, fit.params, points)
    k = int(min(SMOOTHING_NEIGHBOURS, max(2, len(points) // 4)))
    # smoothed at up to FORM_POINTS of the points (a stride), over the neighbours among all
    stride = max(1, math.ceil(len(points) / FORM_POINTS))
    centres = points[::stride]
    tree = cKDTree(points, **FAST_TREE)
    _, neighbours = tree.query(centres, k=k, workers=query_workers(len(centres), k))
    smoothed = residuals[neighbours].mean(axis=1)
    sigma = float(np.std(residuals[::stride] - smoothed) * math.sqrt(k / (k - 1)))
    rms = float(np.sqrt(np.mean(residuals**2)))
    low, high = np.quantile(smoothed, [PV_TRIM, 1 - PV_TRIM])
    floor = 2 * _normal_quantile(1 - PV_TRIM) * sigma / math.sqrt(k)

    def net(spread: float) -> float:  # the noise floor removed in quadrature
        return math.sqrt(max(max(spread, 0.0) ** 2 - floor**2, 0.0))

    spread, u_spread = float(high - low), math.sqrt(2) * sigma / math.sqrt(k)
    name, iso = FORM_KINDS[kind]
    form = {
        "kind": name,
        "iso1101": iso,
        "value": net(spread),
        "u": max(u_spread, 0.5 * (net(spread + u_spread) - net(spread - u_spread))),
        "rms": float(math.sqrt(max(rms**2 - sigma**2, 0.0))),
        "rms_raw": rms,
        "peak_to_valley_raw": float(residuals.max() - residuals.min()),
        "method": f"{k}-neighbour mean of the residuals, {PV_TRIM:.1%} trimmed each side, "
        "noise floor removed in quadrature",
    }
    return form, sigma


def _extent(kind: str, fit: Fit, points: np.ndarray) -> tuple[float, float]:
    """(length, width) of the region: its two largest spans in the plane, or its span along
    the axis and its diameter."""
    if kind == "plane":
        centred = points - points.mean(axis=0)
        centred -= np.outer(centred @ fit.params["normal"], fit.params["normal"])
        _, _, vt = np.linalg.svd(centred[:: max(1, len(points) // 5000)], full_matrices=False)
        spans = np.ptp(centred @ vt[:2].T, axis=0)
        return float(spans.max()), float(spans.min())
    if kind == "sphere":
        return 2 * fit.params["radius"], 2 * fit.params["radius"]
    origin = fit.params.get("point", fit.params.get("apex", fit.params.get("center")))
    h = (points - origin) @ fit.params["axis"]
    radial = np.linalg.norm(points - origin - np.outer(h, fit.params["axis"]), axis=1)
    return float(np.ptp(h)), float(2 * radial.max())


#: A curved fit whose radius exceeds this many region extents is measured as a plane: a
#: slightly bent face is a plane with a flatness error on any drawing, not a huge cylinder.
FLAT_RADIUS_RATIO = 10.0


def _nearly_flat(kind: str, params: dict, points: np.ndarray) -> bool:
    """Is the smaller principal curvature radius over FLAT_RADIUS_RATIO region extents?"""
    if len(points) < 3:
        return False
    if kind == "cone":
        axis, apex = np.asarray(params["axis"]), np.asarray(params["apex"])
        centre = points.mean(axis=0) - apex
        rho = float(np.linalg.norm(centre - (centre @ axis) * axis))
        radius = rho / max(math.cos(params["half_angle"]), 1e-12)
    else:
        radius = params.get("radius", params.get("minor_radius"))
    extent = float(np.linalg.norm(np.ptp(points, axis=0)))
    return radius is not None and radius > FLAT_RADIUS_RATIO * extent


def _area_normal(mesh, faces: np.ndarray) -> np.ndarray:
    """Sum of the selected faces' area vectors (right-hand rule: the mesh's outward side)."""
    corners = mesh.vertices[mesh.faces[faces]]
    return np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]).sum(axis=0)


def _plane_start(points: np.ndarray, outward: np.ndarray) -> dict:
    """The least-squares plane through ``points``, its normal on the side of ``outward`` (the
    mesh's mean normal there): the singular vector's sign is arbitrary, and plane-to-plane
    angles read the normals' directions."""
    centre = points.mean(axis=0)
    normal = np.linalg.svd(points - centre, full_matrices=False)[2][2]
    if float(normal @ outward) < 0:
        normal = -normal
    return {"normal": normal, "offset": float(normal @ centre)}


def measure_region(mesh, index: RegionIndex, primitive) -> RegionMeasure | None:
    """A region's measurement, or None when it has no fitted primitive (type other);
    ``index``: the regions of the mesh's labels."""
    kind, label = primitive["type"], int(primitive["label"])
    if kind not in FORM_KINDS or not primitive.get("params"):
        return None
    interior, rings = index.interior(label, BORDER_RINGS)
    points = mesh.vertices[interior]
    own_faces = index.faces_of(label)
    if kind != "plane" and _nearly_flat(kind, primitive["params"], points):
        kind, start = "plane", _plane_start(points, _area_normal(mesh, own_faces))
    else:
        start = primitive["params"]
    try:
        fit, points = fit_region(kind, points, start)
    except (ValueError, np.linalg.LinAlgError):
        return None
    # one ring further in; on a region too narrow for that, one ring less (the border term
    # then compares the fit with the one that keeps the outermost ring it left out)
    other, more = index.interior(label, rings + 1)
    if more <= rings and rings > 0:
        other = index.interior(label, rings - 1)[0]
    inner = mesh.vertices[other]
    inner = inner[np.abs(signed_distance(kind, fit.params, inner)) <= _outlier_limit(fit)]
    fit = with_extra_covariance(fit, border_covariance(fit, kind, points, inner))
    # the form is evaluated a ring further in when enough remains: a neighbour's run-out at
    # the border is not the face's form error (a dent or a bend inside the face stays)
    form_points = inner if len(inner) >= max(50, 0.5 * len(points)) else points
    form, sigma = form_error(kind, fit, form_points)
    length, width = _extent(kind, fit, points)
    area = float(mesh.face_areas()[own_faces].sum())
    return RegionMeasure(label, kind, fit, area, points, length, width, sigma, form, rings)


# ---- single-region features ---------------------------------------------------------------


def _value(function, *regions) -> tuple[float, float, dict]:
    """(value, standard uncertainty, the expanded uncertainty of each term alone: ``fit``
    the least-squares covariance, ``border`` the type-B term of where the region ends)."""
    fits = [r.fit for r in regions]
    value = float(function(*(f.params for f in fits)))
    u, fit_u, border_u = uncertainty_terms(function, *fits)
    return value, u, {"fit": COVERAGE * fit_u, "border": COVERAGE * border_u}


SIZE_FUNCTIONS = {
    "cylinder": {"diameter": lambda p: 2 * p["radius"]},
    "sphere": {"diameter": lambda p: 2 * p["radius"]},
    "cone": {"half_angle": lambda p: np.degrees(p["half_angle"])},
    # a torus is a blend (a fillet): its radius is the minor one; the major radius places the
    # fillet's centre circle, which no drawing dimensions and which follows the segment border
    "torus": {"minor_radius": lambda p: p["minor_radius"]},
}
UNITS = {"half_angle": "deg", "angle": "deg"}


#: A cylinder covering less than this share of the turn is a blend (a fillet or a round):
#: drawings give it a radius (ISO 2768-1 Table 2), not a diameter.
BLEND_TURN_SHARE = 0.5


def turn_share(region: RegionMeasure) -> float:
    """Share of the full turn about the axis that the region's points cover (36 sectors)."""
    params = region.fit.params
    axis = np.asarray(params["axis"], float)
    w = region.points - _axis_origin(region.type, params)
    u = np.linalg.svd(np.eye(3) - np.outer(axis, axis))[0][:, 0]
    angles = np.arctan2(w @ np.cross(axis, u), w @ u)
    sectors = np.floor((angles + np.pi) / (2 * np.pi) * 36).astype(np.int64)
    return np.count_nonzero(np.bincount(np.clip(sectors, 0, 35), minlength=36)) / 36


def _size_functions(region: RegionMeasure) -> dict:
    if region.type == "cylinder" and turn_share(region) < BLEND_TURN_SHARE:
        return {"radius": lambda p: p["radius"]}
    return SIZE_FUNCTIONS.get(region.type, {})


def size_feature(region: RegionMeasure, kind: str) -> dict | None:
    """The size ``kind`` of a region whatever its coverage (a cropped scan of a full cylinder
    keeps the nominal's diameter), or None when its type has no such size."""
    functions = SIZE_FUNCTIONS.get(region.type, {}) | (
        {"radius": lambda p: p["radius"]} if region.type == "cylinder" else {}
    )
    if kind not in functions:
        return None
    value, u, terms = _value(functions[kind], region)
    return _feature(kind, kind, (region,), value, u, region.length, terms)


def region_features(region: RegionMeasure) -> list[dict]:
    """Size and form features of one region."""
    features = []
    for kind, function in _size_functions(region).items():
        value, u, terms = _value(function, region)
        features.append(_feature(kind, kind, (region,), value, u, region.length, terms))
    form = region.form
    features.append(
        _feature(form["kind"], form["iso1101"], (region,), form["value"], form["u"], region.length)
    )
    features[-1]["form"] = {k: form[k] for k in ("rms", "rms_raw", "peak_to_valley_raw", "method")}
    return features


def _feature(kind, iso, regions, value, u, length, terms=None) -> dict:
    return {
        "U_terms": terms or {},
        "kind": kind,
        "iso1101": iso,
        "region_measures": tuple(regions),
        "measured": float(value),
        "u": float(u),
        "U": COVERAGE * float(u),
        "unit": UNITS.get(kind, "mm"),
        "length": float(length),
        "border_only": any(r.border_only for r in regions),
    }


# ---- pair features ------------------------------------------------------------------------


# Every function of parameters below takes one parameter set (vectors of shape (3,)) or a
# batch of draws (shape (n, 3), scalars (n,)) and returns one value per set: the Monte Carlo
# propagation (:func:`.fit.uncertainty`) evaluates all its draws in one call.


def _dot(a, b):
    return np.sum(np.multiply(a, b), axis=-1)


def _angle(a, b):
    """Angle between two vectors, degrees in [0, 180]."""
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), _dot(a, b)))


def _line_angle(a, b):
    """Angle between two lines (sign-free), degrees in [0, 90]."""
    angle = _angle(a, b)
    return np.minimum(angle, 180 - angle)


def _axis_origin(kind: str, params: dict) -> np.ndarray:
    return np.asarray(params.get("point", params.get("apex", params.get("center"))), float)


def _distance_to_line(points, origin, axis) -> np.ndarray:
    """Distances of ``points`` ((k, 3), or (n, k, 3) for a batch) to the line through
    ``origin`` along ``axis`` ((3,) or (n, 3)): (k,) or (n, k)."""
    origin, axis = np.asarray(origin)[..., None, :], np.asarray(axis)[..., None, :]
    w = np.atleast_2d(points) - origin
    return np.linalg.norm(w - _dot(w, axis)[..., None] * axis, axis=-1)


def _foot(point, origin, axis):
    """The foot of ``point`` on the line through ``origin`` along ``axis``."""
    return origin + np.asarray(axis) * _dot(point - origin, axis)[..., None]


def _axis_ends(region: RegionMeasure, params: dict) -> np.ndarray:
    """The two ends of the region's axis segment: the feet on the axis of its two extreme
    points along the fitted axis (chosen once, so that a draw of ``params`` costs nothing)."""
    origin, axis = _axis_origin(region.type, params), np.asarray(params["axis"])
    return _foot(region.extremes, origin[..., None, :], axis[..., None, :])


def pair_kinds(a: RegionMeasure, b: RegionMeasure, adjacent: bool) -> list[str]:
    """Which relations of the pair are reported (decided on the nominal when there is one)."""
    near = RELATION_ANGLE_DEG
    if a.type == "plane" and b.type == "plane":
        angle = _line_angle(a.fit.params["normal"], b.fit.params["normal"])
        if angle < near:
            return ["parallelism", "distance"]
        kinds = ["angle"] if adjacent else []
        return kinds + (["perpendicularity"] if adjacent and abs(angle - 90) < near else [])
    if a.axis is not None and b.axis is not None:
        if _line_angle(a.axis, b.axis) >= near:
            return ["angle"] if adjacent else []
        gap = _distance_to_line(
            _axis_ends(b, b.fit.params), _axis_origin(a.type, a.fit.params), a.axis
        )
        small = 0.05 * min(a.width, b.width)
        return ["coaxiality"] if gap.max() < small else ["distance"]
    if {a.type, b.type} & {"plane"} and (a.axis is not None or b.axis is not None):
        plane, other = (a, b) if a.type == "plane" else (b, a)
        angle = _line_angle(plane.fit.params["normal"], other.axis)
        if angle > 90 - near:
            return ["distance"]
        if not adjacent:
            return []
        return ["angle"] + (["perpendicularity"] if angle < near else [])
    return []


def _pair_function(kind: str, a: RegionMeasure, b: RegionMeasure):
    """``(function of (params_a, params_b), iso name, length)`` of one pair relation; ``a`` is
    the datum."""
    if a.type == "plane" and b.type == "plane":
        return _plane_pair(kind, a, b)
    if a.axis is not None and b.axis is not None:
        return _axis_pair(kind, a, b)
    return _axis_plane(kind, a, b)


def _plane_pair(kind, a, b):
    centre_a, centre_b = a.points.mean(axis=0), b.points.mean(axis=0)
    if kind == "angle":
        return (lambda p, q: _angle(p["normal"], q["normal"])), "angle", min(a.length, b.length)
    if kind == "perpendicularity":
        span = float(np.ptp(b.points @ a.fit.params["normal"]))

        def zone(p, q):
            cos = np.abs(_dot(p["normal"], q["normal"]))
            return span * cos / np.sqrt(np.maximum(1 - cos**2, 1e-12))

        return zone, "perpendicularity", min(a.length, b.length)
    if kind == "parallelism":
        return (
            (lambda p, q: b.length * np.sin(np.radians(_line_angle(p["normal"], q["normal"])))),
            "parallelism",
            b.length,
        )

    def distance(p, q):
        one = np.abs(_dot(p["normal"], centre_b) - p["offset"])
        two = np.abs(_dot(q["normal"], centre_a) - q["offset"])
        return 0.5 * (one + two)

    return distance, "distance (plane to plane)", 0.0


def _axis_pair(kind, a, b):
    if kind == "angle":
        return (lambda p, q: _line_angle(p["axis"], q["axis"])), "angle", min(a.length, b.length)
    centre_b = b.points.mean(axis=0)
    if kind == "coaxiality":

        def coaxial(p, q):
            ends = _axis_ends(b, q)
            return 2 * _distance_to_line(ends, _axis_origin(a.type, p), p["axis"]).max(axis=-1)

        return coaxial, "coaxiality", b.length

    def distance(p, q):
        foot = _foot(centre_b, _axis_origin(b.type, q), q["axis"])
        return _distance_to_line(foot[..., None, :], _axis_origin(a.type, p), p["axis"])[..., 0]

    return distance, "distance (axis to axis)", 0.0


def _axis_plane(kind, a, b):
    swap = a.type != "plane"
    plane, other = (b, a) if swap else (a, b)

    def ordered(function):
        return (lambda p, q: function(q, p)) if swap else function

    if kind == "angle":
        return (
            ordered(lambda p, q: 90 - _line_angle(p["normal"], q["axis"])),
            ("angle (axis to plane)"),
            min(plane.length, other.length),
        )
    if kind == "perpendicularity":
        return (
            ordered(
                lambda p, q: other.length * np.sin(np.radians(_line_angle(p["normal"], q["axis"])))
            ),
            "perpendicularity (axis to plane)",
            min(plane.length, other.length),
        )
    centre = other.points.mean(axis=0)

    def distance(p, q):
        foot = _foot(centre, _axis_origin(other.type, q), q["axis"])
        return np.abs(_dot(p["normal"], foot) - p["offset"])

    return ordered(distance), "distance (axis to plane)", 0.0


def pair_feature(kind: str, a: RegionMeasure, b: RegionMeasure, *, deferred=False) -> dict:
    """One relation of two regions (``a`` the datum), with its uncertainty; ``deferred``:
    without it (``u``, ``U`` NaN, ``deferred`` True) until :func:`settle_uncertainty`."""
    function, iso, length = _pair_function(kind, a, b)
    if deferred:
        value, u, terms = float(function(a.fit.params, b.fit.params)), math.nan, {}
    else:
        value, u, terms = _value(function, a, b)
    if kind == "distance":
        length = value
    feature = _feature(kind, iso, (a, b), value, u, length, terms)
    if deferred:
        feature["deferred"] = True
    return feature


def settle_uncertainty(feature: dict) -> dict:
    """``feature`` with its uncertainty, computed now if :func:`pair_feature` deferred it. A
    nominal's pair relations are O(regions^2) (a subdivided 1M-face nominal: 2,600 of them)
    and an inspection uses the uncertainty of the few matched in the scan only; the others
    are listed as missing, by id."""
    if feature.pop("deferred", False):
        a, b = feature["region_measures"]
        settled = pair_feature(feature["kind"], a, b)
        feature.update({k: settled[k] for k in ("u", "U", "U_terms")})
    return feature


def datum_first(a: RegionMeasure, b: RegionMeasure) -> tuple[RegionMeasure, RegionMeasure]:
    """The pair ordered datum first: the larger region (ties by label)."""
    return (a, b) if (a.area, -a.label) >= (b.area, -b.label) else (b, a)


#: A cone shorter along its axis than this share of its largest diameter is a chamfer (an
#: edge break, ISO 2768-1 Table 2), not a countersink or a taper.
CHAMFER_LENGTH_SHARE = 0.25


def is_blend(region: RegionMeasure) -> bool:
    """A fillet, round or chamfer: a torus, a cylinder covering under BLEND_TURN_SHARE of the
    turn, a cone shorter than CHAMFER_LENGTH_SHARE of its diameter. Drawings give a blend its
    size only; its axis locates nothing."""
    if region.type == "cone":
        return region.length < CHAMFER_LENGTH_SHARE * region.width
    return region.type == "torus" or (
        region.type == "cylinder" and turn_share(region) < BLEND_TURN_SHARE
    )


def related_pairs(regions: dict, neighbours: dict):
    """``(datum, other, kinds)`` for every pair of regions with a relation to report
    (blends take part in none: their axis position follows the segment border, not the
    drawing; nor do regions too narrow to have an interior)."""
    labels = sorted(
        label
        for label, region in regions.items()
        if not is_blend(region) and not region.border_only
    )
    for i, j in _candidate_pairs([regions[label] for label in labels], neighbours):
        la, lb = labels[i], labels[j]
        a, b = datum_first(regions[la], regions[lb])
        adjacent = lb in neighbours.get(la, ()) or la in neighbours.get(lb, ())
        kinds = pair_kinds(a, b, adjacent)
        if kinds:
            yield a, b, kinds


def _candidate_pairs(regions: list, neighbours: dict) -> np.ndarray:
    """(i, j), i < j, in row order, of the pairs of ``regions`` that :func:`pair_kinds` can
    relate: adjacent ones, and the others whose directions (plane normals, axes) are parallel
    (two planes, two axes) or perpendicular (a plane normal and an axis) within a margin over
    RELATION_ANGLE_DEG; every other pair has no relation, and testing all of them one by one
    was O(regions^2) (4.1 s at 468 regions). Spheres have no direction and relate to
    nothing."""
    count = len(regions)
    directions = np.zeros((count, 3))
    plane = np.zeros(count, bool)
    for i, region in enumerate(regions):
        if region.type == "plane":
            directions[i], plane[i] = region.fit.params["normal"], True
        elif region.axis is not None:
            directions[i] = region.axis
    margin = math.radians(RELATION_ANGLE_DEG + 0.5)
    cosine = np.abs(directions @ directions.T)
    same = plane[:, None] == plane[None, :]
    related = np.where(same, cosine >= math.cos(margin), cosine <= math.sin(margin))
    position = {region.label: i for i, region in enumerate(regions)}
    for i, region in enumerate(regions):
        for other in neighbours.get(region.label, ()):
            j = position.get(int(other))
            if j is not None:
                related[i, j] = related[j, i] = True
    has = np.any(directions != 0, axis=1)
    related &= has[:, None] & has[None, :]
    return np.argwhere(np.triu(related, 1))
