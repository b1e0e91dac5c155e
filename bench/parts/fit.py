"""Exact primitive parameters from points and normals sampled on a CAD surface (numpy only).

The kernel tells a face's surface type but gmsh's API gives no radius or axis, so the
parameters are recovered here from exact samples of the underlying surface (points, unit
normals, and for a torus the principal curvatures). Every fit is linear algebra on
noise-free data, so it is exact up to rounding; :func:`residuals` then measures the distance
of the clean mesh vertices to the fitted primitive, the check that decides whether a
part is accepted. Parameter conventions are those of ``shared/data/synthetic/README.md``.
"""

from __future__ import annotations

import numpy as np

CANONICAL = ("plane", "cylinder", "cone", "sphere", "torus")


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _null_vector(matrix: np.ndarray) -> np.ndarray:
    """Right singular vector of the smallest singular value."""
    return np.linalg.svd(matrix, full_matrices=False)[2][-1]


def _frame(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors completing ``axis`` to an orthonormal frame."""
    helper = np.eye(3)[np.argmin(np.abs(axis))]
    u = _unit(np.cross(axis, helper))
    return u, np.cross(axis, u)


def _circle_2d(xy: np.ndarray) -> tuple[np.ndarray, float]:
    """Algebraic circle fit x^2 + y^2 = 2 a x + 2 b y + c (exact on exact data)."""
    design = np.column_stack([2 * xy, np.ones(len(xy))])
    (a, b, c), *_ = np.linalg.lstsq(design, (xy**2).sum(axis=1), rcond=None)
    return np.array([a, b]), float(np.sqrt(c + a * a + b * b))


def _circle_in_plane(points: np.ndarray, axis: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre (3D, in the points' mean plane along ``axis``) and radius of a circle fit."""
    u, v = _frame(axis)
    origin = points.mean(axis=0)
    local = points - origin
    centre_2d, radius = _circle_2d(np.column_stack([local @ u, local @ v]))
    height = float(np.mean(local @ axis))
    return origin + centre_2d[0] * u + centre_2d[1] * v + height * axis, radius


def fit_plane(points, normals, curvatures=None) -> dict:
    centre = points.mean(axis=0)
    normal = _unit(_null_vector(points - centre))
    return {"normal": normal, "offset": float(normal @ centre), "point": centre}


def fit_sphere(points, normals, curvatures=None) -> dict:
    design = np.column_stack([2 * points, np.ones(len(points))])
    solution, *_ = np.linalg.lstsq(design, (points**2).sum(axis=1), rcond=None)
    centre = solution[:3]
    return {"center": centre, "radius": float(np.sqrt(solution[3] + centre @ centre))}


def fit_cylinder(points, normals, curvatures=None) -> dict:
    # Every normal of a cylinder is perpendicular to its axis.
    axis = _unit(_null_vector(normals))
    centre, radius = _circle_in_plane(points, axis)
    return {"axis": axis, "point": centre, "radius": radius}


def fit_cone(points, normals, curvatures=None) -> dict:
    # Normals make a constant angle with the axis (n . a = c) and every tangent plane holds
    # the apex (n . apex = n . x).
    solution = _null_vector(np.column_stack([normals, -np.ones(len(normals))]))
    axis = _unit(solution[:3])
    apex, *_ = np.linalg.lstsq(normals, np.einsum("ij,ij->i", normals, points), rcond=None)
    if np.mean((points - apex) @ axis) < 0:
        axis = -axis
    rays = points - apex
    cosines = (rays @ axis) / np.linalg.norm(rays, axis=1)
    half_angle = float(np.mean(np.arccos(np.clip(cosines, -1, 1))))
    return {"apex": apex, "axis": axis, "half_angle": half_angle}


def fit_torus(points, normals, curvatures) -> dict:
    """Tube radius r = the principal curvature radius common to all samples; the tube centres
    x -+ r n then lie on one circle (radius R, centre and axis of the torus)."""
    magnitudes = np.abs(curvatures)
    best = None
    for candidate in magnitudes[0]:
        if candidate < 1e-12:
            continue
        if np.all(np.min(np.abs(magnitudes - candidate), axis=1) < 1e-7 * candidate):
            best = candidate
            break
    if best is None:
        raise ValueError("no principal curvature common to all samples: not a torus")
    minor = 1.0 / best
    fits = []
    for sign in (1.0, -1.0):
        centres = points - sign * minor * normals
        axis = _unit(_null_vector(centres - centres.mean(axis=0)))
        centre, major = _circle_in_plane(centres, axis)
        spread = np.abs(np.linalg.norm(centres - centre, axis=1) - major).max()
        fits.append((spread, {"center": centre, "axis": axis, "major_radius": major}))
    spread, params = min(fits, key=lambda item: item[0])
    params["minor_radius"] = minor
    return params


FITS = {
    "plane": fit_plane,
    "cylinder": fit_cylinder,
    "cone": fit_cone,
    "sphere": fit_sphere,
    "torus": fit_torus,
}


def _axial_radial(points, origin, axis) -> tuple[np.ndarray, np.ndarray]:
    rel = points - origin
    along = rel @ axis
    radial = np.linalg.norm(rel - np.outer(along, axis), axis=1)
    return along, radial


def residuals(kind: str, params: dict, points: np.ndarray) -> np.ndarray:
    """Unsigned distance of ``points`` to the primitive (exact for every type)."""
    p = {k: np.asarray(v, dtype=float) for k, v in params.items()}
    if kind == "plane":
        return np.abs(points @ p["normal"] - p["offset"])
    if kind == "sphere":
        return np.abs(np.linalg.norm(points - p["center"], axis=1) - p["radius"])
    if kind == "cylinder":
        return np.abs(_axial_radial(points, p["point"], p["axis"])[1] - p["radius"])
    if kind == "cone":
        along, radial = _axial_radial(points, p["apex"], p["axis"])
        angle = float(p["half_angle"])
        return np.abs(radial * np.cos(angle) - along * np.sin(angle))
    if kind == "torus":
        along, radial = _axial_radial(points, p["center"], p["axis"])
        return np.abs(np.hypot(radial - p["major_radius"], along) - p["minor_radius"])
    raise ValueError(f"no residual for type {kind!r}")


def radial_directions(kind: str, params: dict, points: np.ndarray) -> np.ndarray:
    """Unit direction away from the primitive's centre/axis/tube at each point (for 'convex')."""
    p = {k: np.asarray(v, dtype=float) for k, v in params.items()}
    if kind == "sphere":
        rel = points - p["center"]
    elif kind in ("cylinder", "cone"):
        origin = p["point"] if kind == "cylinder" else p["apex"]
        rel = points - origin
        rel = rel - np.outer(rel @ p["axis"], p["axis"])
    elif kind == "torus":
        rel = points - p["center"]
        flat = rel - np.outer(rel @ p["axis"], p["axis"])
        tube = flat / np.linalg.norm(flat, axis=1)[:, None] * p["major_radius"]
        rel = rel - tube
    else:
        raise ValueError(f"no radial direction for type {kind!r}")
    return rel / np.linalg.norm(rel, axis=1)[:, None]


def finish_params(kind: str, params: dict, vertices: np.ndarray, outward: np.ndarray) -> dict:
    """Add the README's face-dependent fields (plane orientation, cylinder point/extent, cone
    radius range) from the face's clean vertices and its mean outward normal."""
    p = {k: (np.asarray(v, dtype=float) if np.ndim(v) else float(v)) for k, v in params.items()}
    centroid = vertices.mean(axis=0)
    if kind == "plane":
        if p["normal"] @ outward < 0:
            p["normal"], p["offset"] = -p["normal"], -p["offset"]
        p["point"] = centroid - (centroid @ p["normal"] - p["offset"]) * p["normal"]
    elif kind == "cylinder":
        p["point"] = p["point"] + ((centroid - p["point"]) @ p["axis"]) * p["axis"]
        along = (vertices - p["point"]) @ p["axis"]
        p["extent"] = [float(along.min()), float(along.max())]
    elif kind == "cone":
        along, _ = _axial_radial(vertices, p["apex"], p["axis"])
        tan = np.tan(p["half_angle"])
        p["half_angle_deg"] = float(np.degrees(p["half_angle"]))
        p["radius_range"] = [float(along.min() * tan), float(along.max() * tan)]
    return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in p.items()}


