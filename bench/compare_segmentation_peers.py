"""curvhist's segmentation beside two other tools, scored the same way on the development set.

Every mesh of the development set (``../shared/data/synthetic``: 4 parts x 5 noise variants;
and the generated parts in ``/work/devparts`` when that folder exists, same format) is
segmented by three methods, and each result is scored by the same scorer
(:func:`curvhist.evaluate.score_segmentation` against :func:`curvhist.evaluate.load_ground_truth`:
one-primitive share, F1@0.5, mean IoU, over-/under-segmentation):

* ``curvhist``: :func:`curvhist.segment` with its defaults.
* ``cgal_ransac``: CGAL's Efficient RANSAC (Schnabel et al. 2007) through the ``cgal`` Python
  bindings, all five primitive types (plane, sphere, cylinder, cone, torus), run on the mesh
  vertices with area-weighted vertex normals; a face takes the shape held by at least two of
  its vertices (three different: the one with most inliers; two or three vertices unassigned:
  the face is unassigned, -1). Parameters follow the rules of :func:`ransac_parameters`, from
  quantities measured on the mesh (mean edge length, a noise estimate, the normal spread);
  nothing is set per mesh by looking at the ground truth.
* ``dihedral``: region growing on the face graph: two faces sharing an edge join when their
  normals differ by less than ``--dihedral-deg`` (20 deg); connected components
  (:func:`scipy.sparse.csgraph.connected_components`) below the minimum region size are
  unassigned (-1).
* ``dihedral_adaptive``: the same with the threshold raised with the noise, to
  ``max(20 deg, 3 x the median dihedral angle of the mesh)`` (a fixed 20 deg shatters noisy
  meshes: at noise 0.15 the median angle between adjacent faces is already about 13 deg).

The minimum region size is the same for both peers: ``max(10, 0.1 % of the mesh)`` faces
(dihedral) or vertices (RANSAC ``min_points``); 0.1 % of the area is also the scorer's floor
for a counted region, and 10 faces curvhist's ``min_region_faces``.

Labels are cached per (mesh file, method, parameters, code) in ``out/peers-cache/`` (gitignored)
so that a rerun only computes what changed; cached rows keep the time measured when they were
computed (``"cached": true``). ``--no-cache`` recomputes everything.

Bench-only dependency (not in the package, not in ``make test``): ``bench/requirements-peers.txt``
(``.venv/bin/pip install -r bench/requirements-peers.txt``). Without ``cgal`` the RANSAC rows
are skipped and the JSON says why.

Run (JSON to stdout, a markdown table to stderr; ``--doc`` rewrites the generated part of
``docs/segmentation-peers.md``)::

    .venv/bin/python bench/compare_segmentation_peers.py --doc docs/segmentation-peers.md \\
        > bench/results/segmentation_peers.json
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import multiprocessing
import os
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

import numpy as np
from scipy import sparse
from scipy.sparse.csgraph import connected_components

import curvhist
from curvhist.evaluate import load_ground_truth, score_segmentation
from segmentation_synthetic import DATA, VARIANTS, _cpu

REPO = Path(__file__).resolve().parents[1]
DEVPARTS = Path("/work/devparts")
CACHE = REPO / "out" / "peers-cache"
METHODS = ("curvhist", "cgal_ransac", "cgal_ransac_defaults", "dihedral", "dihedral_adaptive")
RANSAC_METHODS = ("cgal_ransac", "cgal_ransac_defaults")
#: Bumped when a method's code here changes its labels (part of the cache key).
CODE_VERSION = {method: 1 for method in METHODS}

# --- parameter rules (stated in the docs; never set per mesh from the ground truth) ---------
MIN_REGION_SHARE = 0.001  # of the faces (dihedral) or vertices (RANSAC): the scorer's floor
MIN_REGION_COUNT = 10  # curvhist's min_region_faces
EPSILON_SIGMAS = 3.0  # RANSAC epsilon: 3 noise sigmas hold 99.7 % of Gaussian noise ...
EPSILON_FLOOR_EDGES = 0.25  # ... but at least a quarter edge (normals and fit of clean meshes)
CLUSTER_EDGES = 3.0  # cluster_epsilon: 3 mean edges (connects a sampled patch, CGAL docs: ~spacing)
NORMAL_SPREADS = 3.0  # normal tolerance: 3 x the median angle between adjacent vertex normals ...
NORMAL_FLOOR_DEG = math.degrees(math.acos(0.9))  # ... and at least CGAL's default (25.8 deg)
PROBABILITY = 0.01  # CGAL's default probability of missing the largest candidate
ISOLATED_ATTEMPTS = 3  # runs of a crashing RANSAC detection before giving up
DIHEDRAL_SPREADS = 3.0  # adaptive region growing: threshold >= 3 x the median dihedral angle


# --- measurements on the mesh ----------------------------------------------------------------


def face_normals(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit face normals and face areas."""
    p0, p1, p2 = (vertices[faces[:, k]] for k in range(3))
    cross = np.cross(p1 - p0, p2 - p0)
    length = np.linalg.norm(cross, axis=1)
    return cross / np.maximum(length, 1e-300)[:, None], 0.5 * length


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals (the usual choice of mesh libraries, e.g. trimesh)."""
    normals, areas = face_normals(vertices, faces)
    weighted = normals * areas[:, None]
    out = np.zeros_like(vertices)
    for k in range(3):
        np.add.at(out, faces[:, k], weighted)
    return out / np.maximum(np.linalg.norm(out, axis=1), 1e-300)[:, None]


def unique_edges(faces: np.ndarray) -> np.ndarray:
    pairs = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    return np.unique(np.sort(pairs, axis=1), axis=0)


def mesh_scale(vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray) -> dict:
    """Mean edge, a noise estimate and the normal spread, from the mesh alone.

    ``noise_sigma``: the offset of each vertex from the centroid of its one-ring neighbours,
    along its normal (the umbrella operator), has a standard deviation of about
    sigma x sqrt(1 + 1/k) for Gaussian noise sigma along the normal and k ~ 6 neighbours;
    curvature adds a bias of about e^2 / (4R), which the median over the vertices ignores on
    parts made mostly of planes and large radii. ``normal_spread_deg``: median angle between
    the normals of the two ends of an edge.
    """
    edges = unique_edges(faces)
    edge_length = float(
        np.linalg.norm(vertices[edges[:, 0]] - vertices[edges[:, 1]], axis=1).mean()
    )
    n = len(vertices)
    both = np.concatenate([edges, edges[:, ::-1]])
    adjacency = sparse.csr_matrix((np.ones(len(both)), (both[:, 0], both[:, 1])), shape=(n, n))
    degree = np.asarray(adjacency.sum(axis=1)).ravel()
    centroid = (adjacency @ vertices) / np.maximum(degree, 1)[:, None]
    offset = np.abs(np.einsum("ij,ij->i", vertices - centroid, normals))
    median_degree = float(np.median(degree))
    sigma = float(np.median(offset)) / (0.6745 * math.sqrt(1 + 1 / median_degree))
    cosine = np.clip(np.einsum("ij,ij->i", normals[edges[:, 0]], normals[edges[:, 1]]), -1, 1)
    spread = float(np.degrees(np.median(np.arccos(cosine))))
    return {"mean_edge": edge_length, "noise_sigma": sigma, "normal_spread_deg": spread}


def min_region_size(count: int) -> int:
    return max(MIN_REGION_COUNT, math.ceil(MIN_REGION_SHARE * count))


def ransac_parameters(scale: dict, vertex_count: int) -> dict:
    """CGAL Efficient RANSAC parameters from the mesh's measured scale (the stated rules)."""
    edge = scale["mean_edge"]
    angle = max(NORMAL_FLOOR_DEG, NORMAL_SPREADS * scale["normal_spread_deg"])
    return {
        "epsilon": max(EPSILON_SIGMAS * scale["noise_sigma"], EPSILON_FLOOR_EDGES * edge),
        "cluster_epsilon": CLUSTER_EDGES * edge,
        "normal_threshold": math.cos(math.radians(min(angle, 89.0))),
        "min_points": min_region_size(vertex_count),
        "probability": PROBABILITY,
    }


