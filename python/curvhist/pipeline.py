"""The whole job, stage by stage: load -> topology -> curvature -> histograms -> analysis ->
segmentation -> primitives -> quality.

Each stage is one call into its module; :func:`analyze` times them and keeps every result in
one :class:`Analysis`. Writing results is :mod:`curvhist.report`'s job.

Segmentation, primitives and quality are optional fields of :class:`Analysis`: the report
renders whatever is there. :func:`label_regions` turns given per-face labels (ground truth, a
file from another tool) into the shape of a segmentation.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .curvature import CURVATURE_NAMES, Curvature, curvature
from .histogram import DEFAULT_BANDWIDTH, DEFAULT_BINS, DEFAULT_RANGE, Histogram, histogram
from .mesh import Mesh, as_mesh


@dataclass
class Analysis:
    """Results of :func:`analyze`: the mesh, its curvature, one histogram per curvature
    (normalized, Section 3.1) and the wall time of each stage in seconds.

    Optional results (``None`` when the stage did not run), rendered by the report:

    segmentation
        An object with ``labels`` ((F,) int, one region per face, -1 = edge face) and
        ``regions`` (objects or dicts with ``label``, ``face_count``, ``area`` and optionally
        ``vertex_count``, ``neighbours``): :func:`curvhist.segment`'s result or
        :func:`label_regions`. Its ``options["curvature"]`` and the ``thresholds`` of its root
        ``tree`` node, when present, are drawn on the histogram of that curvature.
    primitives
        A list of primitives (objects or dicts with the keys of ``primitives.json``: ``label``,
        ``type``, ``params``, ``rms``, ``inlier_share``, ``tolerances``, ``noise_sigma``, and
        optionally ``quality_coefficient``, ``sigma_min``, ``sigma_max``, ``sigma_mean``,
        ``reason``), matched to regions by ``label``.
    quality
        An object or dict with at least ``verdict`` (``good``, ``middle``, ``bad``); every other
        field is copied into the report.
    """

    mesh: Mesh
    curvature: Curvature
    histograms: dict[str, Histogram]
    timings: dict[str, float] = field(default_factory=dict)
    segmentation: Any = None
    primitives: list | None = None
    quality: Any = None


class _Stopwatch:
    """Times stages; tells ``progress`` (an object with ``start(stage)`` and
    ``finish(stage, seconds)``, see :mod:`curvhist.progress`) when each starts and ends."""

    def __init__(self, progress=None):
        self.timings: dict[str, float] = {}
        self.progress = progress

    def run(self, stage: str, function, *args, **kwargs):
        if self.progress is not None:
            self.progress.start(stage)
        start = time.perf_counter()
        result = function(*args, **kwargs)
        seconds = time.perf_counter() - start
        self.timings[stage] = self.timings.get(stage, 0.0) + seconds
        if self.progress is not None:
            self.progress.finish(stage, seconds)
        return result


def analyze(
    source: Mesh | str | os.PathLike,
    *,
    rings: int = 1,
    bins: int = DEFAULT_BINS,
    range: tuple[float, float] = DEFAULT_RANGE,  # noqa: A002
    bandwidth: float = DEFAULT_BANDWIDTH,
    labels=None,
    labels_source: str = "labels",
    segment_regions: bool = True,
    fit_primitives: bool = True,
    progress=None,
) -> Analysis:
    """Run the pipeline on a mesh or a mesh file; see :class:`Analysis`.

    Stages: load, topology, curvature (``rings``), the four normalized histograms and their
    analysis, then the regions: ``labels`` (one integer per face, e.g. ground truth) when
    given (described as ``labels_source`` in the report), else :func:`curvhist.segment` unless
    ``segment_regions`` is off; then, unless
    ``fit_primitives`` is off, :func:`curvhist.primitives` and :func:`curvhist.quality` on
    those regions. ``progress``: optional stage listener (:class:`curvhist.progress.Progress`).
    """
    from .primitives import DEFAULT_RINGS as FIT_RINGS
    from .primitives import primitives
    from .quality import quality
    from .segment import segment

    watch = _Stopwatch(progress)
    mesh = source if isinstance(source, Mesh) else watch.run("load", as_mesh, source)
    watch.run("topology", lambda: mesh.topology)
    curv = watch.run("curvature", curvature, mesh, rings=rings)
    histograms = watch.run(
        "histograms",
        lambda: {
            name: histogram(curv.normalized(name), bins, range, bandwidth)
            for name in CURVATURE_NAMES
        },
    )
    analysis = Analysis(mesh, curv, histograms, watch.timings)
    if labels is not None:
        analysis.segmentation = watch.run("regions", label_regions, mesh, labels, labels_source)
    elif segment_regions:
        analysis.segmentation = watch.run("segmentation", segment, mesh)
    if analysis.segmentation is not None and fit_primitives:
        # One wider-scale curvature serves both the type detection and the quality histograms.
        fit_curv = watch.run("primitives", curvature, mesh, rings=FIT_RINGS)
        found = watch.run("primitives", primitives, mesh, analysis.segmentation, curv=fit_curv)
        analysis.primitives = found
        analysis.quality = watch.run(
            "quality", quality, mesh, analysis.segmentation, found=found, curv=fit_curv
        )
    return analysis


def add_driver_histogram(analysis: Analysis) -> str | None:
    """Make sure the curvature the segmentation thresholded has a histogram to draw its
    thresholds on: when ``analysis.segmentation`` names a curvature (``options["curvature"]``)
    that is not one of ``analysis.histograms`` (e.g. ``absmax``) and carries its per-vertex
    normalized ``values``, its histogram is computed with the same bins, range and bandwidth
    and added under that name (timed into ``histograms``). Returns the name, or None."""
    seg = analysis.segmentation
    options = getattr(seg, "options", None) or {}
    driver = options.get("curvature") if isinstance(options, dict) else None
    values = getattr(seg, "values", None)
    if not driver or driver in analysis.histograms or values is None or not analysis.histograms:
        return driver if driver in analysis.histograms else None
    like = next(iter(analysis.histograms.values()))
    start = time.perf_counter()
    analysis.histograms[driver] = histogram(
        values,
        len(like.centers),
        (float(like.centers[0]), float(like.centers[-1])),
        like.bandwidth,
    )
    analysis.timings["histograms"] = (
        analysis.timings.get("histograms", 0.0) + time.perf_counter() - start
    )
    return driver


def _vertex_counts(mesh: Mesh, labels, inside, size: int) -> np.ndarray:
    """Distinct vertices per label. A vertex whose faces all carry one label counts once for
    it (smallest and largest incident label agree); only the few vertices on region borders
    go through a sort of their (label, vertex) pairs."""
    corners = mesh.faces[inside]
    corner_labels = np.repeat(labels[inside], 3)
    lowest = np.full(mesh.vertex_count, np.iinfo(np.int32).max, np.int32)
    highest = np.full(mesh.vertex_count, -1, np.int32)
    np.minimum.at(lowest, corners.ravel(), corner_labels)
    np.maximum.at(highest, corners.ravel(), corner_labels)
    single = (highest >= 0) & (lowest == highest)
    counts = np.bincount(lowest[single], minlength=size)
    border = ~single[corners.ravel()]
    pair = corner_labels[border].astype(np.int64) * mesh.vertex_count + corners.ravel()[border]
    owners = np.unique(pair) // mesh.vertex_count
    return counts + np.bincount(owners, minlength=size)


@dataclass(frozen=True)
class LabelRegion:
    """One region of :class:`LabelSegmentation` (the fields of ``curvhist.segment``'s)."""

    label: int
    face_count: int
    area: float
    vertex_count: int


@dataclass
class LabelSegmentation:
    """Regions given by per-face labels rather than computed: see :func:`label_regions`."""

    labels: np.ndarray
    regions: list[LabelRegion]
    source: str = "labels"
    options: dict = field(default_factory=dict)
    tree: list = field(default_factory=list)


def label_regions(mesh: Mesh, labels, source: str = "labels") -> LabelSegmentation:
    """Regions from per-face labels: one region per distinct label >= 0 (negative = no region).

    Face counts and areas by ``bincount``, vertex counts from the distinct (label, vertex)
    pairs; linear in the faces apart from one sort. Raises ``ValueError`` when ``labels`` is
    not one integer per face.
    """
    labels = np.asarray(labels)
    if labels.shape != (mesh.face_count,):
        raise ValueError(
            f"labels must hold one value per face ({mesh.face_count}), got shape {labels.shape}"
        )
    if labels.dtype.kind not in "iu":
        if labels.dtype.kind != "f" or not np.all(np.isfinite(labels) & (labels == labels // 1)):
            raise ValueError(f"labels must be integers, got {labels.dtype}")
    labels = labels.astype(np.int32)
    inside = labels >= 0
    size = int(labels.max(initial=-1)) + 1
    faces = np.bincount(labels[inside], minlength=size)
    area = np.bincount(labels[inside], weights=mesh.face_areas()[inside], minlength=size)
    vertices = _vertex_counts(mesh, labels, inside, size)
    regions = [
        LabelRegion(int(k), int(faces[k]), float(area[k]), int(vertices[k]))
        for k in np.flatnonzero(faces)
    ]
    return LabelSegmentation(labels, regions, source)
