"""Ground truth of one meshed part: primitive type and exact parameters of every CAD face,
groups of CAD faces on the same surface, mesh statistics, and the files of
``shared/data/synthetic/README.md`` (binary PLY, labels.npy, gt.json)."""

from __future__ import annotations

import json
from pathlib import Path

import gmsh
import numpy as np

from curvhist.io import write_ply

from . import fit
from .noise import variants as noise_variants
from .occ_mesh import WeldedMesh, closest_point_distances, edge_pairs, surface_samples

OCC_TYPES = {
    "Plane": "plane",
    "Cylinder": "cylinder",
    "Cone": "cone",
    "Sphere": "sphere",
    "Torus": "torus",
}
#: Exact refit of a face the kernel reports as another surface type (B-spline, revolution):
#: accepted when the vertices lie within this fraction of the part size (README: 1e-9).
REFIT_TOLERANCE = 1e-9
#: A canonical face whose clean vertices stray further than this fraction of the part size
#: from the fitted primitive rejects the part.
REJECT_TOLERANCE = 1e-6


class PartRejected(RuntimeError):
    """The part's ground truth is not exact enough to be used."""


def face_geometry(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    cross = np.cross(b - a, c - a)
    areas = 0.5 * np.linalg.norm(cross, axis=1)
    return areas, cross / (2 * areas[:, None])


def unique_edges(faces: np.ndarray) -> np.ndarray:
    edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    return np.unique(edges, axis=0)


def classify(
    surface: int, kind_hint: str | None, points, size: float
) -> tuple[str, dict, str, float]:
    """(type, raw params, type_source, max residual of ``points``) of one CAD face."""
    samples = surface_samples(surface)
    args = (samples["points"], samples["normals"], samples["curvatures"])
    if kind_hint is not None:
        params = fit.FITS[kind_hint](*args)
        residual = float(fit.residuals(kind_hint, params, points).max())
        if residual > REJECT_TOLERANCE * size:
            raise PartRejected(
                f"surface {surface} ({kind_hint}): vertex residual {residual:.3g} > "
                f"{REJECT_TOLERANCE:g} x size"
            )
        return kind_hint, params, "occ", residual
    for kind in fit.CANONICAL:
        try:
            params = fit.FITS[kind](*args)
            residual = float(
                max(
                    fit.residuals(kind, params, points).max(),
                    fit.residuals(kind, params, samples["points"]).max(),
                )
            )
        except (ValueError, np.linalg.LinAlgError, FloatingPointError):
            continue
        if np.isfinite(residual) and residual < REFIT_TOLERANCE * size:
            return kind, params, "exact_refit", residual
    residual = float(closest_point_distances(surface, points).max())
    return "other", {}, "occ", residual


def build_primitives(mesh: WeldedMesh, size: float, allowed_other: int) -> list[dict]:
    areas, normals = face_geometry(mesh.vertices, mesh.faces)
    pairs, _ = edge_pairs(mesh.faces)
    cad_pairs = mesh.labels[pairs]
    cross = cad_pairs[cad_pairs[:, 0] != cad_pairs[:, 1]]
    primitives = []
    for index, surface in enumerate(mesh.surface_tags):
        mine = mesh.labels == index
        vertex_ids = np.unique(mesh.faces[mine])
        points = mesh.vertices[vertex_ids]
        occ_type = gmsh.model.getType(2, surface)
        kind, params, source, residual = classify(surface, OCC_TYPES.get(occ_type), points, size)
        outward = (normals[mine] * areas[mine, None]).sum(axis=0)
        entry = {
            "id": index,
            "occ_tag": int(surface),
            "type": kind,
            "occ_type": occ_type,
            "params": fit.finish_params(kind, params, points, outward) if kind != "other" else {},
            "face_count": int(mine.sum()),
            "area": float(areas[mine].sum()),
            "fit_residual_max": residual,
            "type_source": source,
        }
        if kind not in ("plane", "other"):
            centroids = mesh.vertices[mesh.faces[mine]].mean(axis=1)
            radial = fit.radial_directions(kind, entry["params"], centroids)
            entry["convex"] = bool(
                np.sum(np.einsum("ij,ij->i", radial, normals[mine]) * areas[mine]) > 0
            )
        neighbours = np.unique(cross[(cross == index).any(axis=1)])
        entry["neighbors"] = [int(n) for n in neighbours if n != index]
        primitives.append(entry)
    others = sum(p["type"] == "other" for p in primitives)
    if others > allowed_other:
        raise PartRejected(
            f"{others} free-form faces but the design allows {allowed_other}: "
            + ", ".join(
                f"{p['occ_tag']}:{p['occ_type']}" for p in primitives if p["type"] == "other"
            )
        )
    return primitives


def build_groups(primitives: list[dict], size: float) -> list[dict]:
    """Merge adjacent CAD faces lying on the very same surface (union-find over neighbours)."""
    parent = list(range(len(primitives)))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for p in primitives:
        for n in p["neighbors"]:
            q = primitives[n]
            if p["type"] == q["type"] and fit.same_surface(
                p["type"], p["params"], q["params"], 1e-7 * size
            ):
                parent[root(n)] = root(p["id"])
    roots = sorted({root(i) for i in range(len(primitives))})
    number = {r: g for g, r in enumerate(roots)}
    groups = []
    for r in roots:
        members = [p for p in primitives if root(p["id"]) == r]
        for p in members:
            p["group"] = number[r]
        groups.append(
            {
                "group": number[r],
                "type": members[0]["type"],
                "face_ids": [p["id"] for p in members],
                "params": max(members, key=lambda p: p["area"])["params"],
                "face_count": sum(p["face_count"] for p in members),
                "area": sum(p["area"] for p in members),
            }
        )
    return groups


def mesh_stats(mesh: WeldedMesh, h: float) -> dict:
    from .occ_mesh import signed_volume

    edges = unique_edges(mesh.faces)
    lengths = np.linalg.norm(mesh.vertices[edges[:, 0]] - mesh.vertices[edges[:, 1]], axis=1)
    areas, _ = face_geometry(mesh.vertices, mesh.faces)
    low, high = mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)
    euler = len(mesh.vertices) - len(edges) + len(mesh.faces)
    return {
        "vertices": len(mesh.vertices),
        "faces": len(mesh.faces),
        "edges": len(edges),
        "mean_edge_length": float(lengths.mean()),
        "edge_length_std": float(lengths.std()),
        "edge_length_min": float(lengths.min()),
        "edge_length_max": float(lengths.max()),
        "size_parameter_h": float(h),
        "bbox": [low.tolist(), high.tolist()],
        "bbox_diagonal": float(np.linalg.norm(high - low)),
        "area": float(areas.sum()),
        "volume": signed_volume(mesh.vertices, mesh.faces),
        "euler_characteristic": int(euler),
        "genus": int((2 - euler) // 2),
        "watertight": True,  # edge_pairs raised otherwise
        "orientation": "outward (counter-clockwise seen from outside)",
        "vertex_dtype": "float64",
    }


def _type_counts(items: list[dict]) -> dict[str, int]:
    counts: dict[str, int] = {}
    for item in items:
        counts[item["type"]] = counts.get(item["type"], 0) + 1
    return counts


def write_part(
    out: Path,
    name: str,
    description: str,
    mesh: WeldedMesh,
    h: float,
    part_seed: int,
    allowed_other: int,
    covers: list[str],
) -> dict:
    """Compute the ground truth, write NAME.ply, NAME.labels.npy, the noise variants and
    NAME.gt.json into ``out``; return the json dict."""
    stats = mesh_stats(mesh, h)
    size = stats["bbox_diagonal"]
    primitives = build_primitives(mesh, size, allowed_other)
    groups = build_groups(primitives, size)
    out.mkdir(parents=True, exist_ok=True)
    write_ply(out / f"{name}.ply", mesh.vertices, mesh.faces)
    np.save(out / f"{name}.labels.npy", mesh.labels.astype(np.int32))
    variant_entries = []
    for suffix, moved, entry, vertex_std in noise_variants(
        mesh.vertices, mesh.faces, stats["mean_edge_length"], part_seed
    ):
        entry = {"file": f"{name}.{suffix}.ply", **entry}
        if vertex_std is not None:
            entry["sigma_per_primitive"] = [
                float(np.sqrt(np.mean(vertex_std[np.unique(mesh.faces[mesh.labels == i])] ** 2)))
                for i in range(len(primitives))
            ]
        write_ply(out / entry["file"], moved, mesh.faces)
        variant_entries.append(entry)
    truth = {
        "name": name,
        "part": name,
        "units": "mm",
        "description": description,
        "covers": covers,
        "generator": f"bench/parts (gmsh {gmsh.__version__}, OpenCASCADE)",
        "mesh_file": f"{name}.ply",
        "labels_file": f"{name}.labels.npy",
        "mesh": stats,
        "num_cad_faces": len(primitives),
        "num_groups": len(groups),
        "cad_face_type_counts": _type_counts(primitives),
        "group_type_counts": _type_counts(groups),
        "primitives": primitives,
        "groups": groups,
        "variants": variant_entries,
    }
    tmp = out / f"{name}.gt.json.tmp"
    tmp.write_text(json.dumps(truth, indent=1))
    tmp.replace(out / f"{name}.gt.json")
    return truth
