"""Inspection cases from the synthetic parts (issue 11 acceptance), run through
``curvhist.inspect``, printed as JSON with a markdown table.

Each case starts from a part's clean mesh (the nominal) and changes one ground-truth
primitive: ``radius`` (a cylinder's radius +0.05 mm, all its vertices moved radially),
``moved`` (a hole's vertices moved 0.1 mm along the normal of the largest plane parallel to its
axis), ``tilt`` (a plane turned 0.2 deg about its centroid, about the line it shares with its
largest perpendicular neighbour), ``bend`` (a plane dented by a Gaussian bump of 0.1 mm depth,
width 0.15 of its extent, centred on its vertex farthest from its border) or ``none``; then
Gaussian noise along the vertex normals (0.05 and 0.15 mean edge), a random rigid motion and
a crop by a random plane to 60-80 %
of the area (the changed primitive's side kept). The scan is segmented and fitted by the
pipeline like any scan; the nominal too (once per part).

The changed feature is named by ground truth: the diameter of the changed cylinder (a full
turn, not a fillet), the distance of the moved hole to the plane (or axis) it moved away from,
the angle of the tilted plane to the neighbour it turned against, the flatness of the bent
plane. It alone gets a tolerance of ``--factor`` (0.9) x the injected change; every other
feature the ISO 2768 mK default. Per case: the changed feature's decision and deviation, the
other failed features (with their values), the alignment RMS against the injected noise; at
the end a confusion table (``confusion`` in the JSON).

    .venv/bin/python bench/inspect_cases.py [--parts bracket] [--factor 0.9] [--json-out FILE]
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from _common import add_json_out, emit, machine_info, shared_data
from curvhist.inspect import Tolerances, inspect_sheets, measure_part
from curvhist.inspect.tolerances import decide
from curvhist.mesh import Mesh, load

DATA = shared_data("synthetic")
CHANGES = {"radius": 0.05, "moved": 0.1, "tilt": 0.2, "bend": 0.1, "none": 0.0}
#: The changed feature kind and its injected change (diameter = 2 x radius change).
KINDS = {"radius": ("diameter", 0.1), "moved": ("distance", 0.1), "tilt": ("angle", 0.2)}
KINDS["bend"] = ("flatness", 0.1)
NOISE = (0.05, 0.15)
#: Tolerances of the changed feature (shares of the injected change) its decision is given at.
FACTORS = (0.9, 0.75, 0.5)


def _faces_of(labels, primitive_id):
    return np.flatnonzero(labels == primitive_id)


def _vertex_set(faces, chosen_faces):
    return np.unique(faces[chosen_faces].ravel())


def _pick(gt, kind, convex=None, rank=0):
    """The id of the ``rank``-th largest ground-truth primitive of ``kind`` (and convexity)."""
    found = [
        p
        for p in gt["primitives"]
        if p["type"] == kind and (convex is None or p["convex"] == convex)
    ]
    found.sort(key=lambda p: -p["area"])
    return found[min(rank, len(found) - 1)]["id"] if found else None


def _radius(vertices, ids, params, amount):
    axis, point = np.asarray(params["axis"]), np.asarray(params["point"])
    w = vertices[ids] - point
    radial = w - np.outer(w @ axis, axis)
    vertices[ids] += amount * radial / np.linalg.norm(radial, axis=1)[:, None]


def _planes_parallel_to(gt, axis):
    planes = [p for p in gt["primitives"] if p["type"] == "plane"]
    planes = [p for p in planes if abs(np.dot(p["params"]["normal"], axis)) < 0.01]
    planes.sort(key=lambda p: -p["area"])
    return planes


def _angular_coverage(vertices, ids, params) -> float:
    """Share of the full turn around the axis that the cylinder's vertices cover."""
    axis, point = np.asarray(params["axis"]), np.asarray(params["point"])
    w = vertices[ids] - point
    u = np.linalg.svd(np.eye(3) - np.outer(axis, axis))[0][:, 0]
    v = np.cross(axis, u)
    angles = np.arctan2(w @ v, w @ u)
    occupied = np.unique(np.floor((angles + np.pi) / (2 * np.pi) * 36).astype(int))
    return len(occupied) / 36