# --- the methods -------------------------------------------------------------------------------


def run_curvhist(mesh, _vertices, _faces, _options) -> tuple[np.ndarray, dict]:
    seg = curvhist.segment(mesh)
    return np.asarray(seg.labels, np.int64), {"rings": seg.rings}


def run_dihedral(_mesh, vertices, faces, options) -> tuple[np.ndarray, dict]:
    """Connected components of the face graph cut at edges sharper than ``dihedral_deg``."""
    return dihedral_components(vertices, faces, lambda _angles: options["dihedral_deg"])


def run_dihedral_adaptive(_mesh, vertices, faces, options) -> tuple[np.ndarray, dict]:
    """The same, the threshold raised with the noise: ``max(dihedral_deg, 3 x median angle)``."""
    return dihedral_components(
        vertices,
        faces,
        lambda angles: max(options["dihedral_deg"], DIHEDRAL_SPREADS * float(np.median(angles))),
    )


def dihedral_components(vertices, faces, threshold_of) -> tuple[np.ndarray, dict]:
    """Components of the face graph without the edges whose dihedral angle (angle between the
    two face normals) reaches ``threshold_of(all angles)`` degrees; small ones unassigned."""
    normals, _ = face_normals(vertices, faces)
    pairs = face_pairs(faces)
    cosine = np.clip(np.einsum("ij,ij->i", normals[pairs[:, 0]], normals[pairs[:, 1]]), -1, 1)
    angles = np.degrees(np.arccos(cosine))
    threshold = float(threshold_of(angles))
    keep = pairs[angles < threshold]
    count = len(faces)
    graph = sparse.csr_matrix((np.ones(len(keep)), (keep[:, 0], keep[:, 1])), shape=(count, count))
    _, labels = connected_components(graph, directed=False)
    sizes = np.bincount(labels)
    minimum = min_region_size(count)
    labels = np.where(sizes[labels] >= minimum, labels, -1)
    return labels.astype(np.int64), {"min_region_faces": minimum, "threshold_deg": threshold}


