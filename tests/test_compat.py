"""Names code written against curvhist 0.1 imports still work after the package split."""

from __future__ import annotations


def test_former_module_and_names_still_import():
    from curvhist.evaluate import TYPES, load_ground_truth, score_primitives, score_segmentation
    from curvhist.html_report import MAX_DISPLAY_FACES, decimate
    from curvhist.primitives import as_labels
    from curvhist.report import TYPE_COLORS, TYPE_COLOURS, plain, write_analysis
    from curvhist.segment import label_colors, label_colours

    assert callable(load_ground_truth) and callable(score_primitives)
    assert callable(score_segmentation) and callable(write_analysis) and callable(decimate)
    assert TYPES[0] == "plane" and MAX_DISPLAY_FACES > 0 and TYPE_COLORS is TYPE_COLOURS
    assert label_colors is label_colours and plain({"a": float("nan")}) == {"a": None}
    assert as_labels([1.0, 2.0]).tolist() == [1, 2]
