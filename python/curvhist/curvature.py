"""Principal curvatures per vertex (Beniere et al.; paper Section 2.1, eq. 1 and 3).

For each neighbour P_i of a vertex P, eq. 3 gives the normal curvature
``k_n = <P_i - P, N_i - N> / |P_i - P|^2`` in the tangent direction of ``P_i - P``; a
least-squares fit of Euler's formula (eq. 1) to these samples gives ``kmin <= kmax`` and their
directions. Conventions: outward normals, convex is positive (a sphere of radius r gives +1/r).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from . import _core
from .mesh import Mesh, as_mesh

#: The core's defaults (``CurvatureOptions::default()``): rings and normal weighting.
_DEFAULTS = _core.defaults()["curvature"]

#: Curvature fields a histogram can be built from.
CURVATURE_NAMES = ("mean", "kmin", "kmax", "gauss")


@dataclass(frozen=True)
class Curvature:
    """Per-vertex curvature of a mesh, in inverse mesh units (``gauss`` in inverse square units).

    Attributes
    ----------
    kmin, kmax : (n,) float64
        Principal curvatures, ``kmin <= kmax``; NaN where the fit is undefined.
    mean, gauss : (n,) float64
        ``(kmin + kmax) / 2`` and ``kmin * kmax``.
    dmin, dmax : (n, 3) float64
        Unit principal directions of ``kmin`` and ``kmax`` (tangent to the surface).
    normals : (n, 3) float64
        The unit vertex normals the estimate used.
    mean_edge_length : float
        The mesh's mean edge length, the unit of :meth:`normalized`.
    rings : int
        Neighbourhood of the eq.-3 samples, in rings of the mesh graph.
    undefined_count : int
        Vertices with NaN curvature (too few or degenerate neighbours), left out of histograms.
    """

    kmin: np.ndarray
    kmax: np.ndarray
    mean: np.ndarray
    gauss: np.ndarray
    dmin: np.ndarray
    dmax: np.ndarray
    normals: np.ndarray
    mean_edge_length: float
    rings: int
    undefined_count: int

    def normalized(self, name: str) -> np.ndarray:
        """Curvature ``name`` made dimensionless by the mean edge length e (Section 3.1.1).

        ``kmin``, ``kmax`` and ``mean`` are multiplied by e, ``gauss`` (a product of two
        curvatures) by e squared, so that histograms of meshes at any scale compare.
        """
        if name not in CURVATURE_NAMES:
            raise ValueError(f"unknown curvature {name!r}: expected one of {CURVATURE_NAMES}")
        power = 2 if name == "gauss" else 1
        return getattr(self, name) * self.mean_edge_length**power

    def mean_only(self) -> Curvature:
        """A copy that keeps of the per-vertex fields only ``mean`` (copied, so that it views
        none of the core's memory) and sets the others to None: what a report needs once the
        full fields are written (``curvature.npz``), 8 of the 56 bytes per vertex."""
        mean = np.array(self.mean)
        mean.flags.writeable = False
        gone = dict.fromkeys(("kmin", "kmax", "gauss", "dmin", "dmax", "normals"))
        return replace(self, mean=mean, **gone)


def curvature(
    mesh: Mesh,
    rings: int = _DEFAULTS["rings"],
    normals: str = _DEFAULTS["normals"],
) -> Curvature:
    """Principal curvatures of every vertex of ``mesh``.

    Parameters
    ----------
    mesh : Mesh
    rings : int, default 1
        Neighbourhood of the eq.-3 samples in graph rings. One ring is the paper's estimator
        and the most local; on noisy scans (vertex noise above about 0.05 mean edge lengths)
        2-4 rings cut the curvature noise by about 2.2 per ring at the price of wider edge
        responses (see ``docs/curvature.md``).
    normals : {'max', 'angle', 'area'}, default 'max'
        Weighting of face normals into vertex normals (eq. 3 uses them directly).

    Returns
    -------
    Curvature
    """
    mesh = as_mesh(mesh)
    fields = mesh._core.curvature(rings, normals)
    for value in fields.values():
        if isinstance(value, np.ndarray):  # may view the core's copy shared with other stages
            value.flags.writeable = False
    return Curvature(mean_edge_length=mesh.mean_edge_length, rings=int(rings), **fields)
