"""Alignment of a scan to its nominal, and the signed deviation of every scan vertex.

Coarse (no initial pose needed): rotation hypotheses from pairs of primitive directions (plane
normals, which are oriented outward, and axes, taken with both signs) whose angle matches a
pair of the nominal's within :data:`PAIR_ANGLE_DEG`; each hypothesis starts a short trimmed
ICP from the centroids, and the one with the smallest trimmed residual wins. Fine: point-to-
plane ICP (linearised, 6x6 normal equations) with a trimmed loss: only residuals within
:data:`TRIM_SIGMAS` robust sigmas count, so a partial scan (every scan point has a counterpart
on the nominal; the nominal's unscanned surface simply receives none) or extra material
does not pull the fit. Plain numpy/scipy (cKDTree); see docs/inspect.md for the choice.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .regions import FAST_TREE, query_workers

PAIR_ANGLE_DEG = 3.0
TRIM_SIGMAS = 3.0
COARSE_POINTS, FINE_POINTS = 800, 20000
#: Poses (rotation and translation hypotheses, best coarse score first) refined by ICP: as
#: many as rotations are kept. The coarse score of an unrefined pose ranks translations
#: poorly: on occ_featuretype cropped to 70 % the pose that ICP takes to the right alignment
#: was 6th of 228 (score 19.4 against 13.7 for the best, a wrong translation of the right
#: rotation), 7th once the ranking of rotations changed; with 6 tried, RMS 257 x the noise.
TRIED_HYPOTHESES = 12
TRIED_ROTATIONS = 12
#: Rotations from off-axis cylinder correspondences of turned parts tried besides them.
TRIED_TURNS = 48
#: Nominal cylinders (the largest) that turn hypotheses are built from: a segmentation split
#: into hundreds of regions (a subdivided 1M-face tessellation: 594) would give thousands.
TURN_CYLINDERS = 24
AXIS_STEP_DEG = 30.0
COARSE_KEEP = 0.7  # share of the smallest residuals kept while the pose is still coarse


@dataclass
class Alignment:
    """``transform`` (4x4, scan to nominal), the RMS of the inlier point-to-surface distances
    (mm), the inlier share, the hypotheses tried."""

    transform: np.ndarray
    rms: float
    inlier_share: float
    hypotheses: int

    def apply(self, points: np.ndarray) -> np.ndarray:
        return points @ self.transform[:3, :3].T + self.transform[:3, 3]

    def to_dict(self) -> dict:
        return {
            "rms": self.rms,
            "transform": self.transform.tolist(),
            "inlier_share": self.inlier_share,
            "hypotheses": self.hypotheses,
            "method": "primitive-direction hypotheses + trimmed point-to-plane ICP "
            f"(inliers within {TRIM_SIGMAS} robust sigmas)",
        }


class Surface:
    """The nominal surface for nearest-point queries: vertices, vertex normals, faces."""

    def __init__(self, mesh):
        from scipy.spatial import cKDTree

        self.vertices = np.asarray(mesh.vertices, float)
        self.faces = np.asarray(mesh.faces)
        self.normals = np.asarray(mesh.vertex_normals())
        self.face_normals = np.asarray(mesh.face_normals())
        self.tree = cKDTree(self.vertices, **FAST_TREE)
        edges = self.vertices[self.faces] - self.vertices[np.roll(self.faces, 1, axis=1)]
        #: The longest edge: every point of the surface lies within it of a vertex.
        self.reach = float(np.sqrt((edges**2).sum(axis=2).max())) if len(self.faces) else 0.0
        self._incident = _incident_faces(self.faces, len(self.vertices))

    def closest(self, points: np.ndarray):
        """(signed distance, nearest face) of every point to the triangles around its nearest
        vertex (exact closest points: :func:`closest_on_triangles`), in chunks so that the
        (point, candidate face) pairs stay within a few tens of MB."""
        points = np.asarray(points, float)
        _, nearest = self.tree.query(points, workers=query_workers(len(points)))
        distance = np.empty(len(points))
        face = np.empty(len(points), np.int64)
        step = max(1, CLOSEST_PAIRS // self._incident.shape[1])
        for start in range(0, len(points), step):
            chunk = slice(start, start + step)
            distance[chunk], face[chunk] = self._closest_chunk(points[chunk], nearest[chunk])
        return distance, face

    def _closest_chunk(self, points, nearest):
        candidates = self._incident[nearest]  # (n, m), -1 padded
        rows, cols = np.nonzero(candidates >= 0)
        faces = candidates[rows, cols]
        corners = self.vertices[self.faces[faces]]
        gap = np.full(candidates.shape, np.inf)
        gap[rows, cols] = closest_on_triangles(
            corners, points[rows], self.face_normals[faces], rows=rows
        )
        best = np.argmin(gap, axis=1)
        every = np.arange(len(points))
        face = candidates[every, best]
        side = np.einsum(
            "ij,ij->i", points - self.vertices[self.faces[face, 0]], self.face_normals[face]
        )
        return np.copysign(gap[every, best], side), face


#: (point, candidate face) pairs handled at once by :meth:`Surface.closest`.
CLOSEST_PAIRS = 1 << 20


def closest_on_triangles(corners, points, normals, rows=None):
    """Distance of each point to its triangle (``corners`` (n, 3, 3), unit ``normals``):
    the distance to the plane where the foot lies inside the triangle, else the distance to
    the nearest of its three edges (the closest point of a convex face whose plane foot is
    outside lies on its border). Plain array arithmetic: trimesh's ``closest_point`` measured
    6.7 s per million pairs here, and a 1M-vertex scan has ~6.5M pairs.

    With ``rows`` (the query point of each pair, ids from 0) the edges are measured only where
    they can beat the nearest inside foot of the pair's point: a pair whose foot is outside
    has a lower bound (:func:`_outside_bound`), and one whose bound exceeds that point's best
    inside distance gets inf (it is not the point's nearest face, all that
    :meth:`Surface.closest` asks)."""
    a, b, c = corners[:, 0], corners[:, 1], corners[:, 2]
    w = points - a
    height = np.einsum("ij,ij->i", w, normals)
    e1, e2 = b - a, c - a
    d11, d12, d22 = (np.einsum("ij,ij->i", x, y) for x, y in ((e1, e1), (e1, e2), (e2, e2)))
    p1, p2 = np.einsum("ij,ij->i", w, e1), np.einsum("ij,ij->i", w, e2)
    det = d11 * d22 - d12**2
    with np.errstate(divide="ignore", invalid="ignore"):
        u, v = (d22 * p1 - d12 * p2) / det, (d11 * p2 - d12 * p1) / det
    inside = (u >= 0) & (v >= 0) & (u + v <= 1) & (det > 0)
    distance = np.abs(height)
    out = ~inside
    if rows is not None:
        best = np.full(int(rows.max()) + 1 if len(rows) else 0, np.inf)
        np.minimum.at(best, rows[inside], distance[inside])
        bound = _outside_bound(height, u, v, det, d11, d12, d22)
        skipped = out & (bound > best[rows])
        distance[skipped] = np.inf
        out &= ~skipped
    if out.any():
        p, ao, bo, co = points[out], a[out], b[out], c[out]
        edges = [_segment_distance(p, x, y) for x, y in ((ao, bo), (bo, co), (co, ao))]
        distance[out] = np.minimum.reduce(edges)
    return distance


def _outside_bound(height, u, v, det, d11, d12, d22):
    """A lower bound of the distance to the triangle of a point whose plane foot has the
    barycentric (u, v): sqrt(height^2 + s^2), s the largest in-plane distance of the foot to
    an edge line whose side it violates (the triangle lies on the other side of it)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        twice_area = np.sqrt(np.maximum(det, 0.0))
        across = np.stack(
            [
                -u * twice_area / np.sqrt(d22),  # u < 0: beyond the line a-c
                -v * twice_area / np.sqrt(d11),  # v < 0: beyond the line a-b
                (u + v - 1) * twice_area / np.sqrt(np.maximum(d11 + d22 - 2 * d12, 0.0)),
            ]
        )
    s = np.nan_to_num(np.max(across, axis=0), nan=0.0, posinf=0.0, neginf=0.0)
    return np.sqrt(height**2 + np.maximum(s, 0.0) ** 2)


