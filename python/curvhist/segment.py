"""Segmentation by curvature histogram analysis (paper Section 4.1), computed in Rust.

Edge extraction from histogram valleys (every valley pair as thresholds, Fig. 13), region
growing on triangles, recursion until each submesh is one region (a node the histogram cannot
split is split along its sharp creases, and a curved region by its second curvature), then the
edge faces handed back to the regions by curvature similarity. See ``docs/segmentation.md`` for
the rules, the measurements behind every default and the known weaknesses.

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
from .jsonsafe import json_safe
from .mesh import Mesh, as_mesh
from .report.style import label_colours

#: American spelling of :func:`~curvhist.report.style.label_colours` (curvhist 0.1).
label_colors = label_colours

#: Curvatures that can drive the thresholds (the core's names; an unknown one is refused there).
DRIVERS = ("absmax", "signedmax", "mean")

#: The core's defaults (``SegmentationOptions::default()``), keyed as ``Segmentation.options``.
DEFAULTS: dict = _core.defaults()["segmentation"]
_D = DEFAULTS

#: Curvature input choices of :func:`segment` (``normal_filter``).
NORMAL_FILTERS = ("auto", "none", "bilateral")
#: "auto" filters when the scale rule needs at least this many rings (one-ring curvature noise
#: above ``noise_target`` x 2.2^2, 7.3 kernel widths at the defaults): chosen leave-one-part-out
#: over 3 / 4 / never on 13 parts x 5 noise levels (``docs/segmentation.md``).
FILTER_FROM_RINGS = 4
#: Bilateral normal filtering (Zheng et al. 2011): range width 0.35 (the middle of the 0.2-0.6
#: they recommend), spatial width one centroid spacing, 20 normal passes, 10 vertex passes.
BILATERAL = {"sigma_range": 0.35, "sigma_spatial": 1.0, "normal_passes": 20, "vertex_passes": 10}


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
        return json_safe(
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


def _bilateral(mesh: Mesh) -> Mesh:
    """``mesh`` with its vertices moved to fit bilaterally filtered face normals (same faces)."""
    b = BILATERAL
    filtered = _core.bilateral_filter(
        mesh._core, b["sigma_range"], b["sigma_spatial"], b["normal_passes"], b["vertex_passes"]
    )
    return Mesh(filtered["vertices"], mesh.faces)


def segment(
    mesh: Mesh,
    *,
    curvature: str = _D["curvature"],
    rings: int | None = _D["rings"],
    keep_edges: bool = _D["keep_edges"],
    bounded_growth: bool = _D["bounded_growth"],
    secondary_split: bool = _D["secondary_split"],
    crease_split: bool = _D["crease_split"],
    multiple_thresholds: bool = _D["multiple_thresholds"],
    valley_fraction: float = _D["valley_fraction"],
    noise_target: float = _D["noise_target"],
    max_rings: int = _D["max_rings"],
    min_region_faces: int = _D["min_region_faces"],
    erosion: int | None = _D["erosion"],
    max_depth: int = _D["max_depth"],
    normals: str = _D["normals"],
    bins: int = _D["bins"],
    range: tuple[float, float] = tuple(_D["range"]),  # noqa: A002 - same name as histogram()
    bandwidth: float = _D["bandwidth"],
    window: int = _D["window"],
    refine: str | None = _D["refine"],
    refine_smoothness: float = _D["refine_smoothness"],
    refine_merge: bool = _D["refine_merge"],
    refine_boundary: bool = _D["refine_boundary"],
    refine_split: bool = _D["refine_split"],
    refine_level: float = _D["refine_level"],
    refine_fit_points: int = _D["refine_fit_points"],
    normal_filter: str = "auto",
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
    refine_level : float in (0, 0.5), default 0.001
        One-sided level of the fit tests: a region that is one primitive with the measured
        noise fails with this probability.
    refine_fit_points : int >= 10, default 300
        Vertices each fit of the refinement uses (a strided subsample).
    normal_filter : {"auto", "none", "bilateral"}, default "auto"
        Segment a copy of the mesh smoothed by bilateral normal filtering (Zheng et al. 2011;
        creases kept) instead of the mesh itself. "auto": only when ``rings`` is None and the
        scale rule needs at least :data:`FILTER_FROM_RINGS` rings (noise about 0.3 of an edge
        and above: one-primitive share 0.54 -> 0.67 there, ``docs/segmentation.md``). The
        labels refer to the faces of ``mesh`` either way.

    Returns
    -------
    Segmentation

    The defaults are the core's (:data:`DEFAULTS`). Raises ``ValueError`` for invalid options
    (checked once, in the core), ``TypeError`` when ``mesh`` is not a Mesh.
    """
    mesh = as_mesh(mesh)
    if not isinstance(mesh, Mesh):
        raise TypeError(
            f"mesh must be a curvhist.Mesh (see curvhist.load), got {type(mesh).__name__}"
        )
    if normal_filter not in NORMAL_FILTERS:
        raise ValueError(
            f"unknown normal_filter {normal_filter!r}: expected one of {NORMAL_FILTERS}"
        )
    lo, hi = range
    refine = "none" if refine is None else refine
    start = time.perf_counter()
    core_options = dict(
        curvature=curvature,
        rings=rings,
        keep_edges=keep_edges,
        bounded_growth=bounded_growth,
        secondary_split=secondary_split,
        crease_split=crease_split,
        multiple_thresholds=multiple_thresholds,
        valley_fraction=valley_fraction,
        noise_target=noise_target,
        max_rings=max_rings,
        min_region_faces=min_region_faces,
        erosion=erosion,
        max_depth=max_depth,
        normals=normals,
        bins=bins,
        lo=lo,
        hi=hi,
        bandwidth=bandwidth,
        window=window,
        refine=refine,
        refine_smoothness=refine_smoothness,
        refine_merge=refine_merge,
        refine_boundary=refine_boundary,
        refine_split=refine_split,
        refine_level=refine_level,
        refine_fit_points=refine_fit_points,
    )
    filtered = normal_filter == "bilateral"
    out = _core.segment((_bilateral(mesh) if filtered else mesh)._core, **core_options)
    # "auto" learns the rings the scale rule needs from the segmentation of the mesh itself.
    if normal_filter == "auto" and rings is None and int(out["rings"]) >= FILTER_FROM_RINGS:
        filtered = True
        out = _core.segment(_bilateral(mesh)._core, **core_options)
    out["options"] = {**out["options"], "normal_filter": "bilateral" if filtered else "none"}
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
        options=out["options"],
        seconds=seconds,
        region_types=list(out["region_type"]) if "region_type" in out else None,
        noise_sigma=float(out.get("noise_sigma", float("nan"))),
    )


