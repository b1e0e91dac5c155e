"""Least-squares (Gaussian) fits of the five primitives, as metrology software does them
(ISO 10360-6 tests these fits), with the covariance of their parameters.

Each fit minimises the sum of squared orthogonal distances of the points to the surface. The
parameters live in a local, non-redundant chart around a start (the pipeline's fit): a unit
axis ``a = normalize(a0 + alpha u + beta v)`` with ``u, v`` perpendicular to ``a0``, an axis
point moved only across ``a0``. The covariance is ``s^2 (J^T J)^-1`` with ``s`` the residual
standard deviation (``sqrt(SSR / (n - p))``), so every derived value (a diameter, an angle
between two fits) gets its standard uncertainty by linear propagation (:func:`uncertainty`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Points used by one fit at most (a deterministic stride); the covariance is scaled back to
#: the whole region (standard errors fall as 1/sqrt(points)).
MAX_FIT_POINTS = 6000


def _frame(axis) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A unit axis and two unit vectors perpendicular to it and to each other."""
    a = np.asarray(axis, float)
    a = a / np.linalg.norm(a)
    helper = np.eye(3)[int(np.argmin(np.abs(a)))]
    u = np.cross(a, helper)
    u /= np.linalg.norm(u)
    return a, u, np.cross(a, u)


def _axis(frame, alpha, beta) -> np.ndarray:
    """The unit axis of the chart at (alpha, beta); arrays of them give (n, 3) axes."""
    a0, u, v = frame
    a = a0 + np.multiply.outer(alpha, u) + np.multiply.outer(beta, v)
    return a / np.linalg.norm(a, axis=-1, keepdims=True)


def _scalar(value):
    """A float for one parameter set, the array for a batch of them (n draws)."""
    return float(value) if np.ndim(value) == 0 else np.asarray(value, float)


def _radial(points, point, axis):
    """Height along the axis and distance from it of every point."""
    w = points - point
    h = w @ axis
    rho = np.linalg.norm(w - h[:, None] * axis, axis=1)
    return h, rho


def _axis_derivatives(frame, alpha, beta):
    """(unit axis A, dA/dalpha, dA/dbeta) of the chart at (alpha, beta)."""
    a0, u, v = frame
    a = a0 + alpha * u + beta * v
    length = float(np.linalg.norm(a))
    axis = a / length
    return axis, (u - axis * (axis @ u)) / length, (v - axis * (axis @ v)) / length