def face_pairs(faces: np.ndarray) -> np.ndarray:
    """(P, 2) pairs of faces sharing an edge (manifold edges: two faces each)."""
    half = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    half = np.sort(half, axis=1)
    owner = np.tile(np.arange(len(faces)), 3)
    order = np.lexsort((half[:, 1], half[:, 0]))
    half, owner = half[order], owner[order]
    same = np.all(half[1:] == half[:-1], axis=1)
    return np.stack([owner[:-1][same], owner[1:][same]], axis=1)


def cgal_default_parameters(vertices: np.ndarray) -> dict:
    """CGAL's documented defaults (Efficient_RANSAC::Parameters), which the Python wrapper does
    not apply by itself (its own defaults are min_points 1 and probability 0.01)."""
    diagonal = float(np.linalg.norm(vertices.max(axis=0) - vertices.min(axis=0)))
    return {
        "epsilon": 0.01 * diagonal,
        "cluster_epsilon": 0.01 * diagonal,
        "normal_threshold": 0.9,
        "min_points": math.ceil(0.01 * len(vertices)),
        "probability": 0.05,
    }


def run_cgal_ransac(_mesh, vertices, faces, _options) -> tuple[np.ndarray, dict]:
    """Efficient RANSAC with the parameters of the rules above."""
    normals = vertex_normals(vertices, faces)
    scale = mesh_scale(vertices, faces, normals)
    parameters = ransac_parameters(scale, len(vertices))
    return efficient_ransac(vertices, faces, normals, parameters, {"scale": scale})


def run_cgal_ransac_defaults(_mesh, vertices, faces, _options) -> tuple[np.ndarray, dict]:
    """Efficient RANSAC with CGAL's own default parameters (a user who sets nothing)."""
    normals = vertex_normals(vertices, faces)
    scale = mesh_scale(vertices, faces, normals)
    parameters = cgal_default_parameters(vertices)
    return efficient_ransac(vertices, faces, normals, parameters, {"scale": scale})


def efficient_ransac(vertices, faces, normals, parameters, extra) -> tuple[np.ndarray, dict]:
    """Detect the five shape types on the vertices; per-face labels from the vertex labels."""
    from CGAL.CGAL_Kernel import Point_3, Vector_3
    from CGAL.CGAL_Point_set_3 import Point_set_3
    from CGAL.CGAL_Shape_detection import efficient_RANSAC

    points = Point_set_3()
    points.add_normal_map()
    for p, n in zip(vertices.tolist(), normals.tolist()):
        points.insert(Point_3(*p), Vector_3(*n))
    # Detection reorders the point set (nearly every point changes place), so each point carries
    # its vertex number through it.
    vertex_map = points.add_int_map("vertex")
    for number, index in enumerate(points.indices()):
        vertex_map.set(index, number)
    shape_map = points.add_int_map("shape")
    start = time.perf_counter()
    shapes = efficient_RANSAC(
        points,
        shape_map,
        planes=True,
        cones=True,
        cylinders=True,
        spheres=True,
        tori=True,
        **parameters,
    )
    detect_seconds = time.perf_counter() - start
    vertex_labels = np.full(len(vertices), -1, np.int64)
    for index in points.indices():
        vertex_labels[vertex_map.get(index)] = shape_map.get(index)
    types = [text.split()[1] for text in shapes]  # "Type: plane (...) #Pts: N"
    extra = {
        **extra,
        "parameters": parameters,
        "shapes": len(shapes),
        "shape_types": {t: types.count(t) for t in sorted(set(types))},
        "unassigned_vertices": float(np.mean(vertex_labels < 0)),
        "detect_seconds": detect_seconds,
    }
    return faces_from_vertices(vertex_labels, faces), extra