def _segment_distance(points, start, end):
    """Distance of each point to the segment from ``start`` to ``end``."""
    along = end - start
    length = np.einsum("ij,ij->i", along, along)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.einsum("ij,ij->i", points - start, along) / length
    t = np.clip(np.nan_to_num(t), 0.0, 1.0)
    return np.linalg.norm(points - start - t[:, None] * along, axis=1)


def _incident_faces(faces: np.ndarray, count: int) -> np.ndarray:
    """(V, m) the faces around each vertex, padded with -1."""
    flat = faces.ravel()
    order = np.argsort(flat, kind="stable")
    valence = np.bincount(flat, minlength=count)
    table = np.full((count, max(int(valence.max()), 1)), -1, np.int64)
    starts = np.r_[0, np.cumsum(valence)[:-1]]
    position = np.arange(len(flat)) - np.repeat(starts, valence)
    table[flat[order], position] = order // 3
    return table


def _sample(points: np.ndarray, count: int) -> np.ndarray:
    return points[:: max(1, int(math.ceil(len(points) / count)))]


def _robust_sigma(values: np.ndarray) -> float:
    return float(1.4826 * np.median(np.abs(values - np.median(values))))


def _step(points, rotation, translation, surface: Surface, keep: float | None):
    """One point-to-plane ICP step; returns the new pose and the kept residuals."""
    moved = points @ rotation.T + translation
    _, nearest = surface.tree.query(moved, workers=query_workers(len(moved)))
    normals = surface.normals[nearest]
    residual = np.einsum("ij,ij->i", moved - surface.vertices[nearest], normals)
    if keep is not None:
        chosen = np.abs(residual) <= np.quantile(np.abs(residual), keep)
    else:
        chosen = np.abs(residual) <= TRIM_SIGMAS * max(_robust_sigma(residual), 1e-9)
    a = np.hstack([np.cross(moved[chosen], normals[chosen]), normals[chosen]])
    b = -residual[chosen]
    try:
        x = np.linalg.solve(a.T @ a + 1e-9 * np.eye(6), a.T @ b)
    except np.linalg.LinAlgError:
        return rotation, translation, residual
    small = _rotation_vector(x[:3])
    return small @ rotation, small @ translation + x[3:], residual


