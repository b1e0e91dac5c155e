"""Leave-one-part-out selection in bench/segmentation_loo.py never uses the left-out part."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
loo = pytest.importorskip("segmentation_loo")


def _score(value: float) -> dict:
    return {
        "f1": value,
        "one_primitive": value,
        "mean_iou": value,
        "regions": 1,
        "primitives": 1,
        "over": 0,
        "under": 0,
    }


def _scores(table: dict[tuple[str, str], float]) -> dict:
    return {(p, "noise0.0", n): _score(v) for (p, n), v in table.items()}


PARTS = [
    {"name": n, "set": s, "folder": Path(".")}
    for n, s in (("a", "dev"), ("b", "dev"), ("c", "new"))
]
SETTINGS = {"first": {}, "second": {"x": 1}}


def test_left_out_part_does_not_vote():
    # "second" is far better on c alone, "first" slightly better on a and b: pooled over all
    # parts "second" wins (in-sample), but c left out must get "first".
    scores = _scores(
        {
            ("a", "first"): 0.8,
            ("a", "second"): 0.7,
            ("b", "first"): 0.8,
            ("b", "second"): 0.7,
            ("c", "first"): 0.1,
            ("c", "second"): 0.9,
        }
    )
    result = loo.leave_one_part_out(PARTS, ["noise0.0"], SETTINGS, scores)
    chosen = {r["part"]: r["chosen"] for r in result["rows"]}
    assert chosen == {"a": "second", "b": "second", "c": "first"}
    assert result["in_sample_means"]["noise0.0"]["setting"] == "second"
    assert result["loo_means"]["noise0.0"]["new"]["f1"] == pytest.approx(0.1)
    assert result["loo_means"]["noise0.0"]["all"]["f1"] == pytest.approx((0.7 + 0.7 + 0.1) / 3)
    assert result["in_sample_means"]["noise0.0"]["all"]["f1"] == pytest.approx(2.3 / 3)


def test_ties_keep_the_first_setting():
    scores = _scores({(p, n): 0.5 for p in "abc" for n in SETTINGS})
    result = loo.leave_one_part_out(PARTS, ["noise0.0"], SETTINGS, scores)
    assert {r["chosen"] for r in result["rows"]} == {"first"}
