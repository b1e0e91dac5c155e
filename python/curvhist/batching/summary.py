"""The batch summary: one row per part in ``summary.parquet`` (pyarrow), ``summary.csv`` and
``summary.html`` (the table and the control charts), each written to a temporary name and
renamed, so that a reader never sees half a summary."""

from __future__ import annotations

import csv
import html
from pathlib import Path

from ..io import atomic_path
from .charts import chart_svg, individuals_limits
from .part import COLUMNS

#: Per-part quantities charted in scan order while no inspection gives key features.
CHARTED = (("noise_sigma", "noise sigma"), ("regions", "region count"))


def write_summary(rows: list[dict], out_dir: Path) -> dict[str, Path]:
    """Write the three summary files into ``out_dir``; returns their paths by kind."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {kind: out_dir / f"summary.{kind}" for kind in ("parquet", "csv", "html")}
    write_parquet(rows, paths["parquet"])
    write_csv(rows, paths["csv"])
    write_html(rows, paths["html"])
    return paths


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


def write_parquet(rows: list[dict], path: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pylist([{k: row.get(k) for k in COLUMNS} for row in rows], _schema())
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)


def write_csv(rows: list[dict], path: Path) -> None:
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=COLUMNS, extrasaction="ignore")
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
</style></head><body>
<h1>curvhist batch: {count} parts, {ok} ok, {failed} failed</h1>
<p>Control charts (Shewhart individuals, mean and 3-sigma limits from the moving range) of
per-part quantities in scan order; red points are out of control. Inspection against a
nominal, with its per-feature charts, needs <code>curvhist inspect</code>.</p>
{charts}
<h2>Parts</h2>
<table><thead><tr>{head}</tr></thead><tbody>
{body}
</tbody></table></body></html>
"""

TEXT_COLUMNS = ("file", "status", "error", "quality_verdict", "worker", "source", "output")


def write_html(rows: list[dict], path: Path) -> None:
    flagged = {name: _out_of_control(rows, name) for name, _ in CHARTED}
    charts = [chart_svg([row.get(name) for row in rows], title) for name, title in CHARTED]
    shown = [c for c in COLUMNS if c not in ("content_hash", "output")]
    body = "\n".join(_row_html(row, i, shown, flagged) for i, row in enumerate(rows))
    page = PAGE.format(
        count=len(rows),
        ok=sum(row.get("status") == "ok" for row in rows),
        failed=sum(row.get("status") == "failed" for row in rows),
        charts="\n".join(c for c in charts if c) or "<p>(too few parts for a chart)</p>",
        head="<th>#</th>" + "".join(f"<th>{html.escape(c)}</th>" for c in shown),
        body=body,
    )
    with atomic_path(path) as tmp:
        tmp.write_text(page)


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
        text = f"{value:.4g}" if isinstance(value, float) else ("" if value is None else value)
        if column == "file":
            text = Path(str(value)).name
        cells.append(f'<td class="{" ".join(classes)}">{html.escape(str(text))}</td>')
    classes = [row.get("status") or ""] + (
        ["ooc"] if any(index in f for f in flagged.values()) else []
    )
    return f'<tr class="{" ".join(classes)}">{"".join(cells)}</tr>'