def _rotation_vector(omega: np.ndarray) -> np.ndarray:
    angle = float(np.linalg.norm(omega))
    if angle < 1e-15:
        return np.eye(3)
    k = omega / angle
    cross = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * cross + (1 - math.cos(angle)) * cross @ cross


#: ICP stops early once a step moves no point by more than this share of the points' extent:
#: the correspondences, and so every later step, are then the same to rounding (measured: the
#: fine alignment of a 1M-face scan settled in a few of its 20 steps).
SETTLED_SHARE = 1e-10


def icp(points, surface: Surface, rotation, translation, *, iterations: int, keep=None):
    """Trimmed point-to-plane ICP of at most ``iterations`` steps (fewer once settled);
    returns (rotation, translation, the residuals of every point at the last step)."""
    residual = np.zeros(1)
    centre = points.mean(axis=0)
    radius = float(np.sqrt(((points - centre) ** 2).sum(axis=1).max())) if len(points) else 0.0
    for _ in range(iterations):
        turned, moved, residual = _step(points, rotation, translation, surface, keep)
        # largest displacement of a point of the ball around the centre the points fill
        change = turned @ rotation.T
        shift = (turned @ centre + moved) - (rotation @ centre + translation)
        sine = 0.5 * np.linalg.norm(change - change.T)  # |sin angle| * sqrt(2): exact near 0
        bound = float(sine) * radius + float(np.linalg.norm(shift))
        rotation, translation = turned, moved
        if bound <= SETTLED_SHARE * max(radius, 1e-300):
            break
    return rotation, translation, residual


#: Directions (merged, :func:`_directions`) that rotation hypotheses are built from.
DIRECTIONS = 10