def _full_cylinder(vertices, faces, labels, gt):
    """The largest convex cylinder covering the whole turn (a shaft or a boss, not a fillet),
    else the largest cylinder."""
    candidates = [p for p in gt["primitives"] if p["type"] == "cylinder"]
    candidates.sort(key=lambda p: (not p["convex"], -p["area"]))
    for p in candidates:
        ids = _vertex_set(faces, _faces_of(labels, p["id"]))
        if _angular_coverage(vertices, ids, p["params"]) > 0.95:
            return p["id"]
    return candidates[0]["id"]


def _coaxial(a, b) -> bool:
    axis = np.asarray(a["params"]["axis"])
    if abs(np.dot(axis, b["params"]["axis"])) < 0.999:
        return False
    w = np.asarray(b["params"]["point"]) - np.asarray(a["params"]["point"])
    return float(np.linalg.norm(w - (w @ axis) * axis)) < 1.0


def _hole(vertices, faces, labels, gt):
    """The largest concave cylinder covering the whole turn and coaxial with no other
    cylinder (a bolt hole, not the bore of a turned part, whose move would shift every
    coaxiality, nor a partial round, which a drawing dimensions by its radius only and the
    sheet measures as a blend: the bracket's "hole" was one, its move measured by nothing)."""
    cylinders = [p for p in gt["primitives"] if p["type"] == "cylinder"]
    holes = sorted((p for p in cylinders if not p["convex"]), key=lambda p: -p["area"])

    def full_turn(p):
        ids = _vertex_set(faces, _faces_of(labels, p["id"]))
        return _angular_coverage(vertices, ids, p["params"]) > 0.95

    for wanted in (full_turn, lambda p: True):
        for hole in holes:
            alone = not any(_coaxial(hole, p) for p in cylinders if p["id"] != hole["id"])
            if alone and wanted(hole):
                return hole["id"]
    return holes[0]["id"]


def _away_from_parallel_axis(gt, pid):
    """Across the hole's axis, away from the largest other cylinder with a parallel axis (a
    bolt hole moved radially), so that the axis-to-axis distance changes by the full amount."""
    hole = gt["primitives"][pid]["params"]
    axis, point = np.asarray(hole["axis"]), np.asarray(hole["point"])
    others = [
        p
        for p in gt["primitives"]
        if p["type"] == "cylinder"
        and p["id"] != pid
        and abs(np.dot(p["params"]["axis"], axis)) > 0.999
    ]
    others.sort(key=lambda p: -p["area"])
    for other in others:
        w = point - np.asarray(other["params"]["point"])
        w -= (w @ axis) * axis
        if np.linalg.norm(w) > 1.0:  # not coaxial
            return w / np.linalg.norm(w), other["id"]
    return np.linalg.svd(np.eye(3) - np.outer(axis, axis))[0][:, 0], None


def _tilt(vertices, ids, gt, primitive, amount_deg, full_turn=None):
    """Turn the plane about the line it shares with its largest perpendicular neighbour;
    returns that neighbour's id (their angle changes by ``amount_deg``). On a turned part
    the neighbour is an axis (``full_turn``, when given, filters them: a chamfer's cone is
    a blend, whose angle no drawing gives)."""
    normal = np.asarray(primitive["params"]["normal"])
    neighbours = [gt["primitives"][k] for k in primitive["neighbors"]]
    perpendicular = [
        p
        for p in neighbours
        if p["type"] == "plane" and abs(np.dot(p["params"]["normal"], normal)) < 0.01
    ]
    perpendicular.sort(key=lambda p: -p["area"])
    partner = perpendicular[0]["id"] if perpendicular else None
    line = np.cross(normal, perpendicular[0]["params"]["normal"]) if perpendicular else None
    if line is None:  # a turned part: the plane's angle to the neighbouring axis changes
        axes = [
            p
            for p in neighbours
            if p["type"] in ("cylinder", "cone")
            and abs(np.dot(p["params"]["axis"], normal)) > 0.99
            and (full_turn is None or full_turn(p))
        ]
        axes.sort(key=lambda p: -p["area"])
        partner = axes[0]["id"] if axes else None
        line = np.linalg.svd(np.eye(3) - np.outer(normal, normal))[0][:, 0]
    line /= np.linalg.norm(line)
    centre = vertices[ids].mean(axis=0)
    angle = math.radians(amount_deg)
    cross = np.array([[0, -line[2], line[1]], [line[2], 0, -line[0]], [-line[1], line[0], 0]])
    rotation = np.eye(3) + math.sin(angle) * cross + (1 - math.cos(angle)) * cross @ cross
    vertices[ids] = (vertices[ids] - centre) @ rotation.T + centre
    return partner


