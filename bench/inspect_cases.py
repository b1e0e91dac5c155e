"""Inspection cases from the synthetic parts (issue 11 acceptance), run through
``curvhist.inspect``, printed as JSON with a markdown table.

Each case starts from a part's clean mesh (the nominal) and changes one ground-truth
primitive: ``radius`` (a cylinder's radius +0.05 mm, all its vertices moved radially),
``moved`` (a hole's vertices moved 0.1 mm along the normal of the largest plane parallel to its
axis), ``tilt`` (a plane turned 0.2 deg about its centroid, about the line it shares with its
largest perpendicular neighbour), ``bend`` (a plane dented by a Gaussian bump of 0.1 mm depth,
width 0.15 of its extent, centred on it) or ``none``; then Gaussian noise along the vertex
normals (0.05 and 0.15 mean edge), a random rigid motion and a crop by a random plane to 60-80 %
of the area (the changed primitive's side kept). The scan is segmented and fitted by the
pipeline like any scan; the nominal too (once per part).

Tolerances: the changed kind (diameter, distance, angle, flatness) gets 0.9 x the injected
change, every other feature the ISO 2768 mK default. Per case: the failed features, whether
the changed feature fails and is the only kind that does, its deviation against the injected
one, the alignment RMS against the injected noise.

    .venv/bin/python bench/inspect_cases.py [--parts bracket flange] [--json-out FILE]
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from _common import add_json_out, emit, machine_info, shared_data
from curvhist.inspect import Tolerances, inspect_sheets, measure_part
from curvhist.mesh import Mesh, load

DATA = shared_data("synthetic")
CHANGES = {"radius": 0.05, "moved": 0.1, "tilt": 0.2, "bend": 0.1, "none": 0.0}
#: The changed feature kind and its injected change (diameter = 2 x radius change).
KINDS = {"radius": ("diameter", 0.1), "moved": ("distance", 0.1), "tilt": ("angle", 0.2)}
KINDS["bend"] = ("flatness", 0.1)
NOISE = (0.05, 0.15)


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


def _plane_normals_parallel_to(gt, axis):
    planes = [p for p in gt["primitives"] if p["type"] == "plane"]
    planes = [p for p in planes if abs(np.dot(p["params"]["normal"], axis)) < 0.01]
    planes.sort(key=lambda p: -p["area"])
    return [np.asarray(p["params"]["normal"]) for p in planes]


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
            return w / np.linalg.norm(w)
    return np.linalg.svd(np.eye(3) - np.outer(axis, axis))[0][:, 0]


def _tilt(vertices, ids, gt, primitive, amount_deg):
    normal = np.asarray(primitive["params"]["normal"])
    neighbours = [gt["primitives"][k] for k in primitive["neighbors"]]
    perpendicular = [
        p
        for p in neighbours
        if p["type"] == "plane" and abs(np.dot(p["params"]["normal"], normal)) < 0.01
    ]
    perpendicular.sort(key=lambda p: -p["area"])
    line = np.cross(normal, perpendicular[0]["params"]["normal"]) if perpendicular else None
    if line is None:
        line = np.linalg.svd(np.eye(3) - np.outer(normal, normal))[0][:, 0]
    line /= np.linalg.norm(line)
    centre = vertices[ids].mean(axis=0)
    angle = math.radians(amount_deg)
    cross = np.array([[0, -line[2], line[1]], [line[2], 0, -line[0]], [-line[1], line[0], 0]])
    rotation = np.eye(3) + math.sin(angle) * cross + (1 - math.cos(angle)) * cross @ cross
    vertices[ids] = (vertices[ids] - centre) @ rotation.T + centre


def _bend(vertices, ids, params, amount):
    normal = np.asarray(params["normal"])
    points = vertices[ids]
    centre = points.mean(axis=0)
    flat = points - centre - np.outer((points - centre) @ normal, normal)
    width = 0.15 * float(np.linalg.norm(np.ptp(flat, axis=0)))
    depth = amount * np.exp(-np.sum(flat**2, axis=1) / width**2)
    vertices[ids] -= np.outer(depth, normal)


def change_part(vertices, faces, labels, gt, change):
    """Apply one change; returns the changed primitive id and a description."""
    vertices = vertices.copy()
    if change == "none":
        return vertices, None, {}
    amount = CHANGES[change]
    if change == "radius":
        pid = _pick(gt, "cylinder", convex=True)
        pid = pid if pid is not None else _pick(gt, "cylinder")
        _radius(
            vertices,
            _vertex_set(faces, _faces_of(labels, pid)),
            gt["primitives"][pid]["params"],
            amount,
        )
        return vertices, pid, {}
    if change == "moved":
        pid = _pick(gt, "cylinder", convex=False)
        axis = np.asarray(gt["primitives"][pid]["params"]["axis"])
        planes = _plane_normals_parallel_to(gt, axis)
        direction = planes[0] if planes else _away_from_parallel_axis(gt, pid)
        vertices[_vertex_set(faces, _faces_of(labels, pid))] += amount * direction
        return vertices, pid, {"direction": direction.tolist()}
    rank = 2 if change == "tilt" else 1
    pid = _pick(gt, "plane", rank=rank)
    ids = _vertex_set(faces, _faces_of(labels, pid))
    if change == "tilt":
        _tilt(vertices, ids, gt, gt["primitives"][pid], amount)
    else:
        _bend(vertices, ids, gt["primitives"][pid]["params"], amount)
    return vertices, pid, {}


def noisy(vertices, faces, sigma, generator):
    normals = Mesh(vertices, faces).vertex_normals()
    return vertices + normals * generator.normal(0, sigma, (len(vertices), 1))


def crop(vertices, faces, keep_faces_of, generator):
    """Faces on one side of a random plane, 60-80 % of the area, the side holding the faces
    ``keep_faces_of`` (when given)."""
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
        height = centroids @ direction
        order = np.argsort(height)
        cut = height[order][np.searchsorted(np.cumsum(areas[order]) / areas.sum(), share)]
        if np.median(height[keep_faces_of]) > cut:
            direction = -direction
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


def run_case(part, nominal_mesh, nominal_sheet, gt, labels, change, noise, seed):
    generator = np.random.default_rng(seed)
    vertices, faces = np.asarray(nominal_mesh.vertices), np.asarray(nominal_mesh.faces)
    changed, pid, _ = change_part(vertices, faces, labels, gt, change)
    sigma = noise * gt["mesh"]["mean_edge_length"]
    changed = noisy(changed, faces, sigma, generator)
    keep_faces = _faces_of(labels, pid) if pid is not None else None
    cropped, cropped_faces, _, share = crop(changed, faces, keep_faces, generator)
    scan = Mesh(rigid_motion(cropped, generator), cropped_faces)
    kind, injected = KINDS.get(change, (None, 0.0))
    tolerances = Tolerances({"kinds": {kind: 0.9 * injected}} if kind else {})
    start = time.perf_counter()
    document = inspect_sheets(measure_part(scan), nominal_sheet, tolerances)
    seconds = time.perf_counter() - start
    region = nominal_region_of(nominal_sheet, labels, pid) if pid is not None else None
    return summarise(document, change, kind, injected, region, sigma, share, seconds, part, noise)


def summarise(document, change, kind, injected, region, sigma, share, seconds, part, noise):
    rows = document["features"]
    failed = [r for r in rows if r["decision"] == "fail"]
    target = [r for r in rows if r["kind"] == kind and region in r["nominal_regions"]]
    if change == "tilt" or change == "moved":  # the relation changed most is the one
        target.sort(key=lambda r: -abs(r["deviation"]))
    hit = target[0] if target else None
    return {
        "part": part,
        "change": change,
        "noise": noise,
        "crop_share": round(share, 3),
        "alignment_rms": document["alignment"]["rms"],
        "noise_sigma": sigma,
        "rms_over_sigma": document["alignment"]["rms"] / sigma,
        "changed_feature": hit["id"] if hit else None,
        "changed_decision": hit["decision"] if hit else None,
        "measured_deviation": abs(hit["deviation"]) if hit else None,
        "injected": injected,
        "deviation_error_share": abs(abs(hit["deviation"]) - injected) / injected
        if hit and injected
        else None,
        "U": hit["U"] if hit else None,
        "failed": [r["id"] for r in failed],
        "only_changed_kind_fails": bool(failed)
        and all(r["kind"] == kind and region in r["nominal_regions"] for r in failed)
        if kind
        else not failed,
        "missing": len(document["missing"]),
        "extra": len(document["extra"]),
        "seconds": seconds,
    }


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
    add_json_out(parser)
    args = parser.parse_args()
    if not DATA.is_dir():
        raise SystemExit(f"synthetic data not found: {DATA}")
    results = []
    for part in args.parts:
        gt = json.loads((DATA / f"{part}.gt.json").read_text())
        labels = np.load(DATA / f"{part}.labels.npy")
        nominal_mesh = load(DATA / f"{part}.ply")
        nominal_sheet = measure_part(nominal_mesh)
        for c, change in enumerate(args.changes):
            for n, noise in enumerate(NOISE):
                seed = 1000 * len(results) + 10 * c + n
                results.append(
                    run_case(part, nominal_mesh, nominal_sheet, gt, labels, change, noise, seed)
                )
                print(markdown(results[-1:]).splitlines()[-1], flush=True)
    table = markdown(results)
    if args.markdown:
        from pathlib import Path

        Path(args.markdown).write_text(table + "\n")
    emit({"machine": machine_info(), "cases": results, "table": table}, args.json_out)


if __name__ == "__main__":
    main()
