"""The batch summary: one row per part in ``summary.parquet`` (pyarrow), ``summary.csv`` and
``summary.html`` (the table and the control charts); for an inspection batch also one row per
part and judged feature in ``features.parquet`` and ``features.csv``. Each file is written to a
temporary name and renamed, so that a reader never sees half a summary."""

from __future__ import annotations

import csv
import html
from pathlib import Path

from ..io import atomic_path
from .charts import MAX_FEATURE_CHARTS, chart_svg, feature_series, individuals_limits, key_features
from .part import COLUMNS

#: Per-part quantities charted in scan order (with the key features of an inspection).
CHARTED = (("noise_sigma", "noise sigma"), ("regions", "region count"))

#: Columns of ``features.parquet``: the part (file and position in scan order) and one judged
#: feature of its ``inspect.json``.
FEATURE_COLUMNS = (
    "file",
    "position",
    "id",
    "kind",
    "unit",
    "nominal",
    "measured",
    "deviation",
    "U",
    "tolerance",
    "decision",
    "out_of_tolerance",
)


def write_summary(rows: list[dict], out_dir: Path, named_features=()) -> dict[str, Path]:
    """Write the summary files into ``out_dir`` (the feature files when a row has inspected
    features); returns their paths by kind. ``named_features``: feature ids the tolerance
    file names, charted first."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {kind: out_dir / f"summary.{kind}" for kind in ("parquet", "csv", "html")}
    write_table(rows, COLUMNS, _schema(), paths["parquet"], paths["csv"])
    if any(row.get("features") is not None for row in rows):
        paths["features_parquet"] = out_dir / "features.parquet"
        paths["features_csv"] = out_dir / "features.csv"
        points = feature_points(rows)
        write_table(points, FEATURE_COLUMNS, None, paths["features_parquet"], paths["features_csv"])
    write_html(rows, paths["html"], named_features)
    return paths


def feature_points(rows: list[dict]) -> list[dict]:
    """One dict per part and judged feature, in scan order."""
    return [
        {**point, "file": row["file"], "position": position}
        for position, row in enumerate(rows)
        for point in row.get("features") or ()
    ]


def _schema():
    import pyarrow as pa

    kinds = {"faces": pa.int64(), "regions": pa.int64(), "noise_sigma": pa.float64()}
    fields = []
    for name in COLUMNS:
        if name in kinds:
            kind = kinds[name]
        elif name.startswith("n_"):
            kind = pa.int64()
        elif name.startswith("time_"):
            kind = pa.float64()
        else:
            kind = pa.string()
        fields.append(pa.field(name, kind))
    return pa.schema(fields)


def _feature_schema():
    import pyarrow as pa

    text = ("file", "id", "kind", "unit", "decision")
    kinds = {"position": pa.int64(), "out_of_tolerance": pa.bool_()}
    return pa.schema(
        [
            pa.field(name, pa.string() if name in text else kinds.get(name, pa.float64()))
            for name in FEATURE_COLUMNS
        ]
    )


def write_table(rows: list[dict], columns, schema, parquet: Path, csv_path: Path) -> None:
    """``rows`` (their ``columns``) as Parquet (``schema``; None: the features' schema) and
    CSV."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    schema = schema or _feature_schema()
    table = pa.Table.from_pylist([{k: row.get(k) for k in columns} for row in rows], schema)
    with atomic_path(parquet) as tmp:
        pq.write_table(table, tmp)
    with atomic_path(csv_path) as tmp, open(tmp, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)


def read_summary(out_dir: Path) -> list[dict]:
    """The rows of ``summary.parquet`` in ``out_dir`` (an empty list when there is none)."""
    import pyarrow.parquet as pq

    path = Path(out_dir) / "summary.parquet"
    return pq.read_table(path).to_pylist() if path.is_file() else []


# ---- summary.html -----------------------------------------------------------------------------

PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>curvhist batch summary</title>
<style>
body {{ font-family: sans-serif; margin: 1.5em; }}
table {{ border-collapse: collapse; font-size: 12px; }}
th, td {{ border: 1px solid #ccc; padding: 2px 6px; text-align: right; }}
td.text {{ text-align: left; }}
tr.failed {{ background: #fde0e0; }}
tr.ooc td.ooc {{ color: #d62728; font-weight: bold; }}
tr.nogo td.nogo {{ color: #ff7f0e; font-weight: bold; }}
</style></head><body>
<h1>curvhist batch: {count} parts, {ok} ok, {failed} failed</h1>
<p>Control charts (Shewhart individuals, mean and 3-sigma limits from the moving range,
dashed) of per-part quantities in scan order; red points are out of control.{inspection}</p>
{charts}
<h2>Parts</h2>
<table><thead><tr>{head}</tr></thead><tbody>
{body}
</tbody></table></body></html>
"""

TEXT_COLUMNS = (
    "file",
    "status",
    "error",
    "quality_verdict",
    "inspection_verdict",
    "worker",
    "source",
    "output",
)
INSPECTION_COLUMNS = (
    "inspection_verdict",
    "n_out_of_tolerance",
    "n_features_missing",
    "time_inspect",
)


INSPECTION_NOTE = (
    " Then one chart per key feature of the inspection (at most {most}: the features of the "
    "tolerance file, then the most often out of tolerance, then the closest to their "
    "tolerance; all in features.parquet): the measured value, the tolerance limits dotted "
    "green, parts out of tolerance (ISO 14253-1 fail) crossed orange."
)


def write_html(rows: list[dict], path: Path, named_features=()) -> None:
    flagged = {name: _out_of_control(rows, name) for name, _ in CHARTED}
    charts = [chart_svg([row.get(name) for row in rows], title) for name, title in CHARTED]
    features = key_features(rows, set(named_features))
    charts += [_feature_chart(rows, fid) for fid in features]
    shown = [c for c in COLUMNS if c not in ("content_hash", "output")]
    if not any(row.get("inspection_verdict") for row in rows):
        shown = [c for c in shown if c not in INSPECTION_COLUMNS]
    body = "\n".join(_row_html(row, i, shown, flagged) for i, row in enumerate(rows))
    page = PAGE.format(
        count=len(rows),
        ok=sum(row.get("status") == "ok" for row in rows),
        failed=sum(row.get("status") == "failed" for row in rows),
        inspection=INSPECTION_NOTE.format(most=MAX_FEATURE_CHARTS) if features else "",
        charts="\n".join(c for c in charts if c) or "<p>(too few parts for a chart)</p>",
        head="<th>#</th>" + "".join(f"<th>{html.escape(c)}</th>" for c in shown),
        body=body,
    )
    with atomic_path(path) as tmp:
        tmp.write_text(page)


def _feature_chart(rows: list[dict], fid: str) -> str | None:
    """The chart of one key feature with a caption naming the parts out of tolerance and out
    of control (by their # in the table)."""
    series = feature_series(rows, fid)
    unit = f" ({series['unit']})" if series["unit"] else ""
    svg = chart_svg(
        series["values"],
        f"{fid}{unit}",
        out_of_tolerance=series["out_of_tolerance"],
        specification=series["specification"],
    )
    if svg is None:
        return None
    out_of_control = individuals_limits(series["values"])["out_of_control"]
    caption = (
        f"{html.escape(fid)}: out of tolerance: {_part_list(series['out_of_tolerance'])}; "
        f"out of control: {_part_list(out_of_control)}"
    )
    return f'<figure class="feature">{svg}<figcaption>{caption}</figcaption></figure>'


def _part_list(indices) -> str:
    return ", ".join(f"#{i}" for i in indices) or "none"


def _out_of_control(rows: list[dict], name: str) -> set[int]:
    limits = individuals_limits([row.get(name) for row in rows])
    return set(limits["out_of_control"]) if limits else set()


def _row_html(row: dict, index: int, shown: list[str], flagged: dict) -> str:
    cells = [f"<td>{index}</td>"]  # the part's position on the charts' axis
    for column in shown:
        value = row.get(column)
        classes = ["text"] if column in TEXT_COLUMNS else []
        if index in flagged.get(column, ()):
            classes.append("ooc")
        if column == "inspection_verdict" and value == "fail":
            classes.append("nogo")
        text = f"{value:.4g}" if isinstance(value, float) else ("" if value is None else value)
        if column == "file":
            text = Path(str(value)).name
        cells.append(f'<td class="{" ".join(classes)}">{html.escape(str(text))}</td>')
    classes = [row.get("status") or ""] + (
        ["ooc"] if any(index in f for f in flagged.values()) else []
    )
    if row.get("inspection_verdict") == "fail":
        classes.append("nogo")
    return f'<tr class="{" ".join(classes)}">{"".join(cells)}</tr>'
