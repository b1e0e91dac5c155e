"""The measurement sheet of one part: the pipeline's regions and primitives, each region refitted
by least squares and measured (:mod:`.measure`), every related pair measured."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .measure import RegionMeasure, measure_region, pair_feature, region_features, related_pairs
from .regions import RegionIndex


@dataclass
class Sheet:
    """A measured part: its mesh, per-face labels, region measures (by label), neighbours
    (by label), features, the pooled noise sigma of the pipeline and the stage timings."""

    mesh: object
    labels: np.ndarray
    regions: dict[int, RegionMeasure]
    neighbours: dict[int, tuple]
    features: list[dict]
    noise_sigma: float
    timings: dict = field(default_factory=dict)
    #: The nominal surface for nearest-point queries: a golden part's fitted primitives
    #: (:mod:`.golden`), or the mesh's triangles once an inspection has built them; None: built
    #: from ``mesh`` when the sheet first serves as a nominal.
    surface: object = None
    #: The regions of ``labels`` (:class:`~.regions.RegionIndex`); None: built when asked.
    index: object = None

    def region_index(self):
        """The :class:`~.regions.RegionIndex` of the labels (built once)."""
        if self.index is None:
            self.index = RegionIndex(self.mesh.faces, self.labels, self.mesh.vertex_count)
        return self.index


def _timed(timings: dict, stage: str, function, *args, **kwargs):
    start = time.perf_counter()
    result = function(*args, **kwargs)
    timings[stage] = timings.get(stage, 0.0) + time.perf_counter() - start
    return result


def region_primitives(mesh, timings: dict, labels=None, analysis=None):
    """(labels, primitive dicts, neighbours) from the pipeline: segmentation (or ``labels``)
    then the primitives on the 3-ring curvature; or those of ``analysis``, a
    :class:`~curvhist.pipeline.PipelineResult` of this mesh with both (what ``analyze`` has
    just computed is not computed again)."""
    from ..pipeline import label_regions
    from ..primitives import primitives
    from ..segment import segment

    reused = analysis is not None and labels is None
    if reused and (analysis.segmentation is None or analysis.primitives is None):
        raise ValueError("the analysis has no segmentation or no primitives to inspect")
    if reused:
        segmentation, found = analysis.segmentation, analysis.primitives
    elif labels is None:
        segmentation = _timed(timings, "segmentation", segment, mesh)
    else:
        segmentation = label_regions(mesh, labels, "labels")
    if not reused:
        found = _timed(timings, "primitives", primitives, mesh, segmentation)
    neighbours = {
        int(r.label): tuple(getattr(r, "neighbours", ()) or ()) for r in segmentation.regions
    }
    if not any(neighbours.values()):
        neighbours = face_adjacency_neighbours(mesh, found.labels)
    return (
        np.asarray(found.labels),
        [p.to_dict() | {"params": p.params} for p in found],
        (
            neighbours,
            found.noise_sigma,
        ),
    )


def face_adjacency_neighbours(mesh, labels: np.ndarray) -> dict[int, tuple]:
    """Regions sharing a vertex, from the labels alone (when the segmentation gave none)."""
    faces = mesh.faces
    pairs = set()
    order = np.argsort(faces.ravel(), kind="stable")
    vertex = faces.ravel()[order]
    label = np.repeat(labels, 3)[order]
    starts = np.flatnonzero(np.r_[True, vertex[1:] != vertex[:-1]])
    for group in np.split(label, starts[1:]):
        present = np.unique(group[group >= 0])
        for i, a in enumerate(present):
            for b in present[i + 1 :]:
                pairs.add((int(a), int(b)))
    neighbours: dict[int, list] = {}
    for a, b in pairs:
        neighbours.setdefault(a, []).append(b)
        neighbours.setdefault(b, []).append(a)
    return {k: tuple(sorted(v)) for k, v in neighbours.items()}


def measure_part(mesh, labels=None, *, analysis=None, nominal=False, features=True) -> Sheet:
    """Segment (unless ``labels``; or take the regions and primitives of ``analysis``, the
    :class:`~curvhist.pipeline.PipelineResult` of ``mesh``), fit, refit and measure every
    region and related pair. ``nominal``: the part is a nominal, whose pair relations get
    their uncertainty only when a scan matches them (:func:`~.measure.settle_uncertainty`).
    ``features=False``: the regions only, no feature list (a scan inspected against a
    nominal is measured feature by feature on the nominal's list, :func:`~.compare.feature_rows`;
    its own list of a rook scan's 1,700 pair relations, each with its Monte Carlo uncertainty,
    was 4 % of a 1M/1M inspection and unused)."""
    timings: dict = {}
    labels, found, (neighbours, noise) = region_primitives(mesh, timings, labels, analysis)
    start = time.perf_counter()
    index = RegionIndex(mesh.faces, labels, mesh.vertex_count)
    regions = {}
    for primitive in found:
        measured = measure_region(mesh, index, primitive)
        if measured is not None:
            regions[measured.label] = measured
    timings["refit"] = time.perf_counter() - start
    listed = _timed(timings, "measure", _features, regions, neighbours, nominal) if features else []
    return Sheet(mesh, labels, regions, neighbours, listed, noise, timings, index=index)


def _features(regions: dict, neighbours: dict, deferred: bool) -> list[dict]:
    """Size and form features of every region, then every related pair's relations."""
    features = []
    for label in sorted(regions):
        features += region_features(regions[label])
    for a, b, kinds in related_pairs(regions, neighbours):
        features += [pair_feature(kind, a, b, deferred=deferred) for kind in kinds]
    return features


def feature_id(kind: str, labels, prefix: str = "R") -> str:
    return f"{kind}:" + "-".join(f"{prefix}{int(label)}" for label in labels)


def region_summary(region: RegionMeasure) -> dict:
    """The region's row of ``inspect.json``: type, fitted parameters, area, points, noise."""
    return {
        "label": region.label,
        "type": region.type,
        "params": {k: np.asarray(v).tolist() for k, v in region.fit.params.items()},
        "area": region.area,
        "point_count": region.fit.count,
        "length": region.length,
        "width": region.width,
        "fit_sigma": region.fit.sigma,
        "noise_sigma": region.noise_sigma,
        "interior_rings": region.rings,
        "form": {k: region.form[k] for k in ("kind", "value", "rms", "rms_raw", "method")},
    }
