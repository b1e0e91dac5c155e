"""3-2-1 datum alignment (ISO 5459): the scan placed on its datum features as a drawing's datum
reference frame asks, instead of (besides) the best fit.

Datums A, B, C are matched primitives: planes (a plane constrains its normal's direction and
the offset along it) and axes of cylinders (the axis's direction and the two offsets across
it). In order, each datum takes the degrees of freedom the ones before it left free:

* rotation: A's direction onto its nominal; then the first later datum whose direction is not
  parallel to A's turns the scan about A's direction until its direction's projection meets
  the nominal's projection;
* translation: each datum's offsets (planes: along the normal; axes: across the axis), only in
  the directions the earlier datums have not fixed (sequential least squares).

What the datums leave free keeps the best fit's value (a single axis datum leaves the turn
about it and the shift along it). The datums come from the tolerance file (``[datums] A =
"N3"``, nominal region labels) or are chosen automatically: A the largest matched plane (the
largest matched cylinder when there is no plane), B the largest matched plane within
:data:`PERPENDICULAR_DEG` of perpendicular to A (else the largest matched cylinder axis
perpendicular to A or, with A a plane, parallel to its normal), C the largest matched plane
perpendicular to both.
"""

from __future__ import annotations

import math

import numpy as np

#: Two datum directions count as perpendicular (or parallel) within this.
PERPENDICULAR_DEG = 10.0
DATUM_TYPES = ("plane", "cylinder")


def _direction(region) -> np.ndarray:
    params = region.fit.params
    return np.asarray(params["normal"] if region.type == "plane" else params["axis"], float)


def _sine(a, b) -> float:
    return float(np.linalg.norm(np.cross(a, b)))


def choose_datums(nominal_regions: dict, match: dict) -> list[int]:
    """Nominal labels of datums A, B, C (fewer when the part has no such features), by the
    rule of the module docstring."""
    candidates = [nominal_regions[k] for k in match if nominal_regions[k].type in DATUM_TYPES]
    candidates.sort(key=lambda r: (-r.area, r.label))
    planes = [r for r in candidates if r.type == "plane"]
    axes = [r for r in candidates if r.type == "cylinder"]
    near = math.sin(math.radians(PERPENDICULAR_DEG))
    first = planes[0] if planes else (axes[0] if axes else None)
    if first is None:
        return []
    a = _direction(first)
    chosen = [first]
    perpendicular = [p for p in planes if abs(_direction(p) @ a) < near]
    if perpendicular:
        chosen.append(perpendicular[0])
        b = _direction(perpendicular[0])
        third = [
            p for p in planes if abs(_direction(p) @ a) < near and abs(_direction(p) @ b) < near
        ]
        chosen += third[:1]
    else:
        fitting = [x for x in axes if x is not first]
        if first.type == "plane":
            fitting = [x for x in fitting if _sine(_direction(x), a) < near] or [
                x for x in fitting if abs(_direction(x) @ a) < near
            ]
        else:
            fitting = [x for x in fitting if abs(_direction(x) @ a) < near]
        chosen += fitting[:1]
    return [r.label for r in chosen]


def _minimal_rotation(a, b) -> np.ndarray:
    from .align import _minimal_rotation as rotation

    return rotation(a / np.linalg.norm(a), b / np.linalg.norm(b))


def _about(axis, angle) -> np.ndarray:
    from .align import _rotation_vector

    return _rotation_vector(angle * axis / np.linalg.norm(axis))


def _signed(scan_direction, nominal_direction, region) -> np.ndarray:
    """An axis has no sign: the scan's, flipped towards the nominal's."""
    if region.type != "plane" and scan_direction @ nominal_direction < 0:
        return -scan_direction
    return scan_direction


def datum_rotation(pairs) -> np.ndarray:
    """The rotation of the module docstring; ``pairs``: (scan direction, nominal direction,
    region) per datum in order, scan directions already in the nominal's frame."""
    s1, n1, r1 = pairs[0]
    rotation = _minimal_rotation(_signed(s1, n1, r1), n1)
    for scan, nominal, region in pairs[1:]:
        turned = rotation @ _signed(scan, nominal, region)
        across_scan = turned - (turned @ n1) * n1
        across_nominal = nominal - (nominal @ n1) * n1
        if min(np.linalg.norm(across_scan), np.linalg.norm(across_nominal)) < 0.2:
            continue  # parallel to A: no turn about A from this one
        angle = math.atan2(
            float(np.cross(across_scan, across_nominal) @ n1), float(across_scan @ across_nominal)
        )
        return _about(n1, angle) @ rotation
    return rotation


