"""curvhist: curvature histograms of digitized triangle meshes, for reverse engineering.

The pipeline, one module a stage (data flows one way)::

    load (io, mesh) -> topology (mesh) -> curvature -> histogram (+ analysis) -> report

Quick start::

    import curvhist
    mesh = curvhist.load("part.stl")
    curv = curvhist.curvature(mesh)
    hist = curvhist.histogram(curv.normalized("mean"))
    print(hist.peaks, hist.valleys, hist.mixture)
"""

from ._core import __version__
from .curvature import Curvature, curvature
from .errors import MeshError
from .histogram import Histogram, Mixture, histogram
from .mesh import Mesh, RepairReport, load
from .pipeline import Analysis, analyze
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
    "Region",
    "Primitive",
    "PrimitiveSet",
    "Quality",
    "RepairReport",
    "Segmentation",
    "__version__",
    "analyze",
    "curvature",
    "histogram",
    "load",
    "segment",
    "primitives",
    "quality",
]
