"""A scan against its nominal: regions matched through the aligned surface, every feature of the
nominal's sheet measured again on the matched scan regions, per-vertex deviations."""

from __future__ import annotations

import numpy as np

from .measure import pair_feature, region_features, settle_uncertainty, size_feature
from .sheet import Sheet, feature_id

#: A scan region matches the nominal region holding this share of its aligned vertices (and
#: of the same primitive type).
MATCH_SHARE = 0.5


def match_regions(scan: Sheet, nominal: Sheet, nominal_face_of_vertex: np.ndarray) -> dict:
    """``{nominal label: scan label}``: each scan region votes with its vertices for the
    nominal region of their nearest nominal face; the majority (>= MATCH_SHARE, same type)
    wins, and each nominal region keeps the scan region with the largest area on it (its
    area times its vote share: a scan region straddling two nominal faces at a share just
    over one half no longer wins over one lying whole on the face because it is larger;
    measured: that flipped with the ties of a single nearest face, at 1e-15 pose changes)."""
    index = scan.region_index()
    nominal_labels = np.asarray(nominal.labels)[nominal_face_of_vertex]
    matches: dict[int, tuple[float, int]] = {}
    for label, region in scan.regions.items():
        vertices = index.vertices(label)
        votes = nominal_labels[vertices]
        votes = votes[votes >= 0]
        if len(votes) == 0:
            continue
        values, counts = np.unique(votes, return_counts=True)
        winner = int(values[np.argmax(counts)])
        share = counts.max() / len(vertices)
        target = nominal.regions.get(winner)
        if share < MATCH_SHARE or target is None or target.type != region.type:
            continue
        on_face = region.area * share
        if winner not in matches or matches[winner][0] < on_face:
            matches[winner] = (on_face, label)
    return {k: v[1] for k, v in matches.items()}


def _measure_like(feature: dict, scan: Sheet, match: dict):
    """The scan's value of a nominal feature (same kind, matched regions), or None."""
    nominal_regions = feature["region_measures"]
    try:
        regions = [scan.regions[match[r.label]] for r in nominal_regions]
    except KeyError:
        return None
    if len(regions) == 1:
        size = size_feature(regions[0], feature["kind"])
        if size is not None:
            return size
        same = [f for f in region_features(regions[0]) if f["kind"] == feature["kind"]]
        return same[0] if same else None
    return pair_feature(feature["kind"], regions[0], regions[1])


def feature_rows(scan: Sheet, nominal: Sheet, match: dict) -> tuple[list[dict], list[dict]]:
    """(rows of matched features, missing features) with the nominal's ids (``N`` labels)."""
    rows, missing = [], []
    for feature in nominal.features:
        labels = [r.label for r in feature["region_measures"]]
        fid = feature_id(feature["kind"], labels, prefix="N")
        measured = _measure_like(feature, scan, match)
        if measured is None:
            missing.append({"id": fid, "kind": feature["kind"], "nominal_regions": labels})
            continue
        scan_labels = [r.label for r in measured["region_measures"]]
        nominal_value = feature["measured"] if _is_size(feature["kind"]) else 0.0
        size = _is_size(feature["kind"])
        nominal_u = settle_uncertainty(feature).get("U", 0.0) if size else 0.0
        expanded = _combined(measured["U"], nominal_u)
        row = {
            "id": fid,
            "kind": feature["kind"],
            "iso1101": feature["iso1101"],
            "regions": scan_labels,
            "nominal_regions": labels,
            "nominal": nominal_value,
            "measured": measured["measured"],
            "unit": measured["unit"],
            "u": 0.5 * expanded,
            "U": expanded,
            "length": feature["length"],
            "border_only": bool(measured["border_only"] or feature.get("border_only")),
            "U_terms": measured.get("U_terms", {}) | {"nominal": float(nominal_u)},
        }
        if "form" in measured:
            row["form"] = measured["form"]
        rows.append(row)
    return rows, missing


def _combined(scan_u: float, nominal_u: float) -> float:
    """Expanded uncertainty of measured - nominal when the nominal is itself measured (a
    tessellation or a golden part): the two independent uncertainties in quadrature."""
    return float(np.hypot(scan_u, nominal_u))


def _is_size(kind: str) -> bool:
    from .tolerances import SIDES

    return SIDES[kind] == "size"


def extra_regions(scan: Sheet, match: dict) -> list[dict]:
    """Scan regions with a primitive that match no nominal region."""
    used = set(match.values())
    return [
        {"label": label, "type": r.type, "area": r.area}
        for label, r in sorted(scan.regions.items())
        if label not in used
    ]


def region_deviation_stats(index, deviation, band: float) -> list[dict]:
    """Per scan region (``index``: :class:`~.regions.RegionIndex`): mean, std, min, max of
    its vertices' signed deviations and the share outside +- ``band``."""
    stats = []
    for label in index.region_labels[index.region_labels >= 0]:
        values = deviation[index.vertices(label)]
        stats.append(
            {
                "label": int(label),
                "mean": float(values.mean()),
                "std": float(values.std()),
                "min": float(values.min()),
                "max": float(values.max()),
                "outside_share": float(np.mean(np.abs(values) > band)),
            }
        )
    return stats


def diverging_colours(deviation: np.ndarray, band: float) -> np.ndarray:
    """(n, 3) uint8 blue-white-red colours, saturated at +- 2 ``band``."""
    t = np.clip(deviation / (2 * band), -1, 1)
    white = np.array([247, 247, 247], float)
    red, blue = np.array([178, 24, 43], float), np.array([33, 102, 172], float)
    colour = np.where(
        t[:, None] >= 0, white + t[:, None] * (red - white), white - t[:, None] * (blue - white)
    )
    return np.round(colour).astype(np.uint8)
