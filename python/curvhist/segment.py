"""Segmentation by curvature histogram analysis (paper Section 4.1), computed in Rust.

Edge extraction from histogram valleys (every valley pair as thresholds, Fig. 13), region
growing on triangles, recursion until each submesh is one region, then the edge faces handed
back to the regions by curvature similarity. See ``docs/segmentation.md`` for the rules, the
measurements behind every default and the known weaknesses.

Example::

    import curvhist
    seg = curvhist.segment(curvhist.load("part.ply"))
    seg.labels          # (F,) int32, one region per face
    seg.regions[0]      # Region(label=0, face_count=..., area=..., neighbours=(...))
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from . import _core
from .histogram import DEFAULT_BANDWIDTH, DEFAULT_BINS, DEFAULT_RANGE
from .mesh import Mesh

#: Curvatures that can drive the thresholds.
DRIVERS = ("absmax", "signedmax", "mean")


@dataclass(frozen=True)
class Region:
    """One region of a segmentation.

    Attributes
    ----------
    label : int
        The value in :attr:`Segmentation.labels`.
    face_count, core_face_count : int
        Faces in the region, and before the edge faces were handed back.
    area : float
        In mesh units squared.
    vertex_count : int
        Distinct vertices of its faces (vertices on a border count in every region they touch).
    mean_value : float
        Mean normalized driving curvature of its core faces (NaN for edge islands).
    neighbours : tuple of int
        Labels of the regions sharing an edge with it: the region adjacency graph.
    node : int
        The recursion-tree leaf it came from, -1 for an island of edge faces touching no region.
    """

    label: int
    face_count: int
    core_face_count: int
    area: float
    vertex_count: int
    mean_value: float
    neighbours: tuple[int, ...]
    node: int


@dataclass
class Segmentation:
    """Result of :func:`segment`.

    Attributes
    ----------
    labels : (F,) int32
        Region label per face, ``0..len(regions)-1``; -1 (edge face) only with ``keep_edges``.
    regions : list of Region
        Indexed by label.
    tree : list of dict
        The recursion (Fig. 26), one dict per node in depth-first order: ``id``, ``parent``,
        ``depth``, ``face_count``, ``vertex_count``, the histogram summary ``peaks``,
        ``valleys``, ``mean``, ``std`` (normalized curvature), the ``thresholds`` used,
        ``uniform_intervals``, ``candidates`` and ``real_regions`` (connected candidate regions
        and how many were big enough), ``edge_faces``, ``children``, ``region`` (leaves),
        ``secondary`` (split by the second curvature), ``creases`` (split along creases, its
        children the crease-bounded patches) and ``outcome`` (``split``, ``single_region``,
        ``no_threshold``, ``depth_limit``, ``too_small``).
    values : (V,) float64
        The per-vertex normalized driving curvature the thresholds were applied to.
    rings : int
        Curvature estimator rings used (chosen from the histogram unless given).
    noise_one_ring, noise_used : float
        Noise of the dominant histogram peak of the one-ring and of the used values, in kernel
        widths h (NaN when not measured).
    options : dict
        The options of the call.
    seconds : float
        Wall time of the Rust call (curvature included).
    region_types : list of str or None
        With ``refine="fit"``: per region the fitted type, "other" when its fit failed the
        noise test (free form, or a mixed region that could not be split).
    noise_sigma : float
        With ``refine="fit"``: the mesh's vertex noise sigma (mesh units) the test used.
    """

    labels: np.ndarray
    regions: list[Region]
    tree: list[dict]
    values: np.ndarray
    rings: int
    noise_one_ring: float
    noise_used: float
    options: dict = field(default_factory=dict)
    seconds: float = float("nan")
    region_types: list[str] | None = None
    noise_sigma: float = float("nan")

    @property
    def region_count(self) -> int:
        return len(self.regions)

    def to_dict(self) -> dict:
        """JSON-ready summary: options, scale, regions, recursion tree (no per-face arrays)."""
        return _json_safe(
            {
                "region_count": self.region_count,
                "edge_face_count": int(np.count_nonzero(self.labels < 0)),
                "face_count": int(len(self.labels)),
                "rings": self.rings,
                "noise_one_ring_h": self.noise_one_ring,
                "noise_used_h": self.noise_used,
                "noise_sigma": self.noise_sigma,
                "region_types": self.region_types,
                "seconds": self.seconds,
                "options": self.options,
                "regions": [asdict(r) for r in self.regions],
                "tree": self.tree,
            }
        )


def segment(
    mesh: Mesh,
    *,
    curvature: str = "mean",
    rings: int | None = None,
    keep_edges: bool = False,
    bounded_growth: bool = True,
    secondary_split: bool = True,
    crease_split: bool = True,
    multiple_thresholds: bool = True,
    valley_fraction: float = 0.3,
    noise_target: float = 1.5,
    max_rings: int = 5,
    min_region_faces: int = 10,
    erosion: int | None = None,
    max_depth: int = 12,
    normals: str = "max",
    bins: int = DEFAULT_BINS,
    range: tuple[float, float] = DEFAULT_RANGE,  # noqa: A002 - same name as histogram()
    bandwidth: float = DEFAULT_BANDWIDTH,
    window: int = 3,
    refine: str | None = "fit",
    refine_smoothness: float = 2.0,
    refine_merge: bool = True,
    refine_boundary: bool = True,
    refine_split: bool = True,
) -> Segmentation:
    """Segment ``mesh`` into regions of one primitive each (paper Section 4.1).

    Parameters
    ----------
    mesh : Mesh
    curvature : {"mean", "signedmax", "absmax"}, default "mean"
        Normalized curvature driving the thresholds: the mean curvature (the paper's), the
        principal curvature of largest magnitude with its sign, or ``max(|kmin|, |kmax|)``.
        Mean measured best in F1 on the synthetic set (``docs/segmentation.md``).
    rings : int or None, default None
        Curvature estimator rings. None lets the histogram choose: the one-ring noise of the
        dominant peak, in kernel widths, is brought under ``noise_target`` at about 2.2 per
        extra ring, up to ``max_rings``.
    keep_edges : bool, default False
        Leave edge faces labelled -1 (the paper's edge extraction, Fig. 23a) instead of handing
        them back to the most similar adjacent region.
    bounded_growth : bool, default True
        Hand edge faces back first only to regions whose homogeneous interval holds their
        value; connected leftovers of at least ``min_region_faces`` faces become regions (narrow
        fillets and strips without interior), the rest join the most similar neighbour.
    secondary_split : bool, default True
        Where the driving curvature does not split a submesh, try a second one: the signed
        largest principal curvature for 'mean', the other (smaller) principal curvature for
        'signedmax' and 'absmax' (which separates a sphere or torus from a tangent cylinder of
        the same radius).
    crease_split : bool, default True
        Split the mesh along sharp creases first (adjacent face normals more than
        ``20 deg + 4 x`` their median angle apart): each crease-bounded patch is refined by the
        histogram recursion, and a patch too small for a histogram is a region of its own
        (sparse CAD tessellations, whose planes are a few long triangles).
    multiple_thresholds : bool, default True
        Every valley pair as thresholds (Fig. 13); False uses only the extreme pair (Fig. 12).
    valley_fraction : float in (0, 1], default 0.3
        Valleys deeper than this fraction of the dominant peak may be thresholds; raising it
        accepts shallower valleys (more splits).
    noise_target : float > 0, default 1.5
        Curvature noise the scale choice aims at, in kernel widths h; lowering it picks wider
        rings (less noise, wider edge bands).
    max_rings : int in [1, 16], default 5
    min_region_faces : int >= 1, default 10
        A candidate region counts when at least this many faces lie more than ``erosion`` face
        steps inside it; raising it drops small features and thin strips.
    erosion : int or None, default None (= 2)
        Face steps of that interior test.
    max_depth : int, default 12
        Recursion depth limit, a safeguard (on the synthetic set the trees go 1-3 levels deep).
    normals, bins, range, bandwidth, window
        Curvature normal weighting and the histogram (as :func:`curvhist.histogram`) and
        extremum window of each recursion step.
    refine : {"fit", "none"}, default "fit"
        "fit": the histogram regions are verified by fitted primitives (noise test, merge of
        regions that are one primitive, boundary faces to the primitive that explains them,
        free forms typed "other"; ``docs/segmentation.md``). "none": the paper's
        histogram-only segmentation. Ignored with ``keep_edges``.
    refine_smoothness, refine_merge, refine_boundary, refine_split
        Potts weight of the boundary step (default 2), and whether to merge / move boundaries /
        split regions that fail the fit test.

    Returns
    -------
    Segmentation

    Raises ``ValueError`` for invalid options, ``TypeError`` when ``mesh`` is not a Mesh.
    """
    if not isinstance(mesh, Mesh):
        raise TypeError(
            f"mesh must be a curvhist.Mesh (see curvhist.load), got {type(mesh).__name__}"
        )
    if curvature not in DRIVERS:
        raise ValueError(f"unknown curvature {curvature!r}: expected one of {DRIVERS}")
    for name, value, low in (
        ("min_region_faces", min_region_faces, 1),
        ("max_rings", max_rings, 1),
        ("max_depth", max_depth, 0),
        ("bins", bins, 3),
        ("window", window, 0),
    ):
        _check_int(name, value, low)
    if rings is not None:
        _check_int("rings", rings, 1)
    if erosion is not None:
        _check_int("erosion", erosion, 0)
    refine = "none" if refine is None else refine
    if refine not in ("fit", "none"):
        raise ValueError(f"unknown refine {refine!r}: expected 'fit' or 'none'")
    lo, hi = (float(x) for x in range)
    options = {
        "curvature": curvature,
        "rings": rings,
        "keep_edges": bool(keep_edges),
        "bounded_growth": bool(bounded_growth),
        "secondary_split": bool(secondary_split),
        "crease_split": bool(crease_split),
        "multiple_thresholds": bool(multiple_thresholds),
        "valley_fraction": float(valley_fraction),
        "noise_target": float(noise_target),
        "max_rings": int(max_rings),
        "min_region_faces": int(min_region_faces),
        "erosion": erosion,
        "max_depth": int(max_depth),
        "normals": normals,
        "bins": int(bins),
        "range": [lo, hi],
        "bandwidth": float(bandwidth),
        "window": int(window),
        "refine": refine,
        "refine_smoothness": float(refine_smoothness),
        "refine_merge": bool(refine_merge),
        "refine_boundary": bool(refine_boundary),
        "refine_split": bool(refine_split),
    }
    start = time.perf_counter()
    out = _core.segment(
        mesh._core,
        curvature,
        int(bins),
        lo,
        hi,
        float(bandwidth),
        int(window),
        float(valley_fraction),
        bool(multiple_thresholds),
        None if rings is None else int(rings),
        float(noise_target),
        int(max_rings),
        normals,
        int(min_region_faces),
        None if erosion is None else int(erosion),
        int(max_depth),
        bool(keep_edges),
        bool(bounded_growth),
        bool(secondary_split),
        bool(crease_split),
        refine=refine,
        refine_smoothness=float(refine_smoothness),
        refine_merge=bool(refine_merge),
        refine_boundary=bool(refine_boundary),
        refine_split=bool(refine_split),
    )
    seconds = time.perf_counter() - start
    offsets, indices = out["neighbor_offsets"], out["neighbor_indices"]
    regions = [
        Region(
            label=int(out["region_label"][i]),
            face_count=int(out["region_faces"][i]),
            core_face_count=int(out["region_core_faces"][i]),
            area=float(out["region_area"][i]),
            vertex_count=int(out["region_vertices"][i]),
            mean_value=float(out["region_mean_value"][i]),
            neighbours=tuple(int(n) for n in indices[offsets[i] : offsets[i + 1]]),
            node=int(out["region_node"][i]),
        )
        for i in np.arange(len(out["region_label"]))
    ]
    return Segmentation(
        labels=out["labels"],
        regions=regions,
        tree=out["tree"],
        values=out["values"],
        rings=int(out["rings"]),
        noise_one_ring=float(out["noise_one_ring"]),
        noise_used=float(out["noise_used"]),
        options=options,
        seconds=seconds,
        region_types=list(out["region_type"]) if "region_type" in out else None,
        noise_sigma=float(out.get("noise_sigma", float("nan"))),
    )


def _check_int(name: str, value, low: int) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")


def label_colors(labels: np.ndarray) -> np.ndarray:
    """(F, 3) uint8 colours: a fixed, well-spread colour per label (golden-ratio hues), grey
    for -1. Deterministic, so the same labels always look the same."""
    labels = np.asarray(labels)
    hue = (np.maximum(labels, 0) * 0.618033988749895) % 1.0
    sat = np.where(labels % 2 == 0, 0.65, 0.9)
    val = np.where(labels % 3 == 0, 0.95, 0.8)
    i = np.floor(hue * 6).astype(int) % 6
    f = hue * 6 - np.floor(hue * 6)
    p, q, t = val * (1 - sat), val * (1 - f * sat), val * (1 - (1 - f) * sat)
    choices = [(val, t, p), (q, val, p), (p, val, t), (p, q, val), (t, p, val), (val, p, q)]
    rgb = np.zeros((len(labels), 3))
    for k, (r, g, b) in enumerate(choices):
        mask = i == k
        rgb[mask] = np.stack([r[mask], g[mask], b[mask]], axis=1)
    rgb[labels < 0] = 0.5
    return np.round(rgb * 255).astype(np.uint8)


def write_segmentation(segmentation: Segmentation, mesh: Mesh, directory) -> dict[str, Path]:
    """Write ``labels.npy``, ``segments.ply`` (per-face ``red green blue`` uchar and ``label``
    int) and ``segments.json`` into ``directory``; each file appears whole or not at all."""
    from .io import atomic_path, write_ply

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    paths = {
        "labels": directory / "labels.npy",
        "ply": directory / "segments.ply",
        "json": directory / "segments.json",
    }
    labels = segmentation.labels.astype(np.int32)
    colors = label_colors(labels)
    with atomic_path(paths["labels"]) as temporary, open(temporary, "wb") as stream:
        np.save(stream, labels)
    write_ply(
        paths["ply"],
        mesh.vertices,
        mesh.faces,
        face_properties={
            "red": colors[:, 0],
            "green": colors[:, 1],
            "blue": colors[:, 2],
            "label": labels,
        },
    )
    summary = segmentation.to_dict()
    summary["mesh"] = mesh.source
    with atomic_path(paths["json"]) as temporary:
        temporary.write_text(json.dumps(summary, indent=1) + "\n")
    return paths


def _json_safe(value):
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return value if np.isfinite(value) else None
    if isinstance(value, np.ndarray):
        return _json_safe(value.tolist())
    return value