def _bend(vertices, ids, params, amount, border):
    """Dent the plane's vertices ``ids`` by a Gaussian bump centred on the vertex farthest
    from the face's ``border`` vertices (the centroid of an annular face lies in its hole:
    the dent then fell mostly outside the face, measured 0.014 mm for 0.1)."""
    from scipy.spatial import cKDTree

    normal = np.asarray(params["normal"])
    points = vertices[ids]
    clearance, _ = cKDTree(vertices[border]).query(points)
    centre = points[int(np.argmax(clearance))]
    flat = points - centre - np.outer((points - centre) @ normal, normal)
    width = 0.15 * float(np.linalg.norm(np.ptp(flat, axis=0)))
    depth = amount * np.exp(-np.sum(flat**2, axis=1) / width**2)
    vertices[ids] -= np.outer(depth, normal)


def _tilted(vertices, faces, labels, gt, amount):
    """The third largest plane tilted against its perpendicular neighbour; on a turned part
    with no full-turn cylinder beside it (the flange's hub top meets a chamfer and a fillet
    only: its tilt was measured by nothing), the next plane by area that has one."""

    def full_turn(p):
        ids = _vertex_set(faces, _faces_of(labels, p["id"]))
        return p["type"] == "cylinder" and _angular_coverage(vertices, ids, p["params"]) > 0.95

    planes = sorted((p for p in gt["primitives"] if p["type"] == "plane"), key=lambda p: -p["area"])
    order = [2, 1, 0] + list(range(3, len(planes)))
    for rank in [r for r in order if r < len(planes)]:
        plane = planes[rank]
        trial = vertices.copy()
        ids = _vertex_set(faces, _faces_of(labels, plane["id"]))
        partner = _tilt(trial, ids, gt, plane, amount, full_turn)
        if partner is not None:
            return trial, plane["id"], partner
    pid = _pick(gt, "plane", rank=2)
    ids = _vertex_set(faces, _faces_of(labels, pid))
    return vertices, pid, _tilt(vertices, ids, gt, gt["primitives"][pid], amount)


def change_part(vertices, faces, labels, gt, change):
    """Apply one change; returns the vertices, the changed primitive id and the partner
    primitive id of the changed relation (None for a size or form change)."""
    vertices = vertices.copy()
    if change == "none":
        return vertices, None, None
    amount = CHANGES[change]
    if change == "radius":
        pid = _full_cylinder(vertices, faces, labels, gt)
        _radius(
            vertices,
            _vertex_set(faces, _faces_of(labels, pid)),
            gt["primitives"][pid]["params"],
            amount,
        )
        return vertices, pid, None
    if change == "moved":
        pid = _hole(vertices, faces, labels, gt)
        axis = np.asarray(gt["primitives"][pid]["params"]["axis"])
        planes = _planes_parallel_to(gt, axis)
        if planes:  # moved along a plane's normal: its axis-to-plane distance changes
            direction, partner = np.asarray(planes[0]["params"]["normal"]), planes[0]["id"]
        else:
            direction, partner = _away_from_parallel_axis(gt, pid)
        vertices[_vertex_set(faces, _faces_of(labels, pid))] += amount * direction
        return vertices, pid, partner
    if change == "tilt":
        return _tilted(vertices, faces, labels, gt, amount)
    pid = _pick(gt, "plane", rank=1)
    ids = _vertex_set(faces, _faces_of(labels, pid))
    others = _vertex_set(faces, np.flatnonzero(labels != pid))
    border = np.intersect1d(ids, others)
    _bend(vertices, ids, gt["primitives"][pid]["params"], amount, border)
    return vertices, pid, None


