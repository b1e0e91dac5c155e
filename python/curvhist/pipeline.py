"""The whole job, stage by stage: load -> topology -> curvature -> histograms (and their
analysis: peaks, valleys, mixture) -> segmentation -> primitives -> quality.

Each stage is one call into its module; :func:`analyze` times them and keeps every result in
one :class:`PipelineResult`. Writing results is :mod:`curvhist.report`'s job.

Segmentation, primitives and quality are optional fields of :class:`PipelineResult`: the
report renders whatever is there. :func:`label_regions` turns given per-face labels (ground
truth, a file from another tool) into the shape of a segmentation.

"Analysis" in curvhist means the histogram analysis (Section 3.2: peaks, valleys, mixture);
the pipeline's result was called ``Analysis`` before 0.2 and that name still imports.
"""

from __future__ import annotations

import functools
import os
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .curvature import CURVATURE_NAMES, Curvature, curvature
from .geometry import sorted_distinct
from .histogram import DEFAULT_BANDWIDTH, DEFAULT_BINS, DEFAULT_RANGE, Histogram, histogram
from .labels import as_labels
from .mesh import Mesh, as_mesh, check_curvature_defined, load


@dataclass
class PipelineResult:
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


#: The former name of :class:`PipelineResult` (curvhist 0.1), kept for existing code.
Analysis = PipelineResult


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
    refine: str | None = None,
    weld_tolerance: float | None = None,
    fit_primitives: bool = True,
    progress=None,
    on_curvature_ready=None,
    keep_curvature: bool = True,
) -> PipelineResult:
    """Run the pipeline on a mesh or a mesh file; see :class:`PipelineResult`.

    Stages: load, topology, curvature (``rings``), the four normalized histograms and their
    analysis, then the regions: ``labels`` (one integer per face, e.g. ground truth) when
    given (described as ``labels_source`` in the report), else :func:`curvhist.segment` unless
    ``segment_regions`` is off (``refine``: as for :func:`curvhist.segment`, its default when
    None); then, unless
    ``fit_primitives`` is off, :func:`curvhist.primitives` and :func:`curvhist.quality` on
    those regions. ``weld_tolerance``: as for :func:`curvhist.load`, when ``source`` is a path.
    ``progress``: optional stage listener (:class:`curvhist.progress.Progress`).
    ``on_curvature_ready``: optional function called with the result so far (mesh, curvature,
    histograms) before the regions are computed, e.g. to start writing files meanwhile
    (:class:`curvhist.report.writer.EarlyWrites`). ``keep_curvature`` False: once
    ``on_curvature_ready`` has returned, ``result.curvature`` keeps only its mean curvature
    (:meth:`~curvhist.curvature.Curvature.mean_only`), so that the one-ring curvature is freed
    before the segmentation computes its wider scale instead of being held beside it (for a
    caller that wrote the rest already, as the ``analyze`` command's ``curvature.npz``: 47 of
    the 335 bytes per triangle of its peak at 1M triangles).
    """
    from .primitives import DEFAULT_RINGS as FIT_RINGS
    from .primitives import primitives
    from .quality import quality
    from .segment import segment

    _return_freed_memory()
    watch = _Stopwatch(progress)
    if isinstance(source, Mesh):
        mesh = source
    elif isinstance(source, (str, os.PathLike)):
        mesh = watch.run("load", load, source, weld_tolerance=weld_tolerance)
    else:
        mesh = watch.run("load", as_mesh, source)
    watch.run("topology", lambda: mesh.topology)
    check_curvature_defined(mesh)
    with _shared_curvature(mesh):
        curv = watch.run("curvature", curvature, mesh, rings=rings)
        histograms = watch.run(
            "histograms",
            lambda: {
                name: histogram(curv.normalized(name), bins, range, bandwidth)
                for name in CURVATURE_NAMES
            },
        )
        result = PipelineResult(mesh, curv, histograms, watch.timings)
        if on_curvature_ready is not None:
            on_curvature_ready(result)
        if not keep_curvature:
            # the segmentation takes the one ring out of the shared curvatures (see
            # curvhist-py's segment): with this, nothing holds it once the scale is chosen
            result.curvature = curv = curv.mean_only()
        if labels is not None:
            result.segmentation = watch.run("regions", label_regions, mesh, labels, labels_source)
        elif segment_regions:
            options = {} if refine is None else {"refine": refine}
            result.segmentation = watch.run("segmentation", segment, mesh, **options)
        if result.segmentation is not None and fit_primitives:
            if getattr(result.segmentation, "rings", None) != FIT_RINGS:
                mesh._core.share_curvature(True)  # forget the segmentation's scale
            # One wider-scale curvature serves the type detection and the quality histograms
            # (the segmentation's own when it chose that scale).
            fit_curv = watch.run("primitives", curvature, mesh, rings=FIT_RINGS)
            found = watch.run("primitives", primitives, mesh, result.segmentation, curv=fit_curv)
            result.primitives = found
            result.quality = watch.run(
                "quality", quality, mesh, result.segmentation, found=found, curv=fit_curv
            )
    return result