def _directions(regions) -> list[tuple[np.ndarray, bool, float]]:
    """(direction, signed, area) of a measured part's planes and axes, regions of one
    direction (within PAIR_ANGLE_DEG; plane normals signed, axes sign-free) merged with their
    areas summed, the DIRECTIONS largest. Merged, because an over-segmented part (a
    subdivided nominal, its faces split into pieces) otherwise fills the largest ten with
    pieces of its two or three largest faces, and no pair of them matches the scan's
    (measured: a box whose faces were cut into 5 mm cells aligned 90 degrees off)."""
    cos_limit = math.cos(math.radians(PAIR_ANGLE_DEG))
    merged: list[list] = []  # [direction, signed, area]
    for region in sorted(regions.values(), key=lambda r: -r.area):
        if region.type == "plane":
            direction, signed = np.asarray(region.fit.params["normal"], float), True
        elif region.axis is not None:
            direction, signed = np.asarray(region.axis, float), False
        else:
            continue
        for entry in merged:
            dot = float(entry[0] @ direction)
            if entry[1] == signed and (dot if signed else abs(dot)) >= cos_limit:
                entry[2] += region.area
                break
        else:
            merged.append([direction, signed, region.area])
    merged.sort(key=lambda entry: -entry[2])
    return [(d, signed, area) for d, signed, area in merged[:DIRECTIONS]]


def _triad(a1, a2) -> np.ndarray:
    e1 = a1 / np.linalg.norm(a1)
    e2 = np.cross(a1, a2)
    e2 /= np.linalg.norm(e2)
    return np.stack([e1, e2, np.cross(e1, e2)], axis=1)


def rotation_hypotheses(scan_regions, nominal_regions) -> list[np.ndarray]:
    """Rotations mapping a pair of scan directions onto a pair of nominal directions."""
    scan, nominal = _directions(scan_regions), _directions(nominal_regions)
    hypotheses = [np.eye(3)]
    for i, (s1, signed1, _) in enumerate(scan):
        for s2, signed2, _ in scan[i + 1 :]:
            angle = math.degrees(math.acos(np.clip(s1 @ s2, -1, 1)))
            if not 15 < angle < 165:
                continue
            for n1, nsigned1, _ in nominal:
                for n2, nsigned2, _ in nominal:
                    if n1 is n2 or (signed1, signed2) != (nsigned1, nsigned2):
                        continue
                    for sign1 in (1, -1) if not signed1 else (1,):
                        for sign2 in (1, -1) if not signed2 else (1,):
                            m1, m2 = sign1 * n1, sign2 * n2
                            nominal_angle = math.degrees(math.acos(np.clip(m1 @ m2, -1, 1)))
                            if abs(nominal_angle - angle) < PAIR_ANGLE_DEG:
                                hypotheses.append(_triad(m1, m2) @ _triad(s1, s2).T)
    turned_part = len(hypotheses) == 1  # no two scan directions 15 to 165 degrees apart
    hypotheses += _about_axis_hypotheses(scan, nominal)
    best = _best_explained(_distinct(hypotheses), scan, nominal)[:TRIED_ROTATIONS]
    if not turned_part:
        return best
    return best + _distinct(_turn_hypotheses(scan_regions, nominal_regions), limit=TRIED_TURNS)


def _turn_hypotheses(scan_regions, nominal_regions) -> list[np.ndarray]:
    """Rotations of parts whose axes are all parallel (turned parts: a flange, a shaft), where
    directions give the axis but neither its sense nor the turn about it: the largest scan
    cylinder's axis onto a nominal cylinder axis of the same radius, each sense, turned so
    that an off-axis scan cylinder (a bolt hole) lands on an off-axis nominal cylinder of the
    same radius at the same distance from that axis. Measured: the direction ranking alone
    kept 12 rotations that all flipped a cropped flange (their explained areas tie), and 30
    degree turn steps leave a 6-hole pattern up to 15 degrees off."""
    scan, nominal = _cylinders(scan_regions), _cylinders(nominal_regions)[:TURN_CYLINDERS]
    if len(scan) < 2:
        return []
    axis, point, radius = scan[0]
    found = []
    for n_axis, n_point, n_radius in nominal:
        if abs(n_radius - radius) > 0.1 * n_radius:
            continue
        for sense in (1, -1):
            onto = _minimal_rotation(axis, sense * n_axis)
            found += _turns_onto(onto, (axis, point), (sense * n_axis, n_point), scan, nominal)
    return found