def same_surface(kind: str, a: dict, b: dict, tolerance: float) -> bool:
    """True when two parameter sets of one type describe the very same surface."""
    if kind == "plane":
        return (
            np.dot(a["normal"], b["normal"]) > 1 - 1e-9
            and abs(a["offset"] - b["offset"]) < tolerance
        )
    if kind == "sphere":
        return (
            _close(a["center"], b["center"], tolerance)
            and abs(a["radius"] - b["radius"]) < tolerance
        )
    if kind == "cylinder":
        return (
            _parallel(a["axis"], b["axis"])
            and abs(a["radius"] - b["radius"]) < tolerance
            and _on_line(b["point"], a["point"], a["axis"], tolerance)
        )
    if kind == "cone":
        return (
            np.dot(a["axis"], b["axis"]) > 1 - 1e-9
            and _close(a["apex"], b["apex"], tolerance)
            and abs(a["half_angle"] - b["half_angle"]) < 1e-9
        )
    if kind == "torus":
        return (
            _parallel(a["axis"], b["axis"])
            and _close(a["center"], b["center"], tolerance)
            and abs(a["major_radius"] - b["major_radius"]) < tolerance
            and abs(a["minor_radius"] - b["minor_radius"]) < tolerance
        )
    return False


def _close(a, b, tolerance) -> bool:
    return float(np.linalg.norm(np.subtract(a, b))) < tolerance


def _parallel(a, b) -> bool:
    return abs(float(np.dot(a, b))) > 1 - 1e-9


def _on_line(point, origin, axis, tolerance) -> bool:
    rel = np.subtract(point, origin)
    return float(np.linalg.norm(rel - np.dot(rel, axis) * np.asarray(axis))) < tolerance
