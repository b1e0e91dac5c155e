"""Score a predicted segmentation (and its primitives and noise) against ground truth.

The metrics and the prediction format are those of the synthetic benchmark's README
(``../shared/data/synthetic/README.md`` beside the repository, "Prediction format and
metrics"); the first metric is the paper's
(Section 5.2, Table 2: the share of submeshes that contain only one primitive).

A prediction is one integer label per face (equal value = same region, negative = unassigned)
and, optionally, a ``pred.json`` with a type, parameters and a noise estimate per region. Every
measure is area-weighted with the face areas of the *clean* mesh, so that a prediction made on a
noisy variant is scored on the same areas as one made on the clean mesh.

Ground truth comes in two formats, both read by :func:`load_ground_truth`:

* synthetic parts: ``NAME.gt.json`` + ``NAME.labels.npy`` (CAD face id per face) + ``NAME.ply``;
  the scoring unit is the *group* (CAD faces on the very same surface merged, README) unless
  ``unit="cad_face"``;
* real labelled meshes (``labelled_mesh/``): PLY face property ``segment`` + the sidecar
  ``NAME.segments.json``; the unit is the segment (one B-rep face).

Conventions (README, resolved where it is silent):

* *GT unit* = group, CAD face or segment; units without area are not counted.
* *Region* = the faces sharing one non-negative predicted label. Regions under
  ``min_region_fraction`` (0.1 %) of the total mesh area are *ignored* by the one-primitive
  fraction, the region count, precision and the Hoover noise count; they still take part in
  the matching (a tiny GT unit can be recovered by a tiny region) and in Hoover instances.
* Unassigned faces (negative label) belong to no region: they lower recall, IoU and coverage
  but are never counted as a region.
* Hoover et al. (1996) instances are classified in their order: correct detections first, so
  a unit that has a correct detection is not also counted as over-segmented (and a region
  that is a correct detection not as under-segmented). The README's literal wording would
  call a plane covered to 90 % by one region plus a one-face sliver "over-segmented".

Everything is vectorised: the region x unit contingency table is built once from the face
pairs (``np.unique`` on combined keys + ``np.bincount``), as a sparse list of non-zero cells,
and the Hungarian matching runs on at most U^2 candidate regions (sparse above a size
limit). On 2M faces and 500 units: 0.2 s with 3000 regions, 1.1 s with one region per face.

Modules: :mod:`~curvhist.evaluate.ground_truth` (loading), :mod:`~curvhist.evaluate.matching`
(contingency table, Hungarian matching), :mod:`~curvhist.evaluate.segmentation` (one function
per metric family), :mod:`~curvhist.evaluate.parameters` (parameter errors),
:mod:`~curvhist.evaluate.primitive_scores` (types, parameters, noise) and
:mod:`~curvhist.evaluate.files` (scoring files). The command line is ``curvhist evaluate``
(:mod:`curvhist.cli`).
"""

from ..geometry import mean_edge_length, triangle_areas
from ..primitive_types import PRIMITIVE_CODES, PRIMITIVE_TYPES
from .files import evaluate_files
from .ground_truth import GroundTruth, load_ground_truth
from .matching import Contingency, contingency, hungarian
from .parameters import parameter_errors
from .primitive_scores import score_noise, score_primitives
from .segmentation import (
    HOOVER_THRESHOLD,
    IOU_THRESHOLD,
    MIN_REGION_FRACTION,
    PURITY,
    SegmentationScore,
    score_segmentation,
)

#: The name of :data:`~curvhist.primitive_types.PRIMITIVE_TYPES` here before 0.2.
TYPES = PRIMITIVE_TYPES

__all__ = [
    "HOOVER_THRESHOLD",
    "IOU_THRESHOLD",
    "MIN_REGION_FRACTION",
    "PRIMITIVE_CODES",
    "PRIMITIVE_TYPES",
    "PURITY",
    "TYPES",
    "Contingency",
    "GroundTruth",
    "SegmentationScore",
    "contingency",
    "evaluate_files",
    "hungarian",
    "load_ground_truth",
    "mean_edge_length",
    "parameter_errors",
    "score_noise",
    "score_primitives",
    "score_segmentation",
    "triangle_areas",
]