def _radial_frame(points, origin, axis):
    """(w = points - origin, height h, distance rho, unit radial direction q) about the axis
    (q = 0 on the axis itself)."""
    w = points - origin
    h = w @ axis
    q = w - h[:, None] * axis
    rho = np.linalg.norm(q, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = np.where(rho[:, None] > 0, q / rho[:, None], 0.0)
    return w, h, rho, unit


def _turned_frame(points, origin, axis):
    """(w = points - origin, height h, radial vector q, distance rho) about the axis."""
    w = points - origin
    h = w @ axis
    q = w - np.outer(h, axis)
    return w, h, q, np.sqrt(np.einsum("ij,ij->i", q, q))


def _over(values, rho):
    """``values / rho`` row by row, 0 where rho is 0 (a point on the axis)."""
    inverse = np.divide(1.0, rho, out=np.zeros_like(rho), where=rho > 0)
    return values * inverse[:, None]


# ---- one chart per type: theta -> params, params -> theta0, signed distance, and the
# Jacobian of the signed distances with respect to theta (analytic: the Levenberg-Marquardt
# iterations then cost one distance and one Jacobian evaluation instead of size + 1 distance
# evaluations; measured 70 iterations per fit on the regions of a 1M-face mesh) -------------


class _Plane:
    size = 3

    def __init__(self, start):
        self.frame = _frame(start["normal"])

    def start(self, params):
        return np.array([0.0, 0.0, float(params["offset"])])

    def params(self, theta):
        theta = np.asarray(theta, float)
        n = _axis(self.frame, theta[..., 0], theta[..., 1])
        return {"normal": n, "offset": _scalar(theta[..., 2]), "point": n * theta[..., 2, None]}

    @staticmethod
    def distance(params, points):
        return points @ params["normal"] - params["offset"]

    def jacobian(self, theta, points):
        _, da, db = _axis_derivatives(self.frame, theta[0], theta[1])
        return np.stack([points @ da, points @ db, -np.ones(len(points))], axis=1)

    def solve(self, points):
        """The exact least-squares plane (closed form, what Levenberg-Marquardt converges to):
        through the centroid, normal to the direction of least spread, in this chart (the
        normal on the start's side). Measured on a subdivided 1M-face nominal: its 300 plane
        fits took 10-40 LM evaluations each."""
        centre = points.mean(axis=0)
        normal = np.linalg.svd(points - centre, full_matrices=False)[2][2]
        a0, u, v = self.frame
        along = float(normal @ a0)
        if along < 0:
            normal, along = -normal, -along
        if along < 1e-9:
            raise ValueError("the plane's normal turned a right angle from its start")
        return np.array([normal @ u / along, normal @ v / along, float(normal @ centre)])


class _Sphere:
    size = 4

    def __init__(self, start):
        pass

    def start(self, params):
        return np.array([*params["center"], params["radius"]], float)

    def params(self, theta):
        theta = np.asarray(theta, float)
        return {"center": theta[..., :3], "radius": _scalar(theta[..., 3])}

    @staticmethod
    def distance(params, points):
        return np.linalg.norm(points - params["center"], axis=1) - params["radius"]

    def jacobian(self, theta, points):
        w = points - theta[:3]
        length = np.linalg.norm(w, axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            unit = np.where(length[:, None] > 0, w / length[:, None], 0.0)
        return np.hstack([-unit, -np.ones((len(points), 1))])

    def evaluate(self, theta, points):
        """(signed distances, their Jacobian) at ``theta`` in one pass (see
        :meth:`_Cylinder.evaluate`)."""
        w = points - theta[:3]
        length = np.sqrt(np.einsum("ij,ij->i", w, w))
        jacobian = np.empty((len(points), 4))
        jacobian[:, :3] = -_over(w, length)
        jacobian[:, 3] = -1.0
        return length - theta[3], jacobian


class _Cylinder:
    size = 5

    def __init__(self, start):
        self.frame = _frame(start["axis"])
        self.origin = np.asarray(start["point"], float)

    def start(self, params):
        return np.array([0.0, 0.0, 0.0, 0.0, float(params["radius"])])

    def params(self, theta):
        theta = np.asarray(theta, float)
        _, u, v = self.frame
        across = np.multiply.outer(theta[..., 2], u) + np.multiply.outer(theta[..., 3], v)
        return {
            "axis": _axis(self.frame, theta[..., 0], theta[..., 1]),
            "point": self.origin + across,
            "radius": _scalar(theta[..., 4]),
        }

    @staticmethod
    def distance(params, points):
        _, rho = _radial(points, params["point"], params["axis"])
        return rho - params["radius"]

    def jacobian(self, theta, points):
        _, u, v = self.frame
        axis, da, db = _axis_derivatives(self.frame, theta[0], theta[1])
        _, h, _, unit = _radial_frame(points, self.origin + theta[2] * u + theta[3] * v, axis)
        columns = [-h * (unit @ da), -h * (unit @ db), -(unit @ u), -(unit @ v)]
        return np.stack(columns + [-np.ones(len(points))], axis=1)

    def evaluate(self, theta, points):
        """(signed distances, their Jacobian) at ``theta`` in one pass (what the
        Levenberg-Marquardt iterations ask for; :meth:`distance` and :meth:`jacobian` give
        the same to rounding)."""
        _, u, v = self.frame
        axis, da, db = _axis_derivatives(self.frame, theta[0], theta[1])
        _, h, q, rho = _turned_frame(points, self.origin + theta[2] * u + theta[3] * v, axis)
        along = _over(q @ np.stack([da, db, u, v], axis=1), rho)  # unit . (da, db, u, v)
        jacobian = np.empty((len(points), 5))
        jacobian[:, :2] = -h[:, None] * along[:, :2]
        jacobian[:, 2:4] = -along[:, 2:]
        jacobian[:, 4] = -1.0
        return rho - theta[4], jacobian


class _Cone:
    size = 6

    def __init__(self, start):
        self.frame = _frame(start["axis"])

    def start(self, params):
        return np.array([*params["apex"], 0.0, 0.0, float(params["half_angle"])])

    def params(self, theta):
        theta = np.asarray(theta, float)
        angle = _scalar(theta[..., 5])
        return {
            "apex": theta[..., :3],
            "axis": _axis(self.frame, theta[..., 3], theta[..., 4]),
            "half_angle": angle,
            "half_angle_deg": _scalar(np.degrees(angle)),
        }

    @staticmethod
    def distance(params, points):
        h, rho = _radial(points, params["apex"], params["axis"])
        angle = params["half_angle"]
        return rho * np.cos(angle) - h * np.sin(angle)

    def jacobian(self, theta, points):
        axis, da, db = _axis_derivatives(self.frame, theta[3], theta[4])
        w, h, rho, unit = _radial_frame(points, theta[:3], axis)
        cos, sin = np.cos(theta[5]), np.sin(theta[5])
        apex = -cos * unit + sin * axis
        turn = [cos * (-h * (unit @ d)) - sin * (w @ d) for d in (da, db)]
        return np.column_stack([apex, *turn, -rho * sin - h * cos])

    def evaluate(self, theta, points):
        """(signed distances, their Jacobian) at ``theta`` in one pass (see
        :meth:`_Cylinder.evaluate`)."""
        axis, da, db = _axis_derivatives(self.frame, theta[3], theta[4])
        w, h, q, rho = _turned_frame(points, theta[:3], axis)
        cos, sin = np.cos(theta[5]), np.sin(theta[5])
        unit = _over(q, rho)
        turns = unit @ np.stack([da, db], axis=1)
        jacobian = np.empty((len(points), 6))
        jacobian[:, :3] = -cos * unit + sin * axis
        jacobian[:, 3:5] = -cos * h[:, None] * turns - sin * (w @ np.stack([da, db], axis=1))
        jacobian[:, 5] = -rho * sin - h * cos
        return rho * cos - h * sin, jacobian


class _Torus:
    size = 7

    def __init__(self, start):
        self.frame = _frame(start["axis"])

    def start(self, params):
        major, minor = float(params["major_radius"]), float(params["minor_radius"])
        return np.array([*params["center"], 0.0, 0.0, major, minor])

    def params(self, theta):
        theta = np.asarray(theta, float)
        return {
            "center": theta[..., :3],
            "axis": _axis(self.frame, theta[..., 3], theta[..., 4]),
            "major_radius": _scalar(theta[..., 5]),
            "minor_radius": _scalar(theta[..., 6]),
        }

    @staticmethod
    def distance(params, points):
        h, rho = _radial(points, params["center"], params["axis"])
        return np.hypot(rho - params["major_radius"], h) - params["minor_radius"]

    def jacobian(self, theta, points):
        axis, da, db = _axis_derivatives(self.frame, theta[3], theta[4])
        w, h, rho, unit = _radial_frame(points, theta[:3], axis)
        tube = np.hypot(rho - theta[5], h)
        with np.errstate(invalid="ignore", divide="ignore"):
            across = np.where(tube > 0, (rho - theta[5]) / tube, 0.0)
            along = np.where(tube > 0, h / tube, 0.0)
        centre = -across[:, None] * unit - along[:, None] * axis
        turn = [across * (-h * (unit @ d)) + along * (w @ d) for d in (da, db)]
        return np.column_stack([centre, *turn, -across, -np.ones(len(points))])

    def evaluate(self, theta, points):
        """(signed distances, their Jacobian) at ``theta`` in one pass (see
        :meth:`_Cylinder.evaluate`)."""
        axis, da, db = _axis_derivatives(self.frame, theta[3], theta[4])
        w, h, q, rho = _turned_frame(points, theta[:3], axis)
        unit = _over(q, rho)
        tube = np.hypot(rho - theta[5], h)
        with np.errstate(invalid="ignore", divide="ignore"):
            across = np.where(tube > 0, (rho - theta[5]) / tube, 0.0)
            along = np.where(tube > 0, h / tube, 0.0)
        turn = np.stack([da, db], axis=1)
        jacobian = np.empty((len(points), 7))
        jacobian[:, :3] = -across[:, None] * unit - along[:, None] * axis
        jacobian[:, 3:5] = (-across * h)[:, None] * (unit @ turn) + along[:, None] * (w @ turn)
        jacobian[:, 5] = -across
        jacobian[:, 6] = -1.0
        return tube - theta[6], jacobian


CHARTS = {
    "plane": _Plane,
    "sphere": _Sphere,
    "cylinder": _Cylinder,
    "cone": _Cone,
    "torus": _Torus,
}


def signed_distance(kind: str, params: dict, points: np.ndarray) -> np.ndarray:
    """Signed orthogonal distance of ``points`` to the primitive (positive away from the axis
    or centre; along the normal for planes)."""
    return CHARTS[kind].distance(params, np.asarray(points, float))


@dataclass
class Fit:
    """A least-squares fit: ``params`` (the README's keys), the chart's ``theta`` and its
    covariance ``cov``, the residual standard deviation ``sigma`` and the point count."""

    kind: str
    params: dict
    theta: np.ndarray
    cov: np.ndarray
    sigma: float
    count: int
    chart: object
    #: The part of ``cov`` that :func:`with_extra_covariance` added (the border term), or None.
    extra: np.ndarray | None = None

    def params_at(self, theta) -> dict:
        return self.chart.params(theta)


def _stride(points: np.ndarray) -> np.ndarray:
    step = max(1, int(np.ceil(len(points) / MAX_FIT_POINTS)))
    return points[::step]


def least_squares_fit(kind: str, points: np.ndarray, start: dict) -> Fit:
    """The Gaussian (least-squares) fit of ``kind`` to ``points`` from the parameters
    ``start``; raises ``ValueError`` with too few points or a singular problem."""
    chart = CHARTS[kind](start)
    points = np.asarray(points, float)
    if len(points) <= chart.size + 1:
        raise ValueError(f"{kind} fit needs more than {chart.size + 1} points")
    sample = _stride(points)
    theta = _solve(chart, sample, chart.start(start))
    residuals = chart.distance(chart.params(theta), points)
    dof = max(len(points) - chart.size, 1)
    sigma = float(np.sqrt(residuals @ residuals / dof))
    cov = _covariance(chart, theta, sample, len(points), sigma)
    return Fit(kind, chart.params(theta), theta, cov, sigma, len(points), chart)


def _covariance(chart, theta, sample, count: int, sigma: float) -> np.ndarray:
    """s^2 (J^T J)^-1 at ``theta``, J on ``sample`` scaled to ``count`` points."""
    jac = chart.jacobian(theta, sample)
    normal = jac.T @ jac * (count / len(sample))
    return sigma**2 * np.linalg.pinv(normal)


def refit_with_covariance(fit: Fit, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(theta, covariance) of the least-squares fit of ``points`` in ``fit``'s chart, started
    from ``fit.theta``, with ``fit``'s residual sigma (the same surface and noise)."""
    points = np.asarray(points, float)
    sample = _stride(points)
    theta = _solve(fit.chart, sample, fit.theta)
    return theta, _covariance(fit.chart, theta, sample, len(points), fit.sigma)


#: Distance evaluations a Levenberg-Marquardt fit may take (MINPACK's default: 100 (p + 1),
#: 600-800). Measured on the 594 regions of a subdivided 1M-face nominal: a well-posed fit
#: converges in 7-15 (median: cylinders 7, planes 14); 98 degenerate ones (tori of radius
#: 9e4 mm, cones a few degrees wide on 20-40 points) ran to the default limit and took 235 of
#: the 288 s of the fits. A fit that does not converge within this is no measurement.
MAX_EVALUATIONS = 100


def _solve(chart, sample: np.ndarray, start: np.ndarray) -> np.ndarray:
    """Levenberg-Marquardt (MINPACK's lmder) from ``start`` on the orthogonal distances of
    ``sample``; raises ``ValueError`` when it does not converge within MAX_EVALUATIONS.

    Called through ``scipy.optimize.leastsq``, not ``least_squares(method="lm")``: both call
    the same lmder with the same arguments (``least_squares``' ``x_scale="jac"`` is lmder's
    ``diag=None``, its gtol 1e-8, factor 100), so the iterates are the same, but
    ``least_squares`` wraps every evaluation in its ``VectorFunction`` bookkeeping and
    evaluates the Jacobian once more at the end (measured: 15 % of the fits' time on the
    1,300 fits of a 1M/1M inspection). Distances and Jacobian come from one pass
    (``chart.evaluate``: the radial frame they share computed once, the Jacobian's columns
    from one product), kept for lmder's Jacobian call at the same point."""
    import warnings

    from scipy.optimize import leastsq

    if isinstance(chart, _Plane):
        return chart.solve(sample)
    last: dict = {}

    def evaluated(theta):  # lmder asks for the Jacobian at the point it has just evaluated
        key = theta.tobytes()
        if last.get("key") != key:
            last.update(key=key, value=chart.evaluate(theta, sample))
        return last["value"]

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # lmder's info 5-8, handled below
        theta, info = leastsq(
            lambda t: evaluated(t)[0],
            np.array(start, float),
            Dfun=lambda t: evaluated(t)[1],
            ftol=1e-12,
            xtol=1e-12,
            gtol=1e-8,
            maxfev=MAX_EVALUATIONS,
            factor=100,
        )
    if info == 5:  # lmder: the evaluation limit was reached
        raise ValueError(f"the fit did not converge in {MAX_EVALUATIONS} evaluations")
    return theta


def with_extra_covariance(fit: Fit, extra: np.ndarray) -> Fit:
    """``fit`` with ``extra`` added to its parameter covariance."""
    from dataclasses import replace

    return replace(fit, cov=fit.cov + extra, extra=extra)


#: Draws of the Monte Carlo propagation (GUM Supplement 1): enough for a standard uncertainty
#: within ~6 % (1/sqrt(2 * 128)), and it stays right where a linearisation does not (an angle
#: or a distance near zero, e.g. parallelism or coaxiality).
PROPAGATION_DRAWS = 128


def uncertainty(function, *fits: Fit) -> float:
    """Standard uncertainty of ``function(params_1, params_2, ...)``: its standard deviation
    over parameters drawn from the fits' Gaussian covariances (independent fits), seeded so
    that the result is reproducible. ``function`` takes the parameters of all draws at once
    (arrays with a leading axis of draws, as the charts give them for a batch of ``theta``)
    and returns one value per draw."""
    return uncertainty_terms(function, *fits)[0]


def _zero_mean_draws(generator, cov: np.ndarray, count: int) -> np.ndarray:
    """``count`` draws of N(0, cov) (zeros, and no random numbers used, for a zero cov)."""
    if not np.any(cov):
        return np.zeros((count, len(cov)))
    # numpy's multivariate_normal(method="eigh") without its checks (they were half of the
    # propagation's time): rounding leaves some covariances (pinv of a near-singular J^T J)
    # with eigenvalues of -1e-20, whose absolute value it takes too
    values, vectors = np.linalg.eigh(cov)
    factor = vectors * np.sqrt(np.abs(values))
    return generator.standard_normal((count, len(cov))) @ factor.T


def uncertainty_terms(function, *fits: Fit) -> tuple[float, float, float]:
    """(total, fit, border) standard uncertainties of ``function`` (see :func:`uncertainty`):
    the fits' covariances whole, their least-squares part alone (``cov - extra``), their
    border part alone (``extra``). One set of draws per part, z_fit and z_border, serves all
    three (theta + z_fit + z_border is a draw of the whole covariance, the parts being
    independent), and ``function`` runs once on the 3 x PROPAGATION_DRAWS parameter sets:
    one call instead of three (three were most of the time of a sheet's pair features)."""
    generator = np.random.default_rng(0)
    count = PROPAGATION_DRAWS
    thetas = []
    for f in fits:
        extra = np.zeros_like(f.cov) if f.extra is None else f.extra
        own = _zero_mean_draws(generator, f.cov - extra, count)
        border = _zero_mean_draws(generator, extra, count)
        thetas.append(f.theta + np.concatenate([own + border, own, border]))
    values = function(*(f.params_at(t) for f, t in zip(fits, thetas)))
    values = np.broadcast_to(values, (3 * count,)).reshape(3, count)
    total, own, border = np.std(values, axis=1, ddof=1)
    return float(total), float(own), float(border)