def write_segmentation(segmentation: Segmentation, mesh: Mesh, directory) -> dict[str, Path]:
    """Write ``labels.npy``, ``segments.ply`` (per-face ``red green blue`` uchar and ``label``
    int) and ``segments.json`` into ``directory`` (a path or a held
    :class:`~curvhist.output_folder.OutputFolder`), which then holds these three files and
    nothing else: they are written into a staging folder and swapped in whole."""
    from .output_folder import held

    with held(directory) as folder:
        paths = _write_segmentation_files(segmentation, mesh, folder.staging)
        folder.commit()
    return {kind: folder.path / path.name for kind, path in paths.items()}


def _write_segmentation_files(segmentation: Segmentation, mesh: Mesh, directory: Path):
    from .io import atomic_path, write_ply

    paths = {
        "labels": directory / "labels.npy",
        "ply": directory / "segments.ply",
        "json": directory / "segments.json",
    }
    labels = segmentation.labels.astype(np.int32)
    colours = label_colours(labels)
    with atomic_path(paths["labels"]) as temporary, open(temporary, "wb") as stream:
        np.save(stream, labels)
    write_ply(
        paths["ply"],
        mesh.vertices,
        mesh.faces,
        face_properties={
            "red": colours[:, 0],
            "green": colours[:, 1],
            "blue": colours[:, 2],
            "label": labels,
        },
    )
    summary = segmentation.to_dict()
    summary["mesh"] = mesh.source
    with atomic_path(paths["json"]) as temporary:
        temporary.write_text(json.dumps(summary, indent=1) + "\n")
    return paths