def _offsets(axis, point, cylinders, cos_limit):
    """(offset across ``axis`` from ``point``, radius) of the cylinders parallel to the axis
    and off it by more than a tenth of their radius."""
    found = []
    for c_axis, c_point, c_radius in cylinders:
        if abs(c_axis @ axis) < cos_limit:
            continue
        w = c_point - point
        w = w - (w @ axis) * axis
        if np.linalg.norm(w) > 0.1 * c_radius:
            found.append((w, c_radius))
    return found


def _turns_onto(onto, scan_axis, nominal_axis, scan, nominal, scan_holes: int = 3):
    """The turns about the nominal axis taking each of the largest ``scan_holes`` off-axis
    scan cylinders (rotated by ``onto``) onto each matching off-axis nominal cylinder."""
    cos_limit = math.cos(math.radians(PAIR_ANGLE_DEG))
    n_axis, n_point = nominal_axis
    s_axis, s_point = scan_axis
    scan_off = _offsets(s_axis, s_point, scan[1:], cos_limit)[:scan_holes]
    nominal_off = _offsets(n_axis, n_point, nominal, cos_limit)
    found = []
    for offset, radius in scan_off:
        turned = onto @ offset
        for target, n_radius in nominal_off:
            same_radius = abs(n_radius - radius) <= 0.1 * n_radius
            same_place = abs(np.linalg.norm(target) - np.linalg.norm(turned)) <= 0.1 * n_radius
            if same_radius and same_place:
                angle = math.atan2(float(np.cross(turned, target) @ n_axis), float(turned @ target))
                found.append(_rotation_vector(angle * n_axis) @ onto)
    return found


def _minimal_rotation(a, b) -> np.ndarray:
    """The smallest rotation taking unit vector ``a`` onto unit vector ``b``."""
    axis = np.cross(a, b)
    sine, cosine = float(np.linalg.norm(axis)), float(a @ b)
    if sine < 1e-12:
        if cosine > 0:
            return np.eye(3)
        helper = np.eye(3)[int(np.argmin(np.abs(a)))]
        axis = np.cross(a, helper)
        return _rotation_vector(math.pi * axis / np.linalg.norm(axis))
    return _rotation_vector(math.atan2(sine, cosine) * axis / sine)


def _about_axis_hypotheses(scan, nominal) -> list[np.ndarray]:
    """For parts whose directions are (nearly) all parallel (turned parts: discs, shafts),
    pairs give no rotation: the scan's largest direction onto each nominal direction of the
    same kind, turned about it in AXIS_STEP_DEG steps (ICP resolves the rest)."""
    if not scan:
        return []
    s1, signed1, _ = scan[0]
    found = []
    for n1, nsigned, _ in nominal:
        if nsigned != signed1:
            continue
        for sign in (1,) if signed1 else (1, -1):
            onto = _minimal_rotation(s1, sign * n1)
            for step in range(int(360 / AXIS_STEP_DEG)):
                turn = _rotation_vector(math.radians(step * AXIS_STEP_DEG) * sign * n1)
                found.append(turn @ onto)
    return found


def _best_explained(rotations, scan, nominal) -> list[np.ndarray]:
    """The rotations ordered by the scan area they explain: each scan direction's area, up
    to the area of the largest nominal direction of its kind within PAIR_ANGLE_DEG of it
    (plane normals signed, onto plane normals; axes sign-free, onto axes). Capped, and by
    kind, because a scan cannot hold more of a direction than its nominal: a plane normal
    counted as explained by a parallel nominal axis, uncapped, a turned part upside down
    (its base and top planes swapped, both along the axis) explained as much as the right
    way up, and on the gmsh_RookTargetv12 tessellation the ties kept only flipped rotations
    (alignment RMS 14 mm at 0.02 mm noise)."""
    cos_limit = math.cos(math.radians(PAIR_ANGLE_DEG))

    def explained(rotation):
        total = 0.0
        for direction, signed, area in scan:
            turned = rotation @ direction
            room = [
                size
                for n, kind, size in nominal
                if kind == signed and (turned @ n if signed else abs(turned @ n)) >= cos_limit
            ]
            total += min(area, max(room, default=0.0))
        return total

    scores = [explained(r) for r in rotations]
    order = sorted(range(len(rotations)), key=lambda i: (-scores[i], i))
    return [rotations[i] for i in order]


