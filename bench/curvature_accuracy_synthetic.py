"""Accuracy of curvhist's principal curvatures on CAD parts with exact ground truth.

The measurement behind the curvature defaults (``rings``, ``normals``). It uses the synthetic
parts of ``/work/shared/data/synthetic`` (see its README.md): every part (bracket, flange,
pocket_block, stepped_shaft) and noise variant (noise0.0, 0.05, 0.15, 0.3 and the striped
0.15s). Meshes are read with ``curvhist.load``; the files need no repair, so vertex and face
order are kept and the per-face labels (``NAME.labels.npy``) line up.

Ground truth per vertex, from the primitive of its faces (merged into the README's groups) and
the clean mesh position (noise moves vertices along the normal, so the clean vertex is the foot
point of the noisy one):

* plane 0, 0; sphere 1/R, 1/R; cylinder 0, 1/R;
* cone 0 and cos(half_angle) / rho, rho = distance of the point to the axis (Meusnier: the
  parallel circle has curvature 1/rho and its principal normal makes the angle half_angle with
  the surface normal);
* torus 1/r around the tube and cos(theta) / (R + r cos(theta)) around the axis, where
  cos(theta) is the radial component of the tube normal (negative on the inner side).

Signs follow the outward normals, convex positive: each curved primitive's sign is taken from
the clean mesh's own (area-weighted) vertex normals, and is compared with the primitive's
``convex`` flag (disagreements are listed in the output). Only vertices whose incident faces
all belong to one primitive are used, and of those only vertices at least ``--min-rings`` (2)
graph rings away from any vertex that touches another primitive; the stricter ``interior``
selection (at least 5 rings away, beyond the support of a 4-ring estimate) is reported too.

Estimates: ``curvhist.curvature(mesh, rings=1, normals=w)`` for w in max, angle, area; then
rings 2, 3, 4 with the weighting that is best at rings 1 (lowest 90th-percentile error over
all vertices, averaged over kmin, kmax and the five variants) unless ``--weighting`` is given.

Errors: ``|k_est - k_true| x e / h`` with e the mean edge length of the mesh analysed (as in
``Curvature.normalized``) and h = 0.01 the histogram kernel width; median and 90th percentile
per primitive type, over curved types and over all vertices. Cylinder bias: median of
``(k_est - k_true) / k_true`` of the curved principal curvature (kmax on convex cylinders, kmin
on concave ones, where kmax is 0).

Run (JSON to stdout, markdown tables to stderr)::

    .venv/bin/python bench/curvature_accuracy_synthetic.py \\
        --json-out bench/results/curvature_accuracy_synthetic.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from _common import add_json_out, emit, shared_data
from curvhist.primitive_types import PRIMITIVE_TYPES

DEFAULT_DATA = shared_data("synthetic")
VARIANTS = ("noise0.0", "noise0.05", "noise0.15", "noise0.3", "noise0.15s")
WEIGHTINGS = ("max", "angle", "area")
TYPES = PRIMITIVE_TYPES[:-1]  # every type but "other"
H = 0.01  # histogram kernel width, normalized curvature units
INTERIOR_RINGS = 5


# ---- mesh helpers (numpy, independent of curvhist) ----------------------------------------


def unique_edges(faces: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    edges = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    keys = np.unique(edges[:, 0] * np.int64(n) + edges[:, 1])
    return np.divmod(keys, np.int64(n))


def area_weighted_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    corners = vertices[faces]
    cross = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    normals = np.zeros_like(vertices)
    for corner in range(3):
        np.add.at(normals, faces[:, corner], cross)
    return normals / np.linalg.norm(normals, axis=1, keepdims=True)


def ring_distance(faces: np.ndarray, n: int, sources: np.ndarray, max_rings: int) -> np.ndarray:
    """Graph distance (in edges) of every vertex to the nearest source, capped at max+1."""
    a, b = unique_edges(faces, n)
    distance = np.full(n, max_rings + 1, np.int64)
    distance[sources] = 0
    frontier = sources.copy()
    for ring in range(1, max_rings + 1):
        reached = np.zeros(n, bool)
        reached[b[frontier[a]]] = True
        reached[a[frontier[b]]] = True
        frontier = reached & (distance > ring)
        distance[frontier] = ring
    return distance


def _unit(vectors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    length = np.linalg.norm(vectors, axis=1)
    return vectors / length[:, None], length


def _radial(points: np.ndarray, origin, axis) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    offset = points - np.asarray(origin, float)
    height = offset @ axis
    direction, rho = _unit(offset - height[:, None] * axis)
    return direction, rho, height


# ---- ground truth ---------------------------------------------------------------------------


def primitive_truth(kind: str, params: dict, points: np.ndarray, normals: np.ndarray):
    """Exact principal curvatures of ``points`` on a primitive, signed by ``normals``.

    Returns ``(kmin, kmax, sign, residual, curved)``: ``sign`` is +1 when the mesh normals point
    away from the centre / axis / tube centre (convex), ``residual`` the largest distance of the
    points to the surface (a check of the parameters), ``curved`` the signed curvature of a
    cylinder's curved direction (else None).
    """
    zeros = np.zeros(len(points))
    if kind == "plane":
        normal = np.asarray(params["normal"], float)
        residual = np.abs(points @ normal - params["offset"]).max()
        return zeros, zeros, 1.0, float(residual), None
    if kind == "sphere":
        direction, distance = _unit(points - np.asarray(params["center"], float))
        sign = _sign(normals, direction)
        k = np.full(len(points), sign / params["radius"])
        return k, k, sign, float(np.abs(distance - params["radius"]).max()), None
    if kind == "cylinder":
        direction, rho, _ = _radial(points, params["point"], params["axis"])
        sign = _sign(normals, direction)
        k = np.full(len(points), sign / params["radius"])
        residual = float(np.abs(rho - params["radius"]).max())
        return np.minimum(zeros, k), np.maximum(zeros, k), sign, residual, k
    if kind == "cone":
        direction, rho, height = _radial(points, params["apex"], params["axis"])
        alpha = params["half_angle"]
        sign = _sign(normals, direction)
        k = sign * np.cos(alpha) / rho
        # distance to the cone surface: the offset from the generator line in the (h, rho) plane
        residual = float(np.abs(rho * np.cos(alpha) - height * np.sin(alpha)).max())
        return np.minimum(zeros, k), np.maximum(zeros, k), sign, residual, None
    if kind == "torus":
        direction, rho, _ = _radial(points, params["center"], params["axis"])
        tube_centre = np.asarray(params["center"], float) + params["major_radius"] * direction
        tube_normal, tube_distance = _unit(points - tube_centre)
        sign = _sign(normals, tube_normal)
        k_tube = np.full(len(points), sign / params["minor_radius"])
        k_ring = sign * np.einsum("ij,ij->i", tube_normal, direction) / rho
        residual = float(np.abs(tube_distance - params["minor_radius"]).max())
        return np.minimum(k_tube, k_ring), np.maximum(k_tube, k_ring), sign, residual, None
    raise ValueError(f"no ground truth for primitive type {kind!r}")


def _sign(normals: np.ndarray, outward: np.ndarray) -> float:
    return 1.0 if np.median(np.einsum("ij,ij->i", normals, outward)) >= 0 else -1.0


def part_truth(name: str, folder: Path, clean) -> dict:
    """Per-vertex truth of one part from its clean mesh, labels and gt.json."""
    gt = json.loads((folder / f"{name}.gt.json").read_text())
    labels = np.load(folder / f"{name}.labels.npy")
    vertices, faces = np.asarray(clean.vertices), np.asarray(clean.faces)
    n = len(vertices)
    if len(labels) != len(faces):
        raise SystemExit(f"{name}: {len(labels)} labels for {len(faces)} faces")
    primitives = gt["primitives"]
    face_group = np.array([p["group"] for p in primitives])[labels]
    low = np.full(n, np.iinfo(np.int64).max)
    high = np.full(n, -1)
    np.minimum.at(low, faces.ravel(), np.repeat(face_group, 3))
    np.maximum.at(high, faces.ravel(), np.repeat(face_group, 3))
    pure = low == high
    distance = ring_distance(faces, n, ~pure, INTERIOR_RINGS)
    normals = area_weighted_normals(vertices, faces)

    kmin = np.full(n, np.nan)
    kmax = np.full(n, np.nan)
    curved = np.full(n, np.nan)  # cylinders: signed curvature of the curved direction
    kind = np.full(n, "", dtype=object)
    groups, flag_mismatches, residuals = [], [], {}
    for group in gt["groups"]:
        mask = pure & (low == group["group"])
        if not mask.any() or group["type"] not in TYPES:
            continue
        tmin, tmax, sign, residual, k_curved = primitive_truth(
            group["type"], group["params"], vertices[mask], normals[mask]
        )
        kmin[mask], kmax[mask], kind[mask] = tmin, tmax, group["type"]
        if k_curved is not None:
            curved[mask] = k_curved
        residuals[group["type"]] = max(residuals.get(group["type"], 0.0), residual)
        flags = {primitives[i].get("convex") for i in group["face_ids"]}
        record = {
            "group": group["group"],
            "type": group["type"],
            "vertices": int(mask.sum()),
            "geometric_sign": sign,
            "convex_flags": sorted(str(f) for f in flags),
        }
        if group["type"] != "plane" and flags != {sign > 0}:
            flag_mismatches.append(record)
        if group["type"] == "cylinder":
            record["radius_over_mean_edge"] = group["params"]["radius"] / clean.mean_edge_length
        groups.append(record)
    return {
        "kmin": kmin,
        "kmax": kmax,
        "curved": curved,
        "kind": kind,
        "pure": pure,
        "distance": distance,
        "group": np.where(pure, low, -1),
        "groups": groups,
        "flag_mismatches": flag_mismatches,
        "residuals": residuals,
        "mean_edge_length": clean.mean_edge_length,
    }


# ---- measurement ----------------------------------------------------------------------------


def load_exact(curvhist, path: Path, vertices: int, faces: int):
    """Load a mesh and make sure nothing was reordered, so labels and truth still line up."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        mesh = curvhist.load(path)
    if (
        (mesh.vertex_count, mesh.face_count) != (vertices, faces)
        or mesh.face_origin is not None
        or mesh.repairs.changed_anything
    ):
        raise SystemExit(
            f"{path.name}: load changed the mesh ({mesh.repairs.describe()}; "
            f"{mesh.vertex_count} vertices, {mesh.face_count} faces); labels would "
            "not line up"
        )
    return mesh, [str(w.message) for w in caught]


