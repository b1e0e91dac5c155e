"""Typed stub of the compiled extension ``curvhist._core`` (crates/curvhist-py).

Private: use the documented wrappers of the ``curvhist`` package. Options are keyword
arguments; an omitted (None) option takes the core's ``Default`` (see :func:`defaults`).
``tests/test_core_stub.py`` checks that this stub matches the compiled module.
"""

from typing import Any

import numpy as np
from numpy.typing import NDArray

__version__: str

class MeshError(ValueError):
    """The mesh cannot be processed."""

InternalError: type[RuntimeError]

_Floats = NDArray[np.float64]
_Ints = NDArray[np.int64]
#: Faces viewing the core's: int32 (int64 past 2^31 vertices).
_Faces = NDArray[np.int32] | NDArray[np.int64]
_Component = tuple[float, float, float]

def defaults() -> dict[str, dict[str, Any]]: ...

class CoreMesh:
    def __new__(cls, vertices: _Floats, faces: _Ints) -> CoreMesh: ...
    def vertices(self) -> _Floats: ...
    def faces(self) -> _Faces: ...
    def topology_summary(self) -> dict[str, float | int]: ...
    def boundary_vertices(self) -> NDArray[np.bool_]: ...
    def vertex_neighbors(self) -> tuple[NDArray[np.uint64], NDArray[np.uint32]]: ...
    def face_areas(self) -> _Floats: ...
    def face_means(
        self, per_vertex: _Floats, faces: NDArray[np.uint32] | None = None
    ) -> _Floats: ...
    def face_normals(self) -> _Floats: ...
    def vertex_normals(self, weighting: str | None = None) -> _Floats: ...
    def curvature(
        self, rings: int | None = None, weighting: str | None = None
    ) -> dict[str, Any]: ...
    def share_curvature(self, on: bool) -> None: ...

def repair_mesh(
    vertices: _Floats | NDArray[np.float32],
    faces: _Faces,
    weld: bool | None = None,
    orient: bool | None = None,
    weld_tolerance: float | None = None,
) -> tuple[CoreMesh, _Floats, _Faces, dict[str, int], NDArray[np.uint32], NDArray[np.uint32]]: ...
def kde(
    values: _Floats,
    bins: int | None = None,
    lo: float | None = None,
    hi: float | None = None,
    bandwidth: float | None = None,
) -> tuple[_Floats, _Floats, int, int]: ...
def kde_brute_force(
    values: _Floats,
    bins: int | None = None,
    lo: float | None = None,
    hi: float | None = None,
    bandwidth: float | None = None,
) -> tuple[_Floats, _Floats, int, int]: ...
def second_derivative(density: _Floats) -> _Floats: ...
def analyze_histogram(
    centers: _Floats,
    density: _Floats,
    sample_count: int,
    *,
    window: int | None = None,
    fit_mixture: bool | None = None,
    max_em_iterations: int | None = None,
    min_mode_mass: float | None = None,
) -> dict[str, Any]: ...
def fit_mixture(
    centers: _Floats,
    density: _Floats,
    initial: list[_Component],
    max_iterations: int,
    tolerance: float,
) -> dict[str, Any]: ...
def segment(
    mesh: CoreMesh,
    *,
    curvature: str | None = None,
    rings: int | None = None,
    keep_edges: bool | None = None,
    bounded_growth: bool | None = None,
    secondary_split: bool | None = None,
    crease_split: bool | None = None,
    multiple_thresholds: bool | None = None,
    valley_fraction: float | None = None,
    noise_target: float | None = None,
    max_rings: int | None = None,
    min_region_faces: int | None = None,
    erosion: int | None = None,
    max_depth: int | None = None,
    normals: str | None = None,
    bins: int | None = None,
    lo: float | None = None,
    hi: float | None = None,
    bandwidth: float | None = None,
    window: int | None = None,
    refine: str | None = None,
    refine_smoothness: float | None = None,
    refine_merge: bool | None = None,
    refine_boundary: bool | None = None,
    refine_split: bool | None = None,
    refine_level: float | None = None,
    refine_fit_points: int | None = None,
) -> dict[str, Any]: ...
def detect_primitives(
    mesh: CoreMesh,
    labels: _Ints,
    kmin: _Floats,
    kmax: _Floats,
    dmin: _Floats,
    dmax: _Floats,
    normals: _Floats,
    rings: int,
    *,
    mode: str | None = None,
    min_faces: int | None = None,
    max_fit_points: int | None = None,
    screen_points: int | None = None,
    early_stop: bool | None = None,
    min_inlier_share: float | None = None,
    model_f_critical: float | None = None,
    inlier_sigmas: float | None = None,
    distance_floor: float | None = None,
    distance_cap: float | None = None,
    fixed_distance_tolerance: float | None = None,
    fixed_curvature_tolerance: float | None = None,
) -> tuple[list[dict[str, Any]], dict[str, Any]]: ...
def mixture_quality(components: list[_Component], sharp_ratio: float) -> dict[str, Any]: ...
def quality_verdict(sigma: float, bandwidth: float) -> str: ...
def primitive_types() -> list[str]: ...
def bilateral_filter(
    mesh: CoreMesh,
    sigma_range: float,
    sigma_spatial: float,
    normal_iterations: int,
    vertex_iterations: int,
) -> dict[str, _Floats]: ...
def curvature_from_normals(mesh: CoreMesh, normals: _Floats, rings: int) -> dict[str, _Floats]: ...

# Bench-only (bench/split_synthetic.py): the region split on its own.
def split_regions(
    mesh: CoreMesh, labels: _Ints, regions: _Ints, noise_sigma: float
) -> tuple[_Ints, _Ints]: ...