def noisy(vertices, faces, sigma, generator):
    normals = Mesh(vertices, faces).vertex_normals()
    return vertices + normals * generator.normal(0, sigma, (len(vertices), 1))


def crop(vertices, faces, keep_faces_of, generator):
    """Faces on one side of a random plane, 60-80 % of the area, the side holding at least
    90 % of each face set of ``keep_faces_of`` (a list, when given; 50 random planes tried)."""
    share = generator.uniform(0.6, 0.8)
    direction = generator.normal(size=3)
    direction /= np.linalg.norm(direction)
    centroids = vertices[faces].mean(axis=1)
    areas = 0.5 * np.linalg.norm(
        np.cross(
            vertices[faces[:, 1]] - vertices[faces[:, 0]],
            vertices[faces[:, 2]] - vertices[faces[:, 0]],
        ),
        axis=1,
    )
    if keep_faces_of is not None and len(keep_faces_of):
        best = (-1.0, direction)
        for _ in range(50):  # a direction whose kept side holds the changed faces
            height = centroids @ direction
            order = np.argsort(height)
            cut = height[order][np.searchsorted(np.cumsum(areas[order]) / areas.sum(), share)]
            if np.median(height[np.concatenate(keep_faces_of)]) > cut:
                direction = -direction
                height = -height
                order = np.argsort(height)
                cut = height[order][np.searchsorted(np.cumsum(areas[order]) / areas.sum(), share)]
            held = min(np.mean(height[f] <= cut) for f in keep_faces_of)
            best = max(best, (held, direction), key=lambda b: b[0])
            if held >= 0.9:
                break
            direction = generator.normal(size=3)
            direction /= np.linalg.norm(direction)
        # none of 50 held 90 % of every set: the one that held most (the last random one
        # drawn had cut the bracket's moved hole down to 4 of its 546 faces)
        direction = best[1]
    height = centroids @ direction
    order = np.argsort(height)
    cut = height[order][np.searchsorted(np.cumsum(areas[order]) / areas.sum(), share)]
    kept = np.flatnonzero(height <= cut)
    used = np.unique(faces[kept])
    remap = np.full(len(vertices), -1)
    remap[used] = np.arange(len(used))
    return vertices[used], remap[faces[kept]], kept, float(areas[kept].sum() / areas.sum())


def rigid_motion(vertices, generator):
    q, _ = np.linalg.qr(generator.normal(size=(3, 3)))
    q *= np.sign(np.linalg.det(q))
    return vertices @ q.T + generator.uniform(-100, 100, 3)


def nominal_region_of(nominal_sheet, labels, pid):
    """The nominal region holding most faces of ground-truth primitive ``pid``."""
    held = nominal_sheet.labels[labels == pid]
    held = held[held >= 0]
    return int(np.bincount(held).argmax()) if len(held) else None


def target_feature(nominal_sheet, labels, kind, pid, partner):
    """The nominal feature the change defines: ``kind`` on the changed primitive's region
    (and on its partner's for a relation), by ground truth, not by the largest deviation."""
    from curvhist.inspect.sheet import feature_id

    if kind is None:
        return None
    wanted = {nominal_region_of(nominal_sheet, labels, pid)}
    if partner is not None:
        wanted.add(nominal_region_of(nominal_sheet, labels, partner))
    for feature in nominal_sheet.features:
        regions = [r.label for r in feature["region_measures"]]
        if feature["kind"] == kind and set(regions) == wanted:
            return feature_id(kind, regions, prefix="N")
    return None


