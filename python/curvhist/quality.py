"""Mesh quality from curvature spread (paper Sections 4.3 and 5.4) and the scan's noise.

* Table 4a: Gaussian mixture of the whole-mesh normalized mean curvature histogram; the std of
  each component, their mean and point-weighted mean; sharp components flagged as outliers
  (a primitive gives a sharp mode, noise a smooth one).
* Table 4b / Fig. 30: per region sigma_min, sigma_max, sigma_mean (stds of the region's kmin,
  kmax and mean curvature histograms over interior vertices), their mean and weighted mean.
* Eq. 10 verdict: good below 2h, middle below 3h, bad otherwise (h = kernel width).
* Eq. 11 quality coefficient per region (in :class:`curvhist.primitives.Primitive`).
* Beyond the paper: ``noise_sigma``, the std of the vertex displacement along the normal in
  mesh units, pooled from the fitted primitives' residuals (see ``docs/quality.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from . import _core
from .curvature import Curvature, curvature
from .histogram import DEFAULT_BANDWIDTH, histogram
from .jsonsafe import json_safe
from .mesh import Mesh, as_mesh
from .primitives import DEFAULT_RINGS, PrimitiveSet, primitives

#: A mixture component is sharp (an outlier for noise) below this share of the median std.
SHARP_RATIO: float = _core.defaults()["quality"]["sharp_ratio"]


@dataclass
class Quality:
    """Quality measures of one mesh. Deviations are of normalized curvature (x mean edge).

    Attributes
    ----------
    bandwidth : float
        Kernel width h of the histograms (eq. 10's unit).
    mixture : dict
        Table 4a: ``stds``, ``weights``, ``means``, ``outlier`` (sharp components), ``mean``,
        ``weighted_mean`` and both ``..._without_outliers``.
    regions : dict or None
        Table 4b: ``count``, ``min``/``max`` of sigma_mean, ``mean_sigma_*`` and
        ``weighted_sigma_*`` for min, max, mean; ``weighted_quality`` (eq. 11); None without
        a segmentation.
    verdict_without_segmentation, verdict : str
        Eq. 10 on the mixture's weighted mean and (with regions) on the regions' weighted
        sigma_mean; ``verdict`` is the latter when available.
    noise_sigma : float
        Std of the vertex displacement along the normal, mesh units (NaN without a fit).
    noise_sigma_over_mean_edge : float
    mean_edge_length : float
    primitives : PrimitiveSet or None
    """

    bandwidth: float
    mixture: dict
    regions: dict | None
    verdict_without_segmentation: str
    verdict: str
    noise_sigma: float
    noise_sigma_over_mean_edge: float
    mean_edge_length: float
    primitives: PrimitiveSet | None = field(default=None, repr=False)  # its repr runs to 30 kB

    def to_dict(self) -> dict:
        out = {
            "bandwidth": self.bandwidth,
            "mixture": self.mixture,
            "regions": self.regions,
            "verdict_without_segmentation": self.verdict_without_segmentation,
            "verdict": self.verdict,
            "noise_sigma": self.noise_sigma,
            "noise_sigma_over_mean_edge": self.noise_sigma_over_mean_edge,
            "mean_edge_length": self.mean_edge_length,
        }
        if self.primitives is not None:
            out["region_table"] = [
                {
                    "label": p.label,
                    "type": p.type,
                    "faces": p.face_count,
                    "sigma_min": p.sigma_min,
                    "sigma_max": p.sigma_max,
                    "sigma_mean": p.sigma_mean,
                    "quality": p.quality,
                    "noise_sigma": p.noise_sigma,
                }
                for p in self.primitives
            ]
        return json_safe(out)

    def describe(self) -> str:
        """A human summary, a few lines."""
        m = self.mixture
        stds = ", ".join(f"{s:.4f}{'*' if o else ''}" for s, o in zip(m["stds"], m["outlier"]))
        lines = [
            f"mixture   {len(m['stds'])} components, std {stds or 'none'} (* sharp: outlier)",
            f"          mean {m['mean']:.4f}, weighted mean {m['weighted_mean']:.4f} "
            f"-> {self.verdict_without_segmentation} (eq. 10, h = {self.bandwidth:g})",
        ]
        if self.regions is not None:
            r = self.regions
            lines.append(
                f"regions   {r['count']}: sigma_mean min {r['min']:.4f} max {r['max']:.4f}, "
                f"mean {r['mean_sigma_mean']:.4f}, weighted {r['weighted_sigma_mean']:.4f} "
                f"-> {self.verdict}"
            )
            lines.append(
                f"          sigma_min weighted {r['weighted_sigma_min']:.4f}, sigma_max "
                f"weighted {r['weighted_sigma_max']:.4f}, eq. 11 weighted "
                f"{r['weighted_quality']:.4f}"
            )
        lines.append(
            f"noise     sigma {self.noise_sigma:.4g} mesh units "
            f"({self.noise_sigma_over_mean_edge:.3f} x mean edge {self.mean_edge_length:.4g})"
        )
        return "\n".join(lines)


def verdict(sigma: float, bandwidth: float = DEFAULT_BANDWIDTH) -> str:
    """Eq. 10: ``'good'`` (sigma < 2h), ``'middle'`` (< 3h), ``'bad'``; ``'unknown'`` for NaN."""
    return _core.quality_verdict(float(sigma), float(bandwidth))


def mixture_quality(mixture, sharp_ratio: float = SHARP_RATIO) -> dict:
    """Table 4a statistics of a :class:`curvhist.Mixture` (or None: empty)."""
    if mixture is None or len(mixture) == 0:
        nan = math.nan
        return {
            "stds": [],
            "weights": [],
            "means": [],
            "outlier": [],
            "mean": nan,
            "weighted_mean": nan,
            "mean_without_outliers": nan,
            "weighted_mean_without_outliers": nan,
        }
    components = list(zip(mixture.weights, mixture.means, mixture.stds))
    return _core.mixture_quality([tuple(map(float, c)) for c in components], float(sharp_ratio))


def quality(
    mesh: Mesh,
    segmentation=None,
    *,
    rings: int = DEFAULT_RINGS,
    bandwidth: float = DEFAULT_BANDWIDTH,
    sharp_ratio: float = SHARP_RATIO,
    found: PrimitiveSet | None = None,
    curv: Curvature | None = None,
) -> Quality:
    """Quality of ``mesh`` (Tables 4a/4b, eq. 10) and its noise sigma.

    Parameters
    ----------
    mesh : Mesh
    segmentation : object with ``.labels``, (F,) int array, or None
        Regions for Table 4b and the noise fit. None: the mesh's connected components (the
        noise is then only meaningful for single-primitive components).
    rings : int, default 3
        Curvature neighbourhood of every histogram.
    bandwidth : float, default 0.01
        Kernel width h (normalized curvature) of the histograms and of eq. 10.
    sharp_ratio : float, default 0.5
        Mixture components with a std below this share of the weight-median std are sharp
        (outliers: a primitive rather than noise).
    found : PrimitiveSet, optional
        Reuse primitives already computed for the same mesh and labels.
    curv : Curvature, optional
        Reuse a curvature already computed for ``mesh`` (then ``rings`` is ignored).
    """
    mesh = as_mesh(mesh)
    if curv is None:
        curv = curvature(mesh, rings=rings)
    hist = histogram(curv.normalized("mean"), bandwidth=bandwidth)
    table_a = mixture_quality(hist.mixture, sharp_ratio)
    if found is None:
        found = primitives(mesh, segmentation, curv=curv)
    regions = found.region_quality if len(found) else None
    no_seg = verdict(table_a["weighted_mean"], bandwidth)
    with_seg = verdict(regions["weighted_sigma_mean"], bandwidth) if regions else no_seg
    e = mesh.mean_edge_length
    noise = float(found.noise_sigma)
    return Quality(
        bandwidth=float(bandwidth),
        mixture=table_a,
        regions=regions,
        verdict_without_segmentation=no_seg,
        verdict=with_seg,
        noise_sigma=noise,
        noise_sigma_over_mean_edge=noise / e if e > 0 else math.nan,
        mean_edge_length=e,
        primitives=found,
    )


__all__ = ["Quality", "mixture_quality", "quality", "verdict"]