def _distinct(rotations, min_angle_deg: float = 5.0, limit: int | None = None) -> list:
    """The rotations more than ``min_angle_deg`` from every one kept before (the first
    ``limit`` of them)."""
    kept: list[np.ndarray] = []
    for rotation in rotations:
        if all(_rotation_angle(rotation @ k.T) > min_angle_deg for k in kept):
            kept.append(rotation)
            if limit is not None and len(kept) == limit:
                break
    return kept


def _rotation_angle(rotation) -> float:
    return math.degrees(math.acos(np.clip((np.trace(rotation) - 1) / 2, -1, 1)))


def _planes(regions) -> list[tuple[np.ndarray, float, float]]:
    """(normal, offset, area) of the planes, largest first."""
    planes = [r for r in regions.values() if r.type == "plane"]
    planes.sort(key=lambda r: -r.area)
    return [
        (np.asarray(r.fit.params["normal"]), float(r.fit.params["offset"]), r.area) for r in planes
    ]


def _independent(planes, rotation, count: int = 3):
    """Up to ``count`` of the scan planes (rotated) whose normals are mutually >= 30 deg
    from the span of those chosen before."""
    chosen = []
    for normal, offset, _ in planes:
        turned = rotation @ normal
        if chosen:
            basis = np.linalg.qr(np.stack([c[0] for c in chosen], 1))[0]
            if np.linalg.norm(turned - basis @ (basis.T @ turned)) < math.sin(math.radians(30)):
                continue
        chosen.append((turned, offset))
        if len(chosen) == count:
            break
    return chosen


def _cylinders(regions) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """(axis, axis point, radius) of the cylinders, largest first."""
    found = [r for r in regions.values() if r.type == "cylinder"]
    found.sort(key=lambda r: -r.area)
    return [
        (
            np.asarray(r.fit.params["axis"]),
            np.asarray(r.fit.params["point"]),
            r.fit.params["radius"],
        )
        for r in found
    ]


def _axis_constraints(rotation, scan_cylinders, nominal_cylinders, cos_limit):
    """Candidate (rows, values) putting the scan's largest cylinder axis onto a nominal
    cylinder axis of the same direction and radius (within 10 %): two rows across the axis."""
    if not scan_cylinders:
        return []
    axis, point, radius = scan_cylinders[0]
    turned, moved = rotation @ axis, rotation @ point
    across = np.linalg.svd(np.eye(3) - np.outer(turned, turned))[0][:, :2].T
    found = []
    for n_axis, n_point, n_radius in nominal_cylinders:
        if abs(n_axis @ turned) >= cos_limit and abs(n_radius - radius) <= 0.1 * n_radius:
            found.append((across, across @ (n_point - moved)))
    return found[:6]


def translation_hypotheses(rotation, scan, nominal, fallback) -> list[np.ndarray]:
    """Translations putting up to three independent scan planes onto nominal planes of the same
    (rotated) normal, m . t = d_nominal - d_scan for each, and the largest scan cylinder's axis
    onto a nominal axis; every combination of candidates; directions nothing constrains keep
    the centroid translation ``fallback``. ``scan``, ``nominal``: (planes, cylinders)."""
    import itertools

    cos_limit = math.cos(math.radians(PAIR_ANGLE_DEG))
    chosen = _independent(scan[0], rotation)
    options = [
        [
            (normal[None], np.array([d_nominal - offset]))
            for n, d_nominal, _ in nominal[0]
            if n @ normal >= cos_limit
        ][:4]
        for normal, offset in chosen
    ]
    options = [o for o in options if o]
    axis_options = _axis_constraints(rotation, scan[1], nominal[1], cos_limit)
    if axis_options:
        options.append(axis_options)
    hypotheses = [fallback]
    for combination in itertools.product(*options) if options else ():
        # least squares with a weak pull to the fallback for the unconstrained directions
        a = np.vstack([rows for rows, _ in combination] + [1e-3 * np.eye(3)])
        b = np.concatenate([values for _, values in combination] + [1e-3 * fallback])
        hypotheses.append(np.linalg.lstsq(a, b, rcond=None)[0])
    return hypotheses