def _constraints(region, scan_params, nominal_params, rotation):
    """(rows, values): the translation t with rows @ t = values puts the rotated scan datum
    onto the nominal one."""
    if region.type == "plane":
        normal = np.asarray(nominal_params["normal"], float)
        point = rotation @ (np.asarray(scan_params["normal"]) * scan_params["offset"])
        return normal[None], np.array([nominal_params["offset"] - normal @ point])
    axis = np.asarray(nominal_params["axis"], float)
    across = np.linalg.svd(np.eye(3) - np.outer(axis, axis))[0][:, :2].T
    moved = rotation @ np.asarray(scan_params["point"], float)
    return across, across @ (np.asarray(nominal_params["point"], float) - moved)


def datum_translation(constraints) -> np.ndarray:
    """Sequential least squares: each datum's offsets in the directions still free."""
    translation = np.zeros(3)
    fixed = np.zeros((3, 0))
    for rows, values in constraints:
        rows, values = np.atleast_2d(np.asarray(rows, float)), np.asarray(values, float)
        free = rows - (rows @ fixed) @ fixed.T
        keep = np.linalg.norm(free, axis=1) > 0.2
        if not keep.any():
            continue
        residual = values[keep] - rows[keep] @ translation
        translation += np.linalg.lstsq(free[keep], residual, rcond=None)[0]
        rank = fixed.shape[1] + int(keep.sum())
        fixed = np.linalg.qr(np.hstack([fixed, free[keep].T]))[0][:, :rank]
    return translation


def _moved_params(region, transform) -> dict:
    """The scan region's plane or axis in the nominal's frame under ``transform``."""
    rotation, shift = transform[:3, :3], transform[:3, 3]
    params = region.fit.params
    if region.type == "plane":
        normal = rotation @ np.asarray(params["normal"], float)
        point = rotation @ (np.asarray(params["normal"]) * params["offset"]) + shift
        return {"normal": normal, "offset": float(normal @ point)}
    return {
        "axis": rotation @ np.asarray(params["axis"], float),
        "point": rotation @ np.asarray(params["point"], float) + shift,
    }


def datum_transform(scan_regions, nominal_regions, match, datums, best_fit) -> np.ndarray:
    """The scan-to-nominal 4x4 of the 3-2-1 alignment on ``datums`` (nominal labels, in
    order), starting from the ``best_fit`` 4x4 (which fills the free directions)."""
    placed = [(scan_regions[match[k]], nominal_regions[k]) for k in datums]
    moved = [_moved_params(s, best_fit) for s, _ in placed]
    pairs = [(m.get("normal", m.get("axis")), _direction(n), n) for m, (_, n) in zip(moved, placed)]
    rotation = datum_rotation(pairs)
    constraints = [_constraints(n, m, n.fit.params, rotation) for m, (_, n) in zip(moved, placed)]
    translation = datum_translation(constraints)
    correction = np.eye(4)
    correction[:3, :3], correction[:3, 3] = rotation, translation
    return correction @ best_fit


def datum_alignment(scan, nominal, match, best_fit, surface, named=None) -> dict | None:
    """The ``datum_alignment`` section of ``inspect.json``: the datums, the transform and
    the RMS and mean of the scan's deviations under it (None without a datum)."""
    if named:
        missing = [k for k in named if k not in match]
        datums = [k for k in named if k in match]
        source = "tolerance file"
    else:
        datums, missing, source = choose_datums(nominal.regions, match), [], "automatic"
    datums = [k for k in datums if nominal.regions[k].type in DATUM_TYPES]
    if not datums:
        return None
    transform = datum_transform(scan.regions, nominal.regions, match, datums, best_fit)
    points = np.asarray(scan.mesh.vertices, float)
    points = points[:: max(1, len(points) // 20000)]
    deviation, _ = surface.closest(points @ transform[:3, :3].T + transform[:3, 3])
    return {
        "source": source,
        "datums": [
            {
                "name": "ABC"[i],
                "nominal_region": int(k),
                "scan_region": int(match[k]),
                "type": nominal.regions[k].type,
            }
            for i, k in enumerate(datums[:3])
        ],
        "not_found": [int(k) for k in missing],
        "transform": transform.tolist(),
        "rms": float(np.sqrt(np.mean(deviation**2))),
        "mean": float(np.mean(deviation)),
        "method": "3-2-1: rotation from A's direction then B's (or C's) about it, "
        "translation datum by datum in the directions left free; the best fit fills the rest",
    }
