"""What the report's pictures share (a leaf: numpy only): type colours, label colours, the
per-face primitive type codes and the per-face mean curvature."""

from __future__ import annotations

import numpy as np

from ..primitive_types import PRIMITIVE_TYPES, type_or_other

#: Colour of each primitive type in the HTML page; ``None``: a face with no primitive.
TYPE_COLOURS = {
    "plane": "#4e79a7",
    "cylinder": "#f28e2b",
    "cone": "#59a14f",
    "sphere": "#e15759",
    "torus": "#b07aa1",
    "other": "#9c755f",
    None: "#bab0ac",
}


def label_colours(labels: np.ndarray) -> np.ndarray:
    """(F, 3) uint8 colours: a fixed, well-spread colour per label (golden-ratio hues), grey
    for -1. Deterministic, so the same labels always look the same."""
    labels = np.asarray(labels)
    hue = (np.maximum(labels, 0) * 0.618033988749895) % 1.0
    sat = np.where(labels % 2 == 0, 0.65, 0.9)
    val = np.where(labels % 3 == 0, 0.95, 0.8)
    i = np.floor(hue * 6).astype(int) % 6
    f = hue * 6 - np.floor(hue * 6)
    p, q, t = val * (1 - sat), val * (1 - f * sat), val * (1 - (1 - f) * sat)
    choices = [(val, t, p), (q, val, p), (p, val, t), (p, q, val), (t, p, val), (val, p, q)]
    rgb = np.zeros((len(labels), 3))
    for k, (r, g, b) in enumerate(choices):
        mask = i == k
        rgb[mask] = np.stack([r[mask], g[mask], b[mask]], axis=1)
    rgb[labels < 0] = 0.5
    return np.round(rgb * 255).astype(np.uint8)


def hex_colours(rgb: np.ndarray) -> list[str]:
    """``#rrggbb`` strings of (n, 3) integer colours."""
    return [f"#{r:02x}{g:02x}{b:02x}" for r, g, b in np.asarray(rgb, dtype=int)]


def type_codes(regions: list[dict], labels: np.ndarray) -> np.ndarray:
    """(F,) int8: per face the code of its region's primitive type in
    :data:`~curvhist.primitive_types.PRIMITIVE_TYPES` (unknown types count as ``other``), -1
    where the face has no region or no primitive."""
    size = int(labels.max(initial=-1)) + 1
    table = np.full(size + 1, -1, np.int8)  # last entry: faces labelled -1
    for row in regions:
        kind = row.get("type")
        if kind is not None and 0 <= row["label"] < size:
            table[row["label"]] = PRIMITIVE_TYPES.index(type_or_other(kind))
    return table[np.where(labels >= 0, labels, size)]


def face_mean_curvature(result, faces: np.ndarray | None = None) -> np.ndarray:
    """Per face of ``result.mesh`` (those indexed by ``faces``, default all), the mean of its
    vertices' normalized mean curvature over those where it is defined (NaN where none is).

    Computed by the core in parallel (``CoreMesh.face_means``): the corners summed in order
    with undefined ones as 0, divided once by their count, the bits of the numpy sum over
    the (face, corner) table, with one value per face as the only temporary."""
    values = np.ascontiguousarray(result.curvature.normalized("mean"), dtype=np.float64)
    chosen = None if faces is None else np.ascontiguousarray(faces, dtype=np.uint32)
    return result.mesh._core.face_means(values, chosen)