def run_case(part, nominal_mesh, nominal_sheet, gt, labels, change, noise, seed, factor):
    generator = np.random.default_rng(seed)
    vertices, faces = np.asarray(nominal_mesh.vertices), np.asarray(nominal_mesh.faces)
    changed, pid, partner = change_part(vertices, faces, labels, gt, change)
    sigma = noise * gt["mesh"]["mean_edge_length"]
    changed = noisy(changed, faces, sigma, generator)
    # the crop keeps the changed primitive and its partner (the relation must stay measurable)
    keep_faces = [_faces_of(labels, k) for k in (pid, partner) if k is not None] or None
    cropped, cropped_faces, _, share = crop(changed, faces, keep_faces, generator)
    scan = Mesh(rigid_motion(cropped, generator), cropped_faces)
    kind, injected = KINDS.get(change, (None, 0.0))
    target = target_feature(nominal_sheet, labels, kind, pid, partner)
    # Only the changed feature gets a tolerance under the change; all others the defaults.
    tolerances = Tolerances({"features": {target: factor * injected}} if target else {})
    start = time.perf_counter()
    document = inspect_sheets(measure_part(scan), nominal_sheet, tolerances)
    seconds = time.perf_counter() - start
    case = {"part": part, "change": change, "noise": noise, "crop_share": round(share, 3)}
    changed_region = nominal_region_of(nominal_sheet, labels, pid) if pid is not None else None
    return case | summarise(document, target, injected, sigma, seconds, changed_region)


def _row_detail(row) -> dict:
    keys = ("id", "nominal", "measured", "deviation", "U", "tolerance", "decision", "length")
    return {k: row.get(k) for k in keys}


def _beyond(row, tolerance=None) -> bool:
    """Is the measured value itself beyond the tolerance (simple acceptance, ILAC-G8: no
    guard band; not the verdict, which is ISO 14253-1's, see :func:`decide`)?"""
    from curvhist.inspect.tolerances import SIDES

    tolerance = row["tolerance"] if tolerance is None else tolerance
    if tolerance is None or row["deviation"] is None:
        return False
    value = abs(row["deviation"]) if SIDES[row["kind"]] == "size" else row["deviation"]
    return value > tolerance


def summarise(document, target, injected, sigma, seconds, changed_region=None):
    """One case's figures. Failures of other features on the changed region (a tilted face's
    parallelism) are the change's consequences; failures elsewhere are false."""
    rows = document["features"]
    failed = [r for r in rows if r["decision"] == "fail"]
    on_changed = [r for r in failed if r["id"] != target and changed_region in r["nominal_regions"]]
    hit = next((r for r in rows if r["id"] == target), None)
    return {
        "alignment_rms": document["alignment"]["rms"],
        "noise_sigma": sigma,
        "rms_over_sigma": document["alignment"]["rms"] / sigma,
        "changed_feature": target,
        "changed_found": hit is not None,
        "changed_decision": hit["decision"] if hit else None,
        "measured_deviation": abs(hit["deviation"]) if hit else None,
        "injected": injected,
        "deviation_error_share": abs(abs(hit["deviation"]) - injected) / injected
        if hit and injected
        else None,
        "U": hit["U"] if hit else None,
        "U_terms": hit.get("U_terms") if hit else None,
        "tolerance": hit["tolerance"] if hit else None,
        # the decision the same measurement gets at other tolerances (ISO 14253-1 proves a
        # failure only when |deviation| - U exceeds the tolerance)
        "decision_at": {
            str(f): hit["decision"]
            if hit["decision"].startswith("not judged")
            else decide(hit["kind"], hit["deviation"], hit["U"], f * injected)
            for f in FACTORS
        }
        if hit
        else None,
        "beyond_at": {str(f): _beyond(hit, f * injected) for f in FACTORS}
        if hit and not hit["decision"].startswith("not judged")
        else None,
        "other_beyond": [
            r["id"]
            for r in rows
            if r["id"] != target
            and r["decision"] in ("pass", "fail", "undecided")
            and changed_region not in r["nominal_regions"]
            and _beyond(r)
        ],
        "failed": [r["id"] for r in failed],
        "consequence_failed": [r["id"] for r in on_changed],
        "other_failed": [
            _row_detail(r) for r in failed if r["id"] != target and r not in on_changed
        ],
        "other_undecided": sum(r["decision"] == "undecided" and r["id"] != target for r in rows),
        "other_judged": sum(
            r["decision"] in ("pass", "fail", "undecided")
            and r["id"] != target
            and r not in on_changed
            for r in rows
        ),
        "other_not_judged": sum(r["decision"].startswith("not judged") for r in rows),
        "only_changed_fails": [r["id"] for r in failed if r not in on_changed]
        == ([target] if target else []),
        "missing": len(document["missing"]),
        "extra": len(document["extra"]),
        "seconds": seconds,
    }


