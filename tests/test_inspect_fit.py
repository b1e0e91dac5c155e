"""ISO 10360-6-style checks of the inspection's least-squares fits: reference point sets whose
least-squares answer is known exactly, fitted from a perturbed start.

Each set is pairs of points offset by +e and -e along the surface normal at the same foot
point: the residual vector is then orthogonal to every column of the Jacobian (the gradient of
the orthogonal distance with respect to the parameters is the same at both points of a pair),
so the generating parameters are the least-squares solution, whatever the offsets e.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from curvhist.inspect.fit import least_squares_fit, signed_distance, uncertainty
from support import random_rotation, rng

SIZE = 40.0  # mm, the extent of every reference set


def _paired(points: np.ndarray, normals: np.ndarray, seed: int) -> np.ndarray:
    """Each point twice, at +e and -e along its normal (|e| up to 0.5 % of SIZE)."""
    e = rng(seed).uniform(0.0, 0.005 * SIZE, len(points))[:, None]
    return np.concatenate([points + e * normals, points - e * normals])


def _place(points, normals, seed):
    rotation = random_rotation(seed)
    shift = rng(seed + 1).uniform(-100, 100, 3)
    return points @ rotation.T + shift, normals @ rotation.T, rotation, shift


def plane_set(seed):
    u, v = rng(seed).uniform(-SIZE / 2, SIZE / 2, (2, 300))
    points, normals, rotation, shift = _place(
        np.stack([u, v, np.zeros_like(u)], 1), np.tile([0.0, 0, 1], (300, 1)), seed
    )
    normal = rotation[:, 2]
    return _paired(points, normals, seed), {"normal": normal, "offset": float(normal @ shift)}


def sphere_set(seed):
    radius = 12.5
    theta = rng(seed).uniform(0.2, 1.4, 300)  # a cap, not the whole sphere
    phi = rng(seed + 2).uniform(0, 2 * math.pi, 300)
    n = np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], 1)
    points, normals, _, shift = _place(radius * n, n, seed)
    return _paired(points, normals, seed), {"center": shift, "radius": radius}


def _axial(radial_point, seed):
    """Points and normals of a surface of revolution about z from (rho(t), h(t), normal)."""
    t = rng(seed).uniform(0, 1, 300)
    phi = rng(seed + 2).uniform(0, 1.5 * math.pi, 300)  # 270 degrees of the surface
    rho, h, n_rho, n_h = radial_point(t)
    c, s = np.cos(phi), np.sin(phi)
    points = np.stack([rho * c, rho * s, h], 1)
    normals = np.stack([n_rho * c, n_rho * s, n_h], 1)
    return _place(points, normals, seed)


def cylinder_set(seed):
    radius = 8.0
    points, normals, rotation, shift = _axial(
        lambda t: (np.full_like(t, radius), SIZE * t, np.ones_like(t), np.zeros_like(t)), seed
    )
    return _paired(points, normals, seed), {
        "axis": rotation[:, 2],
        "point": shift,
        "radius": radius,
    }


def cone_set(seed):
    angle = math.radians(25.0)
    points, normals, rotation, shift = _axial(
        lambda t: (
            (5 + SIZE * t) * math.tan(angle),
            5 + SIZE * t,
            np.full_like(t, math.cos(angle)),
            np.full_like(t, -math.sin(angle)),
        ),
        seed,
    )
    truth = {"apex": shift, "axis": rotation[:, 2], "half_angle": angle}
    return _paired(points, normals, seed), truth


def torus_set(seed):
    major, minor = 15.0, 4.0
    points, normals, rotation, shift = _axial(
        lambda t: (
            major + minor * np.cos(2 * math.pi * t),
            minor * np.sin(2 * math.pi * t),
            np.cos(2 * math.pi * t),
            np.sin(2 * math.pi * t),
        ),
        seed,
    )
    truth = {"center": shift, "axis": rotation[:, 2], "major_radius": major, "minor_radius": minor}
    return _paired(points, normals, seed), truth


def _perturbed(truth: dict, seed: int) -> dict:
    """A start 1 % off in sizes, ~2 degrees off in directions, 0.2 mm off in positions."""
    generator = rng(seed + 7)
    start = {}
    for key, value in truth.items():
        value = np.asarray(value, float)
        if key in ("normal", "axis"):
            moved = value + generator.normal(0, 0.03, 3)
            start[key] = moved / np.linalg.norm(moved)
        elif value.ndim:
            start[key] = value + generator.normal(0, 0.2, 3)
        else:
            start[key] = float(value) * 1.01
    if "normal" in start:
        start["offset"] = float(truth["offset"]) + 0.2
    return start


def _parameter_error(kind, fit, truth) -> float:
    """Largest error: sizes and positions in mm, directions as sin of the angle x SIZE."""
    p = fit.params
    errors = []
    for key, value in truth.items():
        value = np.asarray(value, float)
        if key in ("normal", "axis"):
            errors.append(SIZE * np.linalg.norm(np.cross(p[key], value)))
        elif key == "point":  # any point on the axis: distance to the true axis
            w = p["point"] - value
            errors.append(np.linalg.norm(w - (w @ truth["axis"]) * truth["axis"]))
        elif key == "half_angle":
            errors.append(SIZE * abs(p[key] - float(value)))
        else:
            errors.append(float(np.max(np.abs(np.asarray(p[key]) - value))))
    return max(errors)


SETS = {
    "plane": plane_set,
    "sphere": sphere_set,
    "cylinder": cylinder_set,
    "cone": cone_set,
    "torus": torus_set,
}


@pytest.mark.parametrize("kind", sorted(SETS))
@pytest.mark.parametrize("seed", [1, 2])
def test_least_squares_fit_finds_the_reference_answer(kind, seed):
    points, truth = SETS[kind](seed)
    fit = least_squares_fit(kind, points, _perturbed(truth, seed))
    assert _parameter_error(kind, fit, truth) < 1e-7
    # The residuals are the generating offsets: the fit's sigma is their RMS.
    offsets = signed_distance(kind, {**truth}, points) if kind != "plane" else None
    if offsets is not None:
        assert fit.sigma == pytest.approx(
            np.sqrt(offsets @ offsets / (len(points) - len(fit.theta))), rel=1e-6
        )


def test_uncertainty_of_a_diameter_shrinks_as_one_over_root_n():
    generator = rng(3)
    spread = []
    for count in (400, 1600):
        phi = generator.uniform(0, 2 * math.pi, count)
        z = generator.uniform(0, 20, count)
        points = np.stack([5 * np.cos(phi), 5 * np.sin(phi), z], 1)
        points[:, :2] *= (1 + generator.normal(0, 0.01, count) / 5)[:, None]
        fit = least_squares_fit(
            "cylinder", points, {"axis": [0, 0, 1], "point": [0, 0, 0], "radius": 5.2}
        )
        spread.append(uncertainty(lambda p: 2 * p["radius"], fit))
    # sigma 0.01 mm on a radius: u(diameter) ~ 2 * 0.01 * sqrt(2 / n) (the radius is one of
    # five parameters; 2/n for a full circle of points).
    assert spread[0] == pytest.approx(2 * 0.01 * math.sqrt(1 / 400), rel=0.5)
    assert spread[0] / spread[1] == pytest.approx(2.0, rel=0.25)


def test_a_plane_refit_keeps_the_outward_side():
    """A curved fit re-measured as a plane starts from the least-squares plane, whose singular
    vector has an arbitrary sign: the start takes the mesh's outward side, so plane-to-plane
    angles do not read 180 deg minus the true angle (a chamfer once came out at 125 deg)."""
    from curvhist.inspect.measure import _plane_start

    rng = np.random.default_rng(3)
    points = np.c_[rng.uniform(-5, 5, (200, 2)), 1e-3 * rng.standard_normal(200)] + [0, 0, 2]
    for outward in ([0.1, 0.0, 1.0], [0.0, 0.2, -1.0]):
        start = _plane_start(points, np.array(outward))
        assert start["normal"] @ np.array(outward) > 0.99
        assert abs(start["normal"] @ points.mean(axis=0) - start["offset"]) < 1e-12


@pytest.mark.parametrize("kind", list(SETS))
def test_analytic_jacobian_equals_central_differences(kind):
    from curvhist.inspect.fit import CHARTS

    points, truth = SETS[kind](4)
    chart = CHARTS[kind](truth)
    theta = chart.start(truth) + rng(6).normal(0, 0.01, chart.size)
    step = 1e-6 * np.maximum(1.0, np.abs(theta))
    columns = []
    for i in range(chart.size):
        up, down = theta.copy(), theta.copy()
        up[i] += step[i]
        down[i] -= step[i]
        difference = chart.distance(chart.params(up), points) - chart.distance(
            chart.params(down), points
        )
        columns.append(difference / (2 * step[i]))
    numeric = np.stack(columns, axis=1)
    analytic = chart.jacobian(theta, points)
    assert np.abs(analytic - numeric).max() <= 1e-6 * max(1.0, np.abs(numeric).max())


def _strip(seed: int, raised: float = 0.0, sigma: float = 0.1):
    """A noisy 8 x 120 grid of a plane z = 0 (1 mm pitch) and its points a row in from the
    long borders; the outer rows raised by ``raised`` (a neighbour's run-out in the region)."""
    x, y = np.meshgrid(np.arange(120.0), np.arange(8.0))
    points = np.column_stack([x.ravel(), y.ravel(), rng(seed).normal(0, sigma, x.size)])
    outer = (points[:, 1] == 0) | (points[:, 1] == 7)
    points[outer & (points[:, 1] == 7), 2] += raised
    return points, points[~outer]


def _border_and_shift(points, inner) -> tuple[float, float]:
    """(border term, shift of the fit a row in) of the plane normal's tilt across the strip,
    both over the fit term's standard deviation."""
    from curvhist.inspect.fit import refit_with_covariance
    from curvhist.inspect.measure import border_covariance

    fit = least_squares_fit("plane", points, {"normal": [0, 0, 1.0], "offset": 0.0})
    border = border_covariance(fit, "plane", points, inner)
    # the chart's first angle turns the normal about x: the tilt across the strip
    shift = refit_with_covariance(fit, inner)[0][0] - fit.theta[0]
    scale = math.sqrt(fit.cov[0, 0])
    return math.sqrt(border[0, 0]) / scale, abs(shift) / scale


def test_the_border_term_is_net_of_the_scatter_of_nested_fits():
    """Pure noise on an exact border: the shift of the fit a row in is the scatter of two
    nested fits (its covariance the difference of theirs), not a border effect: most of it
    is removed. A real run-out (the outer row raised by 3 sigma) keeps nearly all of it."""
    noise_only = [_border_and_shift(*_strip(seed))[0] for seed in range(12)]
    assert np.median(noise_only) < 0.5
    for seed in range(4):
        border, shift = _border_and_shift(*_strip(seed, raised=0.3))
        assert shift > 3 and border > 0.9 * shift


@pytest.mark.parametrize(
    "kind, start",
    [
        (
            "torus",
            {
                "center": [0, 0, -12.0],
                "axis": [1, 0, 0.0],
                "major_radius": 2.0,
                "minor_radius": 10.0,
            },
        ),
        ("cone", {"apex": [2.5, 2.5, -50.0], "axis": [0, 0, 1.0], "half_angle": 0.05}),
    ],
)
def test_a_degenerate_fit_is_no_measurement(kind, start):
    """30 points of a flat 5 mm patch fitted as a torus or a narrow cone: the parameters run
    off without converging (on a subdivided nominal 98 such fits took 235 s at MINPACK's
    default limit); the fit gives up within MAX_EVALUATIONS and says so."""
    generator = rng(0)
    points = np.column_stack(
        [generator.uniform(0, 5, 30), generator.uniform(0, 5, 30), generator.normal(0, 0.01, 30)]
    )
    with pytest.raises(ValueError, match="did not converge"):
        least_squares_fit(kind, points, start)


def _bumped_plane(depth: float, sigma: float, seed: int = 4) -> np.ndarray:
    """A 60 x 60 grid of 1 mm with a Gaussian bump of ``depth`` and normal noise ``sigma``."""
    x, y = np.meshgrid(np.arange(60.0), np.arange(60.0))
    bump = depth * np.exp(-(((x - 30) / 8) ** 2 + ((y - 30) / 8) ** 2))
    z = bump + rng(seed).normal(0, sigma, x.shape)
    return np.column_stack([x.ravel(), y.ravel(), z.ravel()])


def test_the_form_uncertainty_grows_where_the_noise_floor_is_removed():
    from curvhist.inspect.measure import SMOOTHING_NEIGHBOURS, form_error

    start = {"normal": np.array([0.0, 0.0, 1.0]), "offset": 0.0}
    sigma = 0.1
    ratios = {}
    for depth in (0.04, 2.0):  # a bump about the smoothed noise's range; one far above it
        points = _bumped_plane(depth, sigma)
        form, noise = form_error("plane", least_squares_fit("plane", points, start), points)
        assert abs(noise / sigma - 1) < 0.1
        ratios[depth] = form["u"] / (math.sqrt(2) * noise / math.sqrt(SMOOTHING_NEIGHBOURS))
    # far above the floor the removal changes nothing; near it it magnifies the scatter
    assert abs(ratios[2.0] - 1) < 0.05
    assert ratios[0.04] > 1.5