def stats(err_min: np.ndarray, err_max: np.ndarray, signed_min, signed_max) -> dict:
    finite = np.isfinite(err_min) & np.isfinite(err_max)
    out = {"vertices": int(finite.size), "nonfinite": int((~finite).sum())}
    if not finite.any():
        return out
    for label, err, signed in (("kmin", err_min, signed_min), ("kmax", err_max, signed_max)):
        out[f"{label}_median"] = round(float(np.median(err[finite])), 4)
        out[f"{label}_p90"] = round(float(np.percentile(err[finite], 90)), 4)
        out[f"{label}_bias"] = round(float(np.median(signed[finite])), 4)
    return out


def evaluate(records: list[dict], min_rings: int) -> dict:
    """Pool the per-part errors of one (config, variant) and summarize them per type."""
    pooled = {key: [] for key in ("kind", "dmin", "dmax", "smin", "smax", "rel", "sign")}
    for rec in records:
        select = rec["truth"]["pure"] & (rec["truth"]["distance"] >= min_rings)
        for key in pooled:
            pooled[key].append(rec[key][select])
    arrays = {key: np.concatenate(values) for key, values in pooled.items()}
    summary = {}
    for group in (*TYPES, "curved", "all"):
        if group == "all":
            mask = np.ones(len(arrays["kind"]), bool)
        elif group == "curved":
            mask = arrays["kind"] != "plane"
        else:
            mask = arrays["kind"] == group
        if mask.any():
            summary[group] = stats(
                arrays["dmin"][mask],
                arrays["dmax"][mask],
                arrays["smin"][mask],
                arrays["smax"][mask],
            )
    cylinders = arrays["kind"] == "cylinder"
    bias = {}
    for label, mask in (
        ("all", cylinders),
        ("convex", cylinders & (arrays["sign"] > 0)),
        ("concave", cylinders & (arrays["sign"] < 0)),
    ):
        values = arrays["rel"][mask]
        values = values[np.isfinite(values)]
        bias[label] = round(float(np.median(values)), 4) if len(values) else None
    summary["cylinder_relative_bias"] = bias
    return summary