def confusion(results) -> dict:
    """Decision counts of the changed features (changed cases) and of every other feature
    (all cases), and the part verdicts: changed parts with the changed feature the only
    failure, unchanged parts with no failure."""
    changed = [r for r in results if r["change"] != "none"]
    table = {"changed feature": {}, "other features": {}}
    for r in changed:
        key = r["changed_decision"] or "not measured"
        table["changed feature"][key] = table["changed feature"].get(key, 0) + 1
    for factor in FACTORS:
        counts = table.setdefault(f"changed feature at {factor} x change", {})
        for r in changed:
            key = (r["decision_at"] or {}).get(str(factor), "not measured")
            counts[key] = counts.get(key, 0) + 1
    for factor in FACTORS:  # the measured values alone (no guard band), not the verdict
        table[f"changed feature beyond {factor} x change as measured, nothing else beyond"] = sum(
            bool((r.get("beyond_at") or {}).get(str(factor))) and not r.get("other_beyond", [1])
            for r in changed
        )
    others = table["other features"]
    for r in results:  # every feature but the changed one and its region's consequences
        fails = len(r["other_failed"])
        others["fail"] = others.get("fail", 0) + fails
        others["undecided"] = others.get("undecided", 0) + r["other_undecided"]
        others["pass"] = others.get("pass", 0) + r["other_judged"] - fails - r["other_undecided"]
    unchanged = [r for r in results if r["change"] == "none"]
    return table | {
        "changed cases": len(changed),
        "changed feature fails": sum(r["changed_decision"] == "fail" for r in changed),
        "changed feature fails alone": sum(
            r["changed_decision"] == "fail" and r["only_changed_fails"] for r in changed
        ),
        "deviation within 20 %": sum(
            r["deviation_error_share"] is not None and r["deviation_error_share"] <= 0.2
            for r in changed
        ),
        "consequence failures (other features of the changed region)": sum(
            len(r.get("consequence_failed", [])) for r in changed
        ),
        "unchanged cases": len(unchanged),
        "unchanged cases with no failure": sum(not r["failed"] for r in unchanged),
        "uncertainty check": uncertainty_check(results),
    }


def uncertainty_check(results) -> dict:
    """Is U honest? z = (|deviation| - injected) / u of each measured changed feature (u = U /
    2) should be standard normal: median |z| 0.674, |z| > 2 in 4.6 % of cases. Larger: U
    understates the error; smaller: U is inflated. Sizes, positions and angles apart from
    form errors (flatness)."""
    groups: dict[str, list[float]] = {"size, position, angle": [], "form": []}
    for r in results:
        if r["change"] == "none" or r.get("measured_deviation") is None or not r.get("U"):
            continue
        z = (abs(r["measured_deviation"]) - r["injected"]) / (0.5 * r["U"])
        groups["form" if r["change"] == "bend" else "size, position, angle"].append(z)
    return {
        name: {
            "cases": len(values),
            "median |z|": float(np.median(np.abs(values))) if values else None,
            "share |z| > 2": float(np.mean(np.abs(values) > 2)) if values else None,
        }
        for name, values in groups.items()
    }


def _regions_of(feature_id: str) -> list[int]:
    return [int(part[1:]) for part in feature_id.split(":", 1)[1].split("-")]


