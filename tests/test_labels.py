"""Per-face labels (curvhist.labels): one validation for every stage and file."""

from __future__ import annotations

import numpy as np
import pytest

from curvhist import MeshError
from curvhist.labels import as_labels, read_labels


def test_integers_booleans_and_whole_floats_are_labels():
    assert as_labels(np.array([3, -1, 0], np.int32)).dtype == np.int64
    assert as_labels(np.array([True, False])).tolist() == [1, 0]
    assert as_labels(np.array([2.0, -1.0])).tolist() == [2, -1]

    class Segmentation:
        labels = np.array([0, 0, 1])

    assert as_labels(Segmentation(), 3).tolist() == [0, 0, 1]


@pytest.mark.parametrize(
    "labels,message",
    [
        (np.array([0.5, 1.0]), "must be integers"),
        (np.array([np.nan, 1.0]), "must be integers"),
        (np.array(["a", "b"]), "must be integers"),
        (np.zeros((2, 2), np.int64), "one integer per face"),
        (np.zeros(3, np.int64), "one integer per face (2)"),
    ],
)
def test_anything_else_is_a_value_error_naming_what(labels, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")) as info:
        as_labels(labels, 2 if labels.ndim == 1 and len(labels) == 3 else None, what="my labels")
    assert str(info.value).startswith("my labels")


def test_files_that_cannot_be_read_are_mesh_errors(tmp_path):
    good = tmp_path / "good.npy"
    np.save(good, np.arange(4))
    assert read_labels(good, 4).tolist() == [0, 1, 2, 3]
    empty = tmp_path / "empty.npy"
    empty.write_bytes(b"")
    text = tmp_path / "text.npy"
    text.write_text("not numpy")
    for path, message in [
        (tmp_path / "missing.npy", "file not found"),
        (empty, "cannot read"),
        (text, "cannot read"),
        (good, "one integer per face (5)"),
    ]:
        with pytest.raises(MeshError) as info:
            read_labels(path, 5)
        assert message in str(info.value) and "\n" not in str(info.value)
