"""curvhist: curvature histograms of digitized triangle meshes, for reverse engineering.

The pipeline, one module a stage (data flows one way; ``docs/architecture.md``)::

    load (io, mesh) -> topology (mesh) -> curvature -> histogram (+ its analysis: peaks,
    valleys, mixture) -> segmentation (segment) -> primitives -> quality -> report

:func:`analyze` (:mod:`curvhist.pipeline`) runs them all and returns a
:class:`PipelineResult`; :func:`curvhist.report.write_analysis` writes it.

Quick start::

    import curvhist
    mesh = curvhist.load("part.stl")
    curv = curvhist.curvature(mesh)
    hist = curvhist.histogram(curv.normalized("mean"))
    print(hist.peaks, hist.valleys, hist.mixture)

    result = curvhist.analyze("part.stl")   # every stage
    result.segmentation.regions, result.primitives, result.quality.verdict

    rows = curvhist.batch(["scans/"], "out", workers=2)   # many parts, on Dask
"""

from ._core import __version__
from .curvature import Curvature, curvature
from .errors import MeshError
from .histogram import Histogram, Mixture, histogram
from .mesh import Mesh, RepairReport, load
from .pipeline import Analysis, PipelineResult, analyze
from .primitives import Primitive, PrimitiveSet, primitives
from .quality import Quality, quality
from .segment import Region, Segmentation, segment

__all__ = [
    "Analysis",
    "Curvature",
    "Histogram",
    "Mesh",
    "MeshError",
    "Mixture",
    "PipelineResult",
    "Region",
    "Primitive",
    "PrimitiveSet",
    "Quality",
    "RepairReport",
    "Segmentation",
    "__version__",
    "analyze",
    "batch",
    "curvature",
    "histogram",
    "load",
    "segment",
    "primitives",
    "quality",
]


def __getattr__(name: str):
    # `batch` (Dask, the batch summary) imports when first used, not with every command.
    if name == "batch":
        from .batching import batch

        return batch
    raise AttributeError(f"module 'curvhist' has no attribute {name!r}")