def rescore(paths) -> dict:
    """The confusion table of earlier runs' JSON files (pooled), failures split into the
    change's consequences and false ones as :func:`summarise` does (runs from before that
    split; the changed region is found again from the nominal's segmentation)."""
    cases = [c for path in paths for c in json.loads(Path(path).read_text())["cases"]]
    regions = {}
    for part in sorted({c["part"] for c in cases}):
        gt = json.loads((DATA / f"{part}.gt.json").read_text())
        labels = np.load(DATA / f"{part}.labels.npy")
        mesh = load(DATA / f"{part}.ply")
        sheet = measure_part(mesh)
        for change in CHANGES:
            _, pid, _ = change_part(np.asarray(mesh.vertices), mesh.faces, labels, gt, change)
            regions[part, change] = None if pid is None else nominal_region_of(sheet, labels, pid)
    for c in cases:
        changed = regions[c["part"], c["change"]]
        others = [f for f in c["failed"] if f != c["changed_feature"]]
        consequences = [f for f in others if changed in _regions_of(f)]
        c["consequence_failed"] = consequences
        c["other_failed"] = [row for row in c["other_failed"] if row["id"] not in consequences]
        c["only_changed_fails"] = [f for f in c["failed"] if f not in consequences] == (
            [c["changed_feature"]] if c["changed_feature"] else []
        )
    return {"confusion": confusion(cases), "cases": cases}


def markdown(results) -> str:
    lines = [
        "| part | change | noise | crop | align rms / sigma | changed feature | decision "
        "| deviation (injected) | U | other fails |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        deviation = (
            "-"
            if r["measured_deviation"] is None
            else f"{r['measured_deviation']:.3f} ({r['injected']})"
        )
        others = [f for f in r["failed"] if f != r["changed_feature"]]
        lines.append(
            f"| {r['part']} | {r['change']} | {r['noise']} | {r['crop_share']:.2f} | "
            f"{r['rms_over_sigma']:.3f} | {r['changed_feature']} | {r['changed_decision']} | "
            f"{deviation} | {'-' if r['U'] is None else format(r['U'], '.3f')} | {len(others)} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--parts", nargs="+", default=["bracket", "flange", "pocket_block", "stepped_shaft"]
    )
    parser.add_argument("--changes", nargs="+", default=list(CHANGES))
    parser.add_argument("--markdown", type=str, help="also write the table here")
    parser.add_argument(
        "--factor",
        type=float,
        default=0.9,
        help="tolerance of the changed feature as a share of the injected change",
    )
    parser.add_argument(
        "--first-case",
        type=int,
        default=0,
        help="number of the first case (its seed; to split a run over processes: "
        "--parts pocket_block stepped_shaft --first-case 20 gives the cases of the full run)",
    )
    parser.add_argument(
        "--rescore", nargs="+", metavar="JSON", help="only pool and rescore these runs' JSON"
    )
    add_json_out(parser)
    args = parser.parse_args()
    if not DATA.is_dir():
        raise SystemExit(f"synthetic data not found: {DATA}")
    if args.rescore:
        pooled = rescore(args.rescore)
        if args.markdown:
            Path(args.markdown).write_text(markdown(pooled["cases"]) + "\n")
        emit(pooled, args.json_out)
        return
    results = []
    for part in args.parts:
        gt = json.loads((DATA / f"{part}.gt.json").read_text())
        labels = np.load(DATA / f"{part}.labels.npy")
        nominal_mesh = load(DATA / f"{part}.ply")
        nominal_sheet = measure_part(nominal_mesh, nominal=True)
        for c, change in enumerate(args.changes):
            for n, noise in enumerate(NOISE):
                seed = 1000 * (args.first_case + len(results)) + 10 * c + n
                results.append(
                    run_case(
                        part,
                        nominal_mesh,
                        nominal_sheet,
                        gt,
                        labels,
                        change,
                        noise,
                        seed,
                        args.factor,
                    )
                )
                print(markdown(results[-1:]).splitlines()[-1], flush=True)
                for row in results[-1]["other_failed"]:
                    print("    other fail", json.dumps(row), flush=True)
    table = markdown(results)
    if args.markdown:
        Path(args.markdown).write_text(table + "\n")
    summary = confusion(results)
    print(json.dumps(summary), flush=True)
    emit(
        {"machine": machine_info(), "factor": args.factor, "confusion": summary, "cases": results}
        | {"table": table},
        args.json_out,
    )


if __name__ == "__main__":
    main()