def faces_from_vertices(vertex_labels: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """A face takes the label of at least two of its vertices (-1 = unassigned wins too);
    three different labels: the assigned one with the most vertices overall."""
    a, b, c = (vertex_labels[faces[:, k]] for k in range(3))
    labels = np.where((a == b) | (a == c), a, np.where(b == c, b, -2))
    split = np.flatnonzero(labels == -2)
    if len(split):
        counts = np.bincount(vertex_labels[vertex_labels >= 0], minlength=1)
        trio = np.stack([a[split], b[split], c[split]], axis=1)
        weight = np.where(trio >= 0, counts[np.maximum(trio, 0)], -1)
        labels[split] = trio[np.arange(len(split)), np.argmax(weight, axis=1)]
    return labels


RUNNERS = {
    "curvhist": run_curvhist,
    "cgal_ransac": run_cgal_ransac,
    "cgal_ransac_defaults": run_cgal_ransac_defaults,
    "dihedral": run_dihedral,
    "dihedral_adaptive": run_dihedral_adaptive,
}


# --- cache -------------------------------------------------------------------------------------


def _sha1_file(path: Path) -> str:
    digest = hashlib.sha1()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def method_token(method: str, options: dict) -> dict:
    """What a method's labels depend on, besides the mesh: its code, library and settings."""
    token = {"method": method, "code_version": CODE_VERSION[method]}
    if method == "curvhist":
        from curvhist import _core

        token["core"] = _sha1_file(Path(_core.__file__))[:16]
        token["segment_py"] = _sha1_file(Path(curvhist.segment.__code__.co_filename))[:16]
    elif method == "cgal_ransac_defaults":
        token["cgal"] = _library_version("cgal")
    elif method == "cgal_ransac":
        token["cgal"] = _library_version("cgal")
        token["rules"] = [
            MIN_REGION_SHARE,
            MIN_REGION_COUNT,
            EPSILON_SIGMAS,
            EPSILON_FLOOR_EDGES,
            CLUSTER_EDGES,
            NORMAL_SPREADS,
            NORMAL_FLOOR_DEG,
            PROBABILITY,
        ]
    else:
        token["rules"] = [MIN_REGION_SHARE, MIN_REGION_COUNT, options["dihedral_deg"]]
        if method == "dihedral_adaptive":
            token["rules"].append(DIHEDRAL_SPREADS)
    return token


def cache_path(cache: Path, mesh: tuple, method: str, options: dict, run: int) -> Path:
    """``mesh`` = (file, SHA-1 of its bytes): the name for reading, the hash for the key."""
    mesh_file, mesh_sha1 = mesh
    key = json.dumps([mesh_sha1, method_token(method, options), run], sort_keys=True)
    digest = hashlib.sha1(key.encode()).hexdigest()[:16]
    return cache / method / f"{mesh_file.stem}.{digest}.npz"


def segment_cached(method, mesh, mesh_id: tuple, options: dict, cache: Path | None, run: int):
    """(labels, extra, seconds, cached) for one mesh, method and run, from the cache if there;
    ``mesh_id`` = (file, SHA-1 of its bytes)."""
    path = cache_path(cache, mesh_id, method, options, run) if cache else None
    if path is not None and path.is_file():
        stored = np.load(path, allow_pickle=False)
        labels = stored["labels"].astype(np.int64)
        return labels, json.loads(str(stored["extra"])), float(stored["seconds"]), True
    vertices = np.asarray(mesh.vertices, np.float64)
    faces = np.asarray(mesh.faces, np.int64)
    if method in RANSAC_METHODS:
        labels, extra, seconds = run_isolated(method, vertices, faces, options)
    else:
        labels, extra, seconds = timed_run(method, mesh, vertices, faces, options)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        temporary = path.with_name(path.name + ".part.npz")
        np.savez_compressed(
            temporary, labels=labels.astype(np.int32), extra=json.dumps(extra), seconds=seconds
        )
        os.replace(temporary, path)  # never a half-written cache entry
    return labels, extra, seconds, False


def timed_run(method, mesh, vertices, faces, options) -> tuple[np.ndarray, dict, float]:
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        labels, extra = RUNNERS[method](mesh, vertices, faces, options)
    return labels, extra, time.perf_counter() - start


def run_isolated(method, vertices, faces, options) -> tuple[np.ndarray, dict, float]:
    """Run in a child process, again after a crash: the CGAL bindings segfault now and then
    (a null write in _CGAL_Shape_detection.so, seen once in about 400 detections; the same
    mesh then ran fine)."""
    context = multiprocessing.get_context("fork")
    for attempt in range(1, ISOLATED_ATTEMPTS + 1):
        with ProcessPoolExecutor(max_workers=1, mp_context=context) as pool:
            try:
                labels, extra, seconds = pool.submit(
                    timed_run, method, None, vertices, faces, options
                ).result()
            except BrokenProcessPool:
                print(f"  {method}: the child process crashed (attempt {attempt})", file=sys.stderr)
                continue
        extra["attempts"] = attempt
        return labels, extra, seconds
    raise DataError(f"{method} crashed {ISOLATED_ATTEMPTS} times on the same mesh")


# --- data, scoring, summaries --------------------------------------------------------------------


def development_meshes(folders: list[Path], variants: list[str] | None):
    """(set name, part, variant, mesh file) of every part with ground truth in the folders."""
    for folder in folders:
        for gt_file in sorted(folder.glob("*.gt.json")):
            part = gt_file.name[: -len(".gt.json")]
            found = {
                p.name[len(part) + 1 : -len(".ply")] for p in folder.glob(f"{part}.noise*.ply")
            }
            order = [v for v in VARIANTS if v in found] + sorted(found - set(VARIANTS))
            for variant in order:
                if variants is None or variant in variants:
                    yield folder.name, part, variant, folder / f"{part}.{variant}.ply"


def score_row(labels: np.ndarray, truth) -> dict:
    score = score_segmentation(labels, truth)
    return {
        "regions": score.region_count,
        "regions_all": score.region_count_all,
        "primitives": score.gt_count,
        "one_primitive": score.one_primitive_fraction,
        "f1": score.f1,
        "mean_iou": score.mean_iou,
        "precision": score.precision,
        "recall": score.recall,
        "over": score.over_segmented,
        "under": score.under_segmented,
        "unassigned_area": score.unassigned_area_fraction,
    }


SUMMARY_KEYS = ("one_primitive", "f1", "mean_iou", "over", "under", "unassigned_area", "seconds")


def summarise(rows: list[dict]) -> list[dict]:
    """Means per (set, variant, method), then per (variant, method) over all sets; for a method
    run several times also the lowest and highest of the per-run means (``*_runs``)."""
    groups: dict[tuple, list[dict]] = {}
    for row in rows:
        groups.setdefault((row["set"], row["variant"], row["method"]), []).append(row)
        groups.setdefault(("all", row["variant"], row["method"]), []).append(row)
    out = []
    for (name, variant, method), chosen in groups.items():
        means = {key: float(np.mean([r[key] for r in chosen])) for key in SUMMARY_KEYS}
        runs = sorted({r["run"] for r in chosen})
        entry = {"set": name, "variant": variant, "method": method, "runs": len(runs)}
        entry.update(meshes=len(chosen) // len(runs), **means)
        if len(runs) > 1:
            for key in ("one_primitive", "f1"):
                per_run = [np.mean([r[key] for r in chosen if r["run"] == k]) for k in runs]
                entry[f"{key}_runs"] = [float(min(per_run)), float(max(per_run))]
        out.append(entry)
    return out


def _library_version(name: str) -> str | None:
    try:
        from importlib.metadata import version

        return version(name)
    except Exception:  # informative only
        return None


def cgal_available() -> str | None:
    """None when the cgal bindings with Efficient RANSAC import, else the reason."""
    try:
        from CGAL.CGAL_Shape_detection import efficient_RANSAC  # noqa: F401
    except ImportError as error:
        return f"{error} (pip install -r bench/requirements-peers.txt)"
    return None


# --- markdown ------------------------------------------------------------------------------------


def _noise(variant: str) -> str:
    return variant[5:] if variant.startswith("noise") else variant


def means_table(summary: list[dict], methods: list[str]) -> str:
    lines = [
        "| set | noise | method | meshes | one-primitive | F1@0.5 | mean IoU | over | under "
        "| unassigned area | s / mesh |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    order = {m: i for i, m in enumerate(methods)}
    single_set = len({x["set"] for x in summary}) <= 2  # one set and "all"
    for s in sorted(summary, key=lambda s: _summary_rank(s, order)):
        if s["set"] == "all" and single_set:
            continue  # one set: its means are the overall ones
        lines.append(
            f"| {s['set']} | {_noise(s['variant'])} | {s['method']} | {s['meshes']} "
            f"| {_with_runs(s, 'one_primitive')} | {_with_runs(s, 'f1')} | {s['mean_iou']:.3f} "
            f"| {s['over']:.2f} | {s['under']:.2f} | {s['unassigned_area']:.3f} "
            f"| {s['seconds']:.2f} |"
        )
    return "\n".join(lines)


def _summary_rank(s: dict, order: dict) -> tuple:
    return (s["set"] != "all", s["set"], _variant_rank(s["variant"]), order[s["method"]])


def headline_table(summary: list[dict], methods: list[str]) -> str:
    """Method x noise level, over all meshes: one-primitive share / F1@0.5."""
    chosen = [s for s in summary if s["set"] == "all"]
    variants = sorted({s["variant"] for s in chosen}, key=_variant_rank)
    lines = [
        "| method | " + " | ".join(f"noise {_noise(v)}" for v in variants) + " |",
        "|---|" + "---|" * len(variants),
    ]
    for method in methods:
        cells = []
        for variant in variants:
            found = [s for s in chosen if s["method"] == method and s["variant"] == variant]
            cells.append(
                "—" if not found else f"{found[0]['one_primitive']:.3f} / {found[0]['f1']:.3f}"
            )
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _with_runs(s: dict, key: str) -> str:
    """'0.512 (0.498-0.530)': the mean, and the range of the per-run means when several."""
    low_high = s.get(f"{key}_runs")
    text = f"{s[key]:.3f}"
    return text if low_high is None else f"{text} ({low_high[0]:.3f}-{low_high[1]:.3f})"


def _variant_rank(variant: str) -> int:
    return VARIANTS.index(variant) if variant in VARIANTS else len(VARIANTS)


def per_part_table(rows: list[dict], methods: list[str]) -> str:
    """One line per mesh: regions, one-primitive, F1 and seconds of each method (means over
    the runs of a method run several times)."""
    header = "| part | noise | GT |" + "".join(
        f" {m} regions | one-prim. | F1 | s |" for m in methods
    )
    lines = [header, "|---|---|---|" + "---|" * (4 * len(methods))]
    by_mesh: dict[tuple, dict] = {}
    for row in rows:
        mesh = by_mesh.setdefault((row["set"], row["part"], row["variant"]), {})
        mesh.setdefault(row["method"], []).append(row)
    for (_set, part, variant), found in by_mesh.items():
        primitives = next(iter(found.values()))[0]["primitives"]
        cells = []
        for method in methods:
            chosen = found.get(method)
            if not chosen:
                cells.append(" — | — | — | — |")
                continue
            mean = {
                k: np.mean([r[k] for r in chosen])
                for k in ("regions", "one_primitive", "f1", "seconds")
            }
            regions = f"{mean['regions']:.0f}" if len(chosen) == 1 else f"{mean['regions']:.1f}"
            scores = f"{mean['one_primitive']:.3f} | {mean['f1']:.3f}"
            cells.append(f" {regions} | {scores} | {mean['seconds']:.1f} |")
        lines.append(f"| {part} | {_noise(variant)} | {primitives} |" + "".join(cells))
    return "\n".join(lines)


def ransac_table(rows: list[dict]) -> str:
    """The RANSAC parameters each mesh got from the rules, and the noise estimate behind them
    (shapes, unassigned vertices and detection time of the first run)."""
    lines = [
        "| method | part | noise | mean edge e (this mesh) | sigma est. / e | (true sigma / e) "
        "| normal spread "
        "| epsilon / e | normal threshold | min_points | shapes | unassigned vertices | detect s |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if r["method"] not in RANSAC_METHODS or r["run"] != 0:
            continue  # the parameters are the same for every run
        x, p = r["extra"], r["extra"]["parameters"]
        e = x["scale"]["mean_edge"]
        true = r.get("true_sigma")
        true_text = "—" if true is None else f"{true / e:.3f}"
        angle = math.degrees(math.acos(p["normal_threshold"]))
        sigma = x["scale"]["noise_sigma"] / e
        lines.append(
            f"| {r['method']} | {r['part']} | {_noise(r['variant'])} | {e:.3f} | {sigma:.3f} "
            f"| {true_text} | {x['scale']['normal_spread_deg']:.1f} deg | {p['epsilon'] / e:.2f} "
            f"| {p['normal_threshold']:.3f} ({angle:.1f} deg) "
            f"| {p['min_points']} | {x['shapes']} | {x['unassigned_vertices']:.3f} "
            f"| {x['detect_seconds']:.1f} |"
        )
    return "\n".join(lines)


BEGIN, END = (
    "<!-- BEGIN GENERATED by bench/compare_segmentation_peers.py -->",
    "<!-- END GENERATED -->",
)


def write_doc(path: Path, document: dict, methods: list[str]) -> None:
    """Replace the generated block of the doc (the rest is hand-written and kept)."""
    machine, versions = document["machine"], document["versions"]
    block = "\n\n".join(
        [
            BEGIN,
            f"Measured {document['date']} on {machine['cpu']} ({machine['threads']} threads, "
            f"load average {machine['load_average']:.1f} at the start); cgal {versions['cgal']}, "
            f"curvhist commit {versions['curvhist_commit']}. Meshes: "
            + ", ".join(f"`{folder}`" for folder in document["data"])
            + ".",
            "### One-primitive share / F1@0.5, all meshes\n\n"
            + headline_table(document["summary"], methods),
            "### Means per noise level (all meshes, then per set)\n\n"
            + means_table(document["summary"], methods),
            "### Per mesh\n\n" + per_part_table(document["rows"], methods),
            "### RANSAC parameters per mesh (the rules, and CGAL's defaults)\n\n"
            + ransac_table(document["rows"]),
            END,
        ]
    )
    text = (
        path.read_text()
        if path.is_file()
        else f"# Segmentation beside other tools\n\n{BEGIN}\n{END}\n"
    )
    if BEGIN not in text or END not in text:
        raise SystemExit(f"{path}: no generated block ({BEGIN} ... {END}) to replace")
    head, rest = text.split(BEGIN, 1)
    tail = rest.split(END, 1)[1]
    path.write_text(head + block + tail)


# --- main ----------------------------------------------------------------------------------------


def _git_commit() -> str:
    import subprocess

    try:
        out = subprocess.run(
            ["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"], capture_output=True, text=True
        )
        return out.stdout.strip() or "unknown"
    except OSError:
        return "unknown"


def runs_of(method: str, args) -> int:
    """CGAL's RANSAC draws differently on every run (its seed is not exposed): several runs."""
    return args.ransac_runs if method in RANSAC_METHODS else 1


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--data",
        type=Path,
        action="append",
        help=f"folder of parts with ground truth (default {DATA} and {DEVPARTS} if present)",
    )
    parser.add_argument("--methods", nargs="*", default=list(METHODS), choices=METHODS)
    parser.add_argument("--parts", nargs="*", help="only these parts (default all)")
    parser.add_argument("--variants", nargs="*", help="only these variants, e.g. noise0.15")
    parser.add_argument("--dihedral-deg", type=float, default=20.0)
    parser.add_argument("--ransac-runs", type=int, default=3, help="RANSAC runs per mesh (3)")
    parser.add_argument("--cache", type=Path, default=CACHE)
    parser.add_argument("--no-cache", action="store_true", help="recompute (and do not store)")
    parser.add_argument(
        "--doc", type=Path, help="rewrite the generated block of this markdown file"
    )
    parser.add_argument("--render", type=Path, metavar="DIR", help="a PNG per mesh (run 0)")
    return parser.parse_args(argv)


class DataError(Exception):
    """A mesh or its ground truth cannot be read (one line for the user)."""


def load_mesh(mesh_file: Path):
    """(mesh, ground truth, SHA-1 of the file); DataError when unreadable or misaligned."""
    try:
        truth = load_ground_truth(mesh_file)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            mesh = curvhist.load(mesh_file)
        digest = _sha1_file(mesh_file)
    except (OSError, ValueError) as error:
        raise DataError(f"{mesh_file}: {error}".splitlines()[0]) from None
    if mesh.face_origin is not None or mesh.face_count != len(truth.labels):
        raise DataError(f"{mesh_file.name}: loading changed the faces; labels misalign")
    return mesh, truth, digest


def measure_mesh(where: tuple, methods: list[str], args, options: dict, cache) -> list[dict]:
    """Rows (scores, time, parameters) of every method and run on one mesh."""
    set_name, part, variant, mesh_file = where
    mesh, truth, digest = load_mesh(mesh_file)
    rows, first_labels = [], {"ground truth": truth.labels}
    for method, run in ((m, k) for m in methods for k in range(runs_of(m, args))):
        labels, extra, seconds, cached = segment_cached(
            method, mesh, (mesh_file, digest), options, cache, run
        )
        row = {"set": set_name, "part": part, "variant": variant, "method": method, "run": run}
        row.update(faces=mesh.face_count, mesh_sha1=digest, seconds=seconds, cached=cached)
        row.update(true_sigma=(truth.variant or {}).get("sigma"), **score_row(labels, truth))
        row["extra"] = extra
        rows.append(row)
        first_labels.setdefault(method, labels)
        print(
            f"{part:16s} {variant:11s} {method:20s} {run} "
            f"regions {row['regions']:4d}/{row['primitives']:3d}  "
            f"one-prim {row['one_primitive']:.3f}  F1 {row['f1']:.3f}  {seconds:6.1f}s"
            + ("  (cached)" if cached else ""),
            file=sys.stderr,
            flush=True,
        )
    if args.render:
        render(mesh, first_labels, args.render / f"{part}.{variant}.png", f"{part} {variant}")
    return rows


def render(mesh, labelled: dict, path: Path, title: str) -> None:
    """One panel per labelling (faces coloured by label, unassigned grey), same view."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from curvhist.segment import label_colors

    triangles = mesh.vertices[mesh.faces]
    low, high = mesh.vertices.min(0), mesh.vertices.max(0)
    centre, half = (low + high) / 2, (high - low).max() / 2
    columns = min(3, len(labelled))
    rows = math.ceil(len(labelled) / columns)
    figure = plt.figure(figsize=(4.5 * columns, 4.2 * rows), dpi=100)
    for k, (name, labels) in enumerate(labelled.items()):
        axes = figure.add_subplot(rows, columns, k + 1, projection="3d")
        colours = label_colors(np.asarray(labels)) / 255.0
        axes.add_collection3d(Poly3DCollection(triangles, facecolors=colours, linewidths=0))
        for setter, c in zip((axes.set_xlim, axes.set_ylim, axes.set_zlim), centre):
            setter(c - half, c + half)
        axes.view_init(25, 35)
        axes.set_axis_off()
        axes.set_box_aspect(None, zoom=1.4)
        axes.set_title(name, fontsize=10)
    figure.suptitle(title, fontsize=10)
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path)
    plt.close(figure)


def available_methods(requested: list[str]) -> tuple[list[str], dict]:
    """The requested methods that can run here, and why the others cannot."""
    reason = cgal_available() if set(RANSAC_METHODS) & set(requested) else None
    unavailable = {m: reason for m in requested if reason and m in RANSAC_METHODS}
    return [m for m in requested if m not in unavailable], unavailable


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    folders = args.data or [DATA] + ([DEVPARTS] if DEVPARTS.is_dir() else [])
    for folder in folders:
        if not folder.is_dir():
            print(f"error: no data folder {folder}", file=sys.stderr)
            return 2
    methods, unavailable = available_methods(list(args.methods))
    options = {"dihedral_deg": args.dihedral_deg}
    cache = None if args.no_cache else args.cache
    load_average = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    rows = []
    for where in development_meshes(folders, args.variants):
        if args.parts and where[1] not in args.parts:
            continue
        try:
            rows += measure_mesh(where, methods, args, options, cache)
        except DataError as error:
            print(f"error: {error}", file=sys.stderr)
            return 1
    document = {
        "benchmark": "compare_segmentation_peers",
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "data": [str(f) for f in folders],
        "methods": methods,
        "unavailable": unavailable,
        "options": options,
        "versions": {
            "cgal": _library_version("cgal"),
            "scipy": _library_version("scipy"),
            "curvhist_commit": _git_commit(),
        },
        "machine": {"cpu": _cpu(), "threads": os.cpu_count(), "load_average": load_average},
        "rows": rows,
        "summary": summarise(rows),
    }
    print(json.dumps(document, indent=1))
    print(means_table(document["summary"], methods), file=sys.stderr)
    if args.doc:
        write_doc(args.doc, document, methods)
    return 0


if __name__ == "__main__":
    sys.exit(main())