def _truncated_score(points, rotation, translation, surface, cap) -> float:
    """Mean truncated squared point-to-plane residual over all points: a pose that leaves a
    small feature (a chamfer) off the surface pays the full cap for it, which trimming hides."""
    moved = points @ rotation.T + translation
    # a point farther than the longest nominal edge from every vertex is that far off the
    # surface: it pays the cap without its nearest vertex being searched for (the search for
    # far points, most points of a wrong pose, was 90 % of the alignment's time)
    _, nearest = surface.tree.query(
        moved, distance_upper_bound=surface.reach, workers=query_workers(len(moved))
    )
    found = nearest < len(surface.vertices)
    residual = np.full(len(moved), cap)
    residual[found] = np.einsum(
        "ij,ij->i",
        moved[found] - surface.vertices[nearest[found]],
        surface.normals[nearest[found]],
    )
    return float(np.mean(np.minimum(residual**2, cap**2)))


def _coarse_poses(scan_sheet, nominal_sheet, surface, coarse, cap) -> list:
    """Every (rotation, translation) hypothesis, scored before any ICP, best first."""
    centre_scan = np.asarray(scan_sheet.mesh.vertices, float).mean(axis=0)
    centre_nominal = surface.vertices.mean(axis=0)
    scan = (_planes(scan_sheet.regions), _cylinders(scan_sheet.regions))
    nominal = (_planes(nominal_sheet.regions), _cylinders(nominal_sheet.regions))
    poses = []
    for rotation in rotation_hypotheses(scan_sheet.regions, nominal_sheet.regions):
        fallback = centre_nominal - rotation @ centre_scan
        for translation in translation_hypotheses(rotation, scan, nominal, fallback):
            score = _truncated_score(coarse, rotation, translation, surface, cap)
            poses.append((score, len(poses), rotation, translation))
    poses.sort(key=lambda pose: pose[:2])
    return poses


def align(scan_sheet, nominal_sheet, surface: Surface) -> Alignment:
    """Scan-to-nominal alignment (module docstring)."""
    scan_points = np.asarray(scan_sheet.mesh.vertices, float)
    coarse = _sample(scan_points, COARSE_POINTS)
    cap = float(nominal_sheet.mesh.mean_edge_length)
    poses = _coarse_poses(scan_sheet, nominal_sheet, surface, coarse, cap)
    best = None
    for _, _, rotation, translation in poses[:TRIED_HYPOTHESES]:
        rotation, translation, _ = icp(
            coarse, surface, rotation, translation, iterations=12, keep=COARSE_KEEP
        )
        score = _truncated_score(coarse, rotation, translation, surface, cap)
        if best is None or score < best[0]:
            best = (score, rotation, translation)
    _, rotation, translation = best
    fine = _sample(scan_points, FINE_POINTS)
    rotation, translation, _ = icp(
        fine, surface, rotation, translation, iterations=5, keep=COARSE_KEEP
    )
    rotation, translation, _ = icp(fine, surface, rotation, translation, iterations=15)
    transform = np.eye(4)
    transform[:3, :3], transform[:3, 3] = rotation, translation
    distance, _ = surface.closest(fine @ rotation.T + translation)
    inliers = np.abs(distance) <= TRIM_SIGMAS * max(_robust_sigma(distance), 1e-9)
    rms = float(np.sqrt(np.mean(distance[inliers] ** 2)))
    return Alignment(transform, rms, float(inliers.mean()), len(poses))