def per_vertex_errors(curv, truth: dict) -> dict:
    edge = curv.mean_edge_length
    smin = (curv.kmin - truth["kmin"]) * edge / H
    smax = (curv.kmax - truth["kmax"]) * edge / H
    curved = truth["curved"]
    est_curved = np.where(curved > 0, curv.kmax, curv.kmin)
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = (est_curved - curved) / curved
    sign = np.sign(np.nan_to_num(curved))
    return {
        "dmin": np.abs(smin),
        "dmax": np.abs(smax),
        "smin": smin,
        "smax": smax,
        "rel": rel,
        "sign": sign,
        "kind": truth["kind"],
        "truth": truth,
    }


def per_cylinder_bias(records: list[dict], min_rings: int) -> list[dict]:
    rows = []
    for rec in records:
        truth = rec["truth"]
        for group in truth["groups"]:
            if group["type"] != "cylinder":
                continue
            mask = (truth["group"] == group["group"]) & (truth["distance"] >= min_rings)
            values = rec["rel"][mask]
            values = values[np.isfinite(values)]
            if len(values):
                rows.append(
                    {
                        "part": rec["part"],
                        "group": group["group"],
                        "radius_over_mean_edge": round(group["radius_over_mean_edge"], 2),
                        "convex": group["geometric_sign"] > 0,
                        "vertices": len(values),
                        "median_relative_error": round(float(np.median(values)), 4),
                    }
                )
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--data",
        type=Path,
        default=DEFAULT_DATA,
        help=f"folder of the synthetic parts (default {DEFAULT_DATA})",
    )
    parser.add_argument(
        "--min-rings",
        type=int,
        default=2,
        help="minimum graph distance of a used vertex to another primitive",
    )
    parser.add_argument(
        "--weighting",
        choices=WEIGHTINGS,
        help="weighting for rings 2-4 (default: the best at rings 1)",
    )
    add_json_out(parser)
    args = parser.parse_args(argv)

    if not args.data.is_dir():
        print(
            f"error: the synthetic data folder {args.data} is missing (it lives in "
            "/work/shared/data/synthetic; pass --data to point elsewhere)",
            file=sys.stderr,
        )
        return 2
    parts = sorted(p.name[: -len(".gt.json")] for p in args.data.glob("*.gt.json"))
    if not parts:
        print(f"error: no NAME.gt.json in {args.data}", file=sys.stderr)
        return 2

    import curvhist

    started = time.perf_counter()
    meshes, truths, notes = {}, {}, []
    for part in parts:
        gt = json.loads((args.data / f"{part}.gt.json").read_text())
        shape = (gt["mesh"]["vertices"], gt["mesh"]["faces"])
        clean, warned = load_exact(curvhist, args.data / f"{part}.ply", *shape)
        notes += warned
        truths[part] = part_truth(part, args.data, clean)
        for variant in VARIANTS:
            path = args.data / f"{part}.{variant}.ply"
            if path.exists():
                meshes[part, variant], warned = load_exact(curvhist, path, *shape)
                notes += warned
        print(f"{part}: loaded", file=sys.stderr, flush=True)

    def run(rings: int, weighting: str) -> dict:
        by_variant = {}
        for variant in VARIANTS:
            records = []
            for part in parts:
                if (part, variant) not in meshes:
                    continue
                curv = curvhist.curvature(meshes[part, variant], rings=rings, normals=weighting)
                records.append({"part": part, **per_vertex_errors(curv, truths[part])})
            by_variant[variant] = {
                "selection": evaluate(records, args.min_rings),
                "interior": evaluate(records, INTERIOR_RINGS),
                "cylinders": per_cylinder_bias(records, args.min_rings),
            }
        print(f"rings={rings} normals={weighting}: done", file=sys.stderr, flush=True)
        return by_variant

    results = {f"rings=1 normals={w}": run(1, w) for w in WEIGHTINGS}

    def score(weighting: str) -> float:
        summary = results[f"rings=1 normals={weighting}"]
        values = [
            s["selection"]["all"][f"{k}_p90"] for s in summary.values() for k in ("kmin", "kmax")
        ]
        return float(np.mean(values))

    scores = {w: round(score(w), 4) for w in WEIGHTINGS}
    chosen = args.weighting or min(WEIGHTINGS, key=lambda w: scores[w])
    for rings in (2, 3, 4):
        results[f"rings={rings} normals={chosen}"] = run(rings, chosen)

    best_rings = {}
    for selection in ("selection", "interior"):
        best_rings[selection] = {}
        for variant in VARIANTS:
            candidates = {
                k: np.mean(
                    [
                        r[variant][selection]["all"]["kmin_p90"],
                        r[variant][selection]["all"]["kmax_p90"],
                    ]
                )
                for k, r in results.items()
                if k.endswith(f"normals={chosen}")
            }
            best_rings[selection][variant] = min(candidates, key=candidates.get)

    document = {
        "benchmark": "curvature_accuracy_synthetic",
        "data": str(args.data),
        "parts": parts,
        "variants": list(VARIANTS),
        "units": "errors in kernel widths h = 0.01 of normalized curvature: "
        "|k_est - k_true| x e / h, e = mean edge length of the analysed mesh",
        "selection": f"vertices whose faces are all in one primitive group, >= {args.min_rings} "
        f"rings from other groups ('selection') or >= {INTERIOR_RINGS} ('interior')",
        "weighting_scores_rings1": scores,
        "weighting_rule": "lowest mean over variants of the p90 error (kmin, kmax) over all "
        "selected vertices at rings=1",
        "chosen_weighting": chosen,
        "best_rings_by_p90": best_rings,
        "ground_truth_checks": {
            part: {
                "max_residual_by_type": t["residuals"],
                "convex_flag_disagrees_with_mesh_normals": t["flag_mismatches"],
                "selected_vertices": int((t["pure"] & (t["distance"] >= args.min_rings)).sum()),
                "interior_vertices": int((t["pure"] & (t["distance"] >= INTERIOR_RINGS)).sum()),
                "vertices": int(len(t["pure"])),
            }
            for part, t in truths.items()
        },
        "load_warnings": notes,
        "results": results,
        "seconds": round(time.perf_counter() - started, 1),
    }
    emit(document, args.json_out, default=_json_default)
    print(markdown(results, chosen), file=sys.stderr)
    return 0


