"""Primitive type detection, adaptive tolerances and robust fitting per region (Section 4.2).

Every region of a segmentation (faces sharing a label) gets a type from its principal curvature
histograms, the tolerances of eq. 7-9, a fitted primitive (robust Levenberg-Marquardt on the
orthogonal distances, started from curvature and normals), its RMS distance, inlier share and a
noise estimate. Parameters follow the synthetic benchmark's README
(``../shared/data/synthetic/README.md``); see ``docs/primitives.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import _core
from .curvature import Curvature, curvature
from .jsonsafe import json_safe
from .labels import as_labels
from .mesh import Mesh, as_mesh

#: Curvature rings used by default: measured best for type detection on the synthetic set at
#: noise 0.05-0.3 mean edges (docs/primitives.md, "Which curvature scale").
DEFAULT_RINGS = 3

#: The core's detection defaults (``PrimitiveOptions::default()``).
DEFAULTS: dict = _core.defaults()["primitives"]
_D = DEFAULTS


@dataclass
class Primitive:
    """One region's primitive.

    Attributes
    ----------
    label : int
        The region's label in the per-face label array.
    type : str
        ``plane``, ``sphere``, ``cylinder``, ``cone``, ``torus`` or ``other`` (free-form,
        degenerate, or no fit accepted; ``type_reason`` says which).
    params : dict
        README parameters of ``type`` (mesh units, radians, unit vectors); ``{}`` for other.
    rms : float
        RMS distance of the region's vertices to the fitted surface (mesh units); NaN if none.
    inlier_share : float
        Share of the region's vertices within ``tolerances["distance"]`` of the surface.
    tolerances : dict
        ``plane_zero`` (eq. 7), ``sphere_interval`` (eq. 8), ``cylinder_zero`` (eq. 9), all in
        normalized curvature (x mean edge); ``distance`` (mesh units, inlier threshold);
        ``curvature_noise_sigma`` (mesh units, noise predicted from the curvature spread).
    noise_sigma : float
        Std of the vertex displacement along the normal, mesh units (trimmed RMS of the fit
        residuals of the region's non-border vertices; the curvature prediction if unfitted).
    quality : float
        Eq. 11 quality coefficient (normalized curvature std; lower is better).
    type_reason : str
        How the type was decided: the curvature rule, whether the fit confirmed it or which
        next plausible type was taken, or why the region is ``other``.
    accepted : bool
        The fit explains at least ``min_inlier_share`` of the vertices ("extracted", Table 3).
    curvature_type, fitted_type : str
        The type the histograms gave, and the type whose fit is in ``fitted_params``.
    fitted_params : dict
        Parameters of the fit even when rejected (for inspection).
    stats : dict
        Histogram means/stds of kmin, kmax, mean curvature (``sigma_min`` = ``kmin_std`` ...),
        robust statistics of the magnitude-paired curvatures, interior vertex ``count``.
    convex : bool or None
        Curved types: True for bosses and balls (curving away from the outward normals).
    face_count, vertex_count, erosion : int
        Region size; rings of erosion the histograms used (border vertices excluded).
    candidates : dict[str, float]
        Robust residual scale (mesh units) of every type fitted.
    misfit_ratio : float
        Variance of the fit's spatially coherent residuals over the mesh's noise variance
        (``docs/primitives.md``, "Free forms"); above 1 the region is ``other``. NaN unfitted.
    """

    label: int
    type: str
    params: dict
    rms: float
    inlier_share: float
    tolerances: dict
    noise_sigma: float
    quality: float
    type_reason: str
    accepted: bool
    curvature_type: str
    fitted_type: str
    fitted_params: dict
    stats: dict
    convex: bool | None
    face_count: int
    vertex_count: int
    erosion: int
    noise_source: str = "fit"
    candidates: dict = field(default_factory=dict)
    misfit_ratio: float = math.nan

    @property
    def sigma_min(self) -> float:
        """Std of the region's kmin histogram (normalized curvature), Fig. 30."""
        return float(self.stats["kmin_std"])

    @property
    def sigma_max(self) -> float:
        return float(self.stats["kmax_std"])

    @property
    def sigma_mean(self) -> float:
        return float(self.stats["mean_std"])

    def to_dict(self) -> dict:
        """The README prediction record (+ the extra fields), JSON-ready (NaN -> None)."""
        return json_safe(
            {
                "label": self.label,
                "type": self.type,
                "params": self.params,
                "rms": self.rms,
                "inlier_share": self.inlier_share,
                "tolerances": self.tolerances,
                "noise_sigma": self.noise_sigma,
                "quality": self.quality,
                "type_reason": self.type_reason,
                "accepted": self.accepted,
                "curvature_type": self.curvature_type,
                "fitted_type": self.fitted_type,
                "convex": self.convex,
                "face_count": self.face_count,
                "vertex_count": self.vertex_count,
                "noise_source": self.noise_source,
                "sigma_min": self.sigma_min,
                "sigma_max": self.sigma_max,
                "sigma_mean": self.sigma_mean,
            }
        )


@dataclass
class PrimitiveSet:
    """All regions' primitives plus the per-face labels they refer to and region summaries."""

    primitives: list[Primitive]
    labels: np.ndarray
    noise_sigma: float
    region_quality: dict
    rings: int
    mode: str

    def __iter__(self):
        return iter(self.primitives)

    def __len__(self) -> int:
        return len(self.primitives)

    def __getitem__(self, index):
        return self.primitives[index]

    @property
    def extracted(self) -> int:
        """Regions whose fit was accepted (Table 3 count)."""
        return sum(p.accepted and p.type != "other" for p in self.primitives)

    def to_json(self) -> dict:
        """``primitives.json``: ``{"regions": [...], "noise_sigma": ...}`` (README format)."""
        return json_safe(
            {
                "regions": [p.to_dict() for p in self.primitives],
                "noise_sigma": self.noise_sigma,
                "noise_sigma_units": "mm",
                "noise_sigma_source": "fits" if math.isfinite(self.noise_sigma) else "none",
                "tolerance_mode": self.mode,
                "curvature_rings": self.rings,
                "extracted": self.extracted,
                "region_quality": self.region_quality,
            }
        )


def connected_components(mesh: Mesh) -> np.ndarray:
    """(F,) int64 label of each face's connected component (faces sharing a vertex)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components as components

    faces = mesh.faces
    rows = np.repeat(np.arange(len(faces)), 3)
    # Faces and vertices as one bipartite graph: its components, restricted to the faces.
    full = coo_matrix(
        (
            np.ones(2 * len(rows), np.int8),
            (
                np.concatenate([rows, faces.ravel() + len(faces)]),
                np.concatenate([faces.ravel() + len(faces), rows]),
            ),
        ),
        shape=(len(faces) + mesh.vertex_count,) * 2,
    )
    _, labels = components(full, directed=False)
    return labels[: len(faces)].astype(np.int64)


def primitives(
    mesh: Mesh,
    segmentation=None,
    *,
    rings: int = DEFAULT_RINGS,
    curv: Curvature | None = None,
    mode: str = _D["mode"],
    min_faces: int = _D["min_faces"],
    max_fit_points: int = _D["max_fit_points"],
    min_inlier_share: float = _D["min_inlier_share"],
    model_f_critical: float = _D["model_f_critical"],
    inlier_sigmas: float = _D["inlier_sigmas"],
    fixed_distance_tolerance: float = _D["fixed_distance_tolerance"],
    fixed_curvature_tolerance: float = _D["fixed_curvature_tolerance"],
) -> PrimitiveSet:
    """Detect, fit and qualify the primitive of every region.

    Parameters
    ----------
    mesh : Mesh
    segmentation : object with ``.labels``, (F,) int array, or None
        One label per face (any integers; negative = unassigned). None: the mesh's connected
        components are the regions.
    rings : int, default 3
        Curvature neighbourhood (ignored when ``curv`` is given). 3 rings is the measured best
        for type detection on noisy meshes; 1 ring is useless above noise 0.05 mean edges.
    curv : Curvature, optional
        Precomputed curvature of ``mesh``.
    mode : {'adaptive', 'fixed'}, default 'adaptive'
        Tolerances from each region's curvature histograms (eq. 7-9, the paper) or fixed from
        the mesh's mean edge length (the paper's "mesh analysis" baseline).
    min_faces : int, default 1
        Smaller regions are ``other`` ("degenerate"). Regions of under 4 vertices always are;
        each type is only fitted to more vertices than it has parameters.
    max_fit_points : int, default 1000
        Vertices the final fit of the chosen type uses (strided subsample; all five types are
        first screened on 300); RMS and inliers always use all.
    min_inlier_share : float, default 0.8
        Share of vertices within the distance tolerance for a fit to be accepted; a rejected
        region is ``other``. Lower accepts noisier or rougher regions.
    model_f_critical : float, default 16
        Model selection: the simplest type whose clipped residual sum is not significantly
        above the best fit's (F statistic per extra parameter at most this) is reported.
        Raising it prefers simpler types; lowering it lets structured noise pick complex ones.
    inlier_sigmas : float, default 3
        Adaptive distance tolerance in predicted noise sigmas.
    fixed_distance_tolerance, fixed_curvature_tolerance : float, default 0.2, 0.02
        Fixed mode: distance tolerance (x mean edge) and curvature tolerance (normalized).

    Returns
    -------
    PrimitiveSet
        ``primitives`` in ascending label order, the labels, the pooled ``noise_sigma`` (mesh
        units) and region-quality summaries (Table 4b).
    """
    mesh = as_mesh(mesh)
    if segmentation is None:
        labels = connected_components(mesh)
    else:
        labels = as_labels(segmentation, mesh.face_count)
    if curv is None:
        curv = curvature(mesh, rings=rings)
    regions, summary = _core.detect_primitives(
        mesh._core,
        labels,
        np.ascontiguousarray(curv.kmin, np.float64),
        np.ascontiguousarray(curv.kmax, np.float64),
        np.ascontiguousarray(curv.dmin, np.float64),
        np.ascontiguousarray(curv.dmax, np.float64),
        np.ascontiguousarray(curv.normals, np.float64),
        int(curv.rings),
        mode=mode,
        min_faces=min_faces,
        max_fit_points=max_fit_points,
        min_inlier_share=min_inlier_share,
        model_f_critical=model_f_critical,
        inlier_sigmas=inlier_sigmas,
        fixed_distance_tolerance=fixed_distance_tolerance,
        fixed_curvature_tolerance=fixed_curvature_tolerance,
    )
    result = [_primitive(r) for r in regions]
    # Pooled over accepted fits only; NaN (null in JSON) when none was accepted: the curvature
    # spread of unfitted regions mixes noise with shape, so no value is invented from it.
    noise = float(summary["noise_sigma"])
    return PrimitiveSet(result, labels, noise, summary, int(curv.rings), mode)


def _primitive(r: dict) -> Primitive:
    kind = r["type"]
    fitted = dict(r["fitted_params"])
    params = dict(fitted) if kind != "other" else {}
    if kind == "plane":
        normal, offset = np.asarray(params["normal"]), params["offset"]
        params["point"] = (normal * offset).tolist()  # the point of the plane nearest the origin
    if kind == "cone":
        params["half_angle_deg"] = math.degrees(params["half_angle"])
    return Primitive(
        label=int(r["label"]),
        type=kind,
        params=params,
        rms=float(r["rms"]),
        inlier_share=float(r["inlier_share"]),
        tolerances=dict(r["tolerances"]),
        noise_sigma=float(r["noise_sigma"]),
        quality=float(r["quality"]),
        type_reason=r["type_reason"],
        accepted=bool(r["accepted"]),
        curvature_type=r["curvature_type"],
        fitted_type=r["fitted_type"],
        fitted_params=fitted,
        stats=dict(r["stats"]),
        convex=r["convex"],
        face_count=int(r["face_count"]),
        vertex_count=int(r["vertex_count"]),
        erosion=int(r["erosion"]),
        noise_source=r["noise_source"],
        candidates=dict(r["candidates"]),
        misfit_ratio=float(r["misfit_ratio"]),
    )