#: glibc's ``M_MMAP_THRESHOLD`` parameter of ``mallopt`` and the value set: 128 KiB, glibc's
#: own starting value.
_M_MMAP_THRESHOLD, _MMAP_THRESHOLD_BYTES = -3, 128 * 1024


@functools.cache
def _return_freed_memory() -> None:
    """Make glibc hand every freed block over 128 KiB back to the system (once a process).

    By default glibc raises its mmap threshold each time a big block is freed (up to 32 MB),
    after which the stages' large temporary arrays come from the heap and stay resident once
    freed: at 1M triangles that kept about 150 MB of freed memory in the analysis's peak.
    A fixed threshold turns the rise off. Skipped off glibc, and when the environment sets
    the threshold itself (``MALLOC_MMAP_THRESHOLD_``)."""
    if not sys.platform.startswith("linux") or "MALLOC_MMAP_THRESHOLD_" in os.environ:
        return
    try:
        import ctypes

        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):  # not glibc (musl has no mallopt)
        return
    mallopt(_M_MMAP_THRESHOLD, _MMAP_THRESHOLD_BYTES)


@contextmanager
def _shared_curvature(mesh: Mesh):
    """While inside, the core keeps each curvature computed for ``mesh`` and hands it to every
    later request (Python's and the segmentation's): one computation per scale for all stages.
    """
    mesh._core.share_curvature(True)
    try:
        yield
    finally:
        mesh._core.share_curvature(False)


def with_driver_histogram(result: PipelineResult) -> PipelineResult:
    """``result``, or a copy of it with one more histogram: when ``result.segmentation`` names
    a curvature (``options["curvature"]``) that is not one of ``result.histograms`` (e.g.
    ``absmax``) and carries its per-vertex normalized ``values``, the copy has that
    curvature's histogram too (same bins, range and bandwidth; its time added to
    ``histograms``), so that the segmentation's thresholds can be drawn on it. ``result``
    itself is not changed."""
    seg = result.segmentation
    options = getattr(seg, "options", None) or {}
    driver = options.get("curvature") if isinstance(options, dict) else None
    values = getattr(seg, "values", None)
    if not driver or driver in result.histograms or values is None or not result.histograms:
        return result
    like = next(iter(result.histograms.values()))
    start = time.perf_counter()
    added = histogram(
        values,
        len(like.centers),
        (float(like.centers[0]), float(like.centers[-1])),
        like.bandwidth,
    )
    timings = dict(result.timings)
    timings["histograms"] = timings.get("histograms", 0.0) + time.perf_counter() - start
    return replace(result, histograms={**result.histograms, driver: added}, timings=timings)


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
    owners = sorted_distinct(pair) // mesh.vertex_count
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
    pairs; linear in the faces apart from one sort. Raises ``ValueError`` (naming ``source``)
    when ``labels`` is not one integer per face.
    """
    labels = as_labels(labels, mesh.face_count, what=source).astype(np.int32)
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