def _json_default(value):
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.floating,)):
        return float(value)
    if isinstance(value, np.bool_):
        return bool(value)
    raise TypeError(f"not JSON serializable: {type(value).__name__}")


def markdown(results: dict, chosen: str) -> str:
    header = "| config | " + " | ".join(VARIANTS) + " |"
    rule = "|---" * (len(VARIANTS) + 1) + "|"

    def cell(summary: dict | None, stat: str) -> str:
        if not summary or f"kmin_{stat}" not in summary:
            return "-"
        return f"{summary[f'kmin_{stat}']:.2f} / {summary[f'kmax_{stat}']:.2f}"

    out = [
        "",
        "Errors in h = 0.01 (normalized curvature), kmin / kmax; selection = >= 2 rings "
        f"from other primitives; rings 2-4 use normals={chosen}.",
        "",
    ]
    for title, selection, stat in (
        ("All vertices, median", "selection", "median"),
        ("All vertices, p90", "selection", "p90"),
        ("Curved primitives only, median", "selection", "median"),
        ("Interior (>= 5 rings), all vertices, p90", "interior", "p90"),
    ):
        group = "curved" if "Curved" in title else "all"
        out += [f"**{title}**", "", header, rule]
        for config, by_variant in results.items():
            out.append(
                f"| {config} | "
                + " | ".join(cell(by_variant[v][selection].get(group), stat) for v in VARIANTS)
                + " |"
            )
        out.append("")
    out += [
        "**Median error per primitive type (kmin / kmax)**",
        "",
        "| type | config | " + " | ".join(VARIANTS) + " |",
        "|---" * (len(VARIANTS) + 2) + "|",
    ]
    for kind in TYPES:
        for config, by_variant in results.items():
            out.append(
                f"| {kind} | {config} | "
                + " | ".join(cell(by_variant[v]["selection"].get(kind), "median") for v in VARIANTS)
                + " |"
            )
    out += [
        "",
        "**Cylinder bias: median relative error of the curved principal curvature "
        "(all / convex / concave)**",
        "",
        header,
        rule,
    ]
    for config, by_variant in results.items():
        cells = []
        for v in VARIANTS:
            b = by_variant[v]["selection"]["cylinder_relative_bias"]
            cells.append(
                " / ".join(
                    "-" if b[k] is None else f"{100 * b[k]:+.1f}%"
                    for k in ("all", "convex", "concave")
                )
            )
        out.append(f"| {config} | " + " | ".join(cells) + " |")
    return "\n".join(out)


if __name__ == "__main__":
    sys.exit(main())
