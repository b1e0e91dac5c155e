"""The fit-verified segmentation's split on a noisy part: parts whose residuals are structured
(one fit bridging several primitives) are not taken (docs/segmentation.md, "Structured
residuals stop the split")."""

from __future__ import annotations

import warnings

import curvhist
from curvhist.evaluate import load_ground_truth, score_segmentation
from support import shared_path


def _score(name: str, variant: str):
    truth = load_ground_truth(shared_path("synthetic", f"{name}.gt.json"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        mesh = curvhist.load(shared_path("synthetic", f"{name}.{variant}.ply"))
    return score_segmentation(curvhist.segment(mesh).labels, truth)


def test_structured_parts_are_not_taken_on_a_noisy_shaft():
    # At noise 0.3 the split's growth used to bend one cylinder or torus over a shoulder, its
    # fillet and the next step (F1 0.50, one-primitive share 0.25 before the structure check).
    score = _score("stepped_shaft", "noise0.3")
    assert score.f1 >= 0.6, score.f1
    assert score.one_primitive_fraction >= 0.3, score.one_primitive_fraction


def test_a_clean_part_is_segmented_as_before():
    # The structure checks apply to noisy meshes only: a clean part stays exact.
    score = _score("stepped_shaft", "noise0.0")
    assert score.f1 == 1.0 and score.one_primitive_fraction == 1.0
