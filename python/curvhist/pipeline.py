"""The whole job, stage by stage: load -> topology -> curvature -> histograms -> analysis.

Each stage is one call into its module; :func:`analyze` times them and keeps every result in
one :class:`Analysis`. Writing results is :mod:`curvhist.report`'s job.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field

from .curvature import CURVATURE_NAMES, Curvature, curvature
from .histogram import DEFAULT_BANDWIDTH, DEFAULT_BINS, DEFAULT_RANGE, Histogram, histogram
from .mesh import Mesh, load


@dataclass
class Analysis:
    """Results of :func:`analyze`: the mesh, its curvature, one histogram per curvature
    (normalized, Section 3.1) and the wall time of each stage in seconds."""

    mesh: Mesh
    curvature: Curvature
    histograms: dict[str, Histogram]
    timings: dict[str, float] = field(default_factory=dict)


class _Stopwatch:
    def __init__(self):
        self.timings: dict[str, float] = {}

    def run(self, stage: str, function, *args, **kwargs):
        start = time.perf_counter()
        result = function(*args, **kwargs)
        self.timings[stage] = self.timings.get(stage, 0.0) + time.perf_counter() - start
        return result


def analyze(
    source: Mesh | str | os.PathLike,
    *,
    rings: int = 1,
    bins: int = DEFAULT_BINS,
    range: tuple[float, float] = DEFAULT_RANGE,  # noqa: A002
    bandwidth: float = DEFAULT_BANDWIDTH,
) -> Analysis:
    """Run the pipeline on a mesh or a mesh file; see :class:`Analysis`."""
    watch = _Stopwatch()
    mesh = source if isinstance(source, Mesh) else watch.run("load", load, source)
    watch.run("topology", lambda: mesh.topology)
    curv = watch.run("curvature", curvature, mesh, rings=rings)
    histograms = {
        name: watch.run("histograms", histogram, curv.normalized(name), bins, range, bandwidth)
        for name in CURVATURE_NAMES
    }
    return Analysis(mesh, curv, histograms, watch.timings)
