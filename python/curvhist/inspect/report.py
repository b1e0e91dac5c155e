"""``inspect.json``: the features with nominal, measured, deviation, tolerance and the ISO 14253-1
decision, the verdict, the alignment; and the files written beside it."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..jsonsafe import json_safe
from .sheet import Sheet, feature_id, region_summary
from .tolerances import SIDES, Tolerances, decide

INSPECT_SCHEMA_VERSION = "1.2"


def judge(row: dict, tolerances: Tolerances) -> dict:
    """Fill ``tolerance``, ``decision`` and ``pass`` of one feature row (which has ``id``,
    ``kind``, ``nominal``, ``measured``, ``U`` and ``length``)."""
    nominal = row["nominal"]
    if nominal is None and SIDES[row["kind"]] == "zone":
        nominal = 0.0
    row["nominal"] = nominal
    if row.get("border_only"):
        # no vertex a ring from the border: fitted on its border only, where the neighbour's
        # run-out biases it by more than the fit's uncertainty shows
        row.update(deviation=None if nominal is None else row["measured"] - nominal)
        row.update(tolerance=None, tolerance_source=None, **{"pass": None})
        row["decision"] = "not judged (region has no interior)"
        return row
    if nominal is None:
        row.update(deviation=None, tolerance=None, tolerance_source=None)
        row.update(decision="not judged (no nominal)", **{"pass": None})
        return row
    row["deviation"] = row["measured"] - nominal
    tolerance, source = tolerances.tolerance(row["id"], row["kind"], nominal, row["length"])
    decision = decide(row["kind"], row["deviation"], row["U"], tolerance)
    row.update(tolerance=tolerance, tolerance_source=source, decision=decision)
    if row["U"] > tolerance:
        row["decision_reason"] = "U exceeds the tolerance: not capable of a decision"
    row["pass"] = {"pass": True, "fail": False}.get(decision)
    return row


def verdict(rows: list[dict]) -> str:
    """``fail`` if any feature fails, else ``undecided`` if any is undecided, else ``pass``."""
    decisions = {row["decision"] for row in rows}
    if "fail" in decisions:
        return "fail"
    return "undecided" if "undecided" in decisions else "pass"


def sheet_rows(sheet: Sheet, tolerances: Tolerances) -> list[dict]:
    """Feature rows of a part measured alone: form and orientation judged against zero,
    sizes reported without a nominal."""
    rows = []
    for feature in sheet.features:
        labels = [r.label for r in feature["region_measures"]]
        row = _row(feature, feature_id(feature["kind"], labels), labels, None)
        rows.append(judge(row, tolerances))
    return rows


def _row(feature: dict, fid: str, labels, nominal) -> dict:
    return {
        "id": fid,
        "kind": feature["kind"],
        "iso1101": feature["iso1101"],
        "regions": [int(label) for label in labels],
        "nominal": nominal,
        "measured": feature["measured"],
        "unit": feature["unit"],
        "u": feature["u"],
        "U": feature["U"],
        "length": feature["length"],
        "border_only": feature["border_only"],
        "U_terms": feature.get("U_terms", {}),
        **({"form": feature["form"]} if "form" in feature else {}),
    }


def build_document(sheet: Sheet, rows: list[dict], tolerances: Tolerances, **sections) -> dict:
    """The whole ``inspect.json``."""
    failed = [row["id"] for row in rows if row["decision"] == "fail"]
    document = {
        "schema_version": INSPECT_SCHEMA_VERSION,
        "verdict": verdict(rows),
        "failed": failed,
        "units": {"length": "mm", "angle": "deg"},
        "uncertainty": "u: standard uncertainty of the least-squares fit (residual sigma, "
        "point count) propagated by Monte Carlo; U = 2 u (k = 2)",
        "tolerances": tolerances.describe(),
        "noise_sigma": sheet.noise_sigma,
        "mesh": {
            "vertices": sheet.mesh.vertex_count,
            "faces": sheet.mesh.face_count,
            "mean_edge_length": float(sheet.mesh.mean_edge_length),
        },
        "alignment": None,
        "features": rows,
        "regions": [region_summary(sheet.regions[k]) for k in sorted(sheet.regions)],
        "timings": sheet.timings,
    }
    document.update(sections)
    return json_safe(document)


def write_outputs(out_dir, document: dict, labels: np.ndarray, extra=None) -> dict:
    """``labels.npy`` (int32, one per scan face), the extra files (``{name: writer(path)}``)
    and ``inspect.json``, written into a staging folder and swapped in together
    (:mod:`curvhist.output_folder`: the folder holds this run's files or the old ones)."""
    from ..output_folder import held
    from ..report.files import write_label_array

    with held(out_dir) as folder:
        staging = Path(folder.staging)
        names = ["labels.npy", *(extra or {}), "inspect.json"]
        write_label_array(staging / "labels.npy", np.asarray(labels, np.int32))
        for name, writer in (extra or {}).items():
            writer(staging / name)
        text = json.dumps(document, indent=1, allow_nan=False) + "\n"
        (staging / "inspect.json").write_text(text)
        folder.commit()
    return {name: Path(folder.path) / name for name in names}
