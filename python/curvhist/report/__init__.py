"""Writing results: the JSON report, labels, a labelled mesh, figures and the HTML page.

The report renders whatever the :class:`~curvhist.pipeline.PipelineResult` holds: the
curvature histograms always; regions, primitives and quality when those stages ran (their
fields are read by name from objects or dicts). One module a job, imports one way
(``style`` <- ``document``, ``files``, ``display`` <- ``html`` <- ``writer``):

* :mod:`~curvhist.report.style`: type and label colours, per-face type codes and mean
  curvature (a leaf);
* :mod:`~curvhist.report.document`: the sections of ``report.json``; its schema is
  ``report.schema.json`` beside it, documented in ``docs/report-schema.md``;
* :mod:`~curvhist.report.files`: ``report.json``, ``labels.npy``, ``segments.ply``,
  ``curvature.npz``, ``histograms.png``;
* :mod:`~curvhist.report.display`: the decimated mesh the 3D view draws;
* :mod:`~curvhist.report.html`: ``report.html``;
* :mod:`~curvhist.report.writer`: :func:`write_analysis`, all of them into one folder.
"""

from ..jsonsafe import json_safe as plain
from ..primitive_types import PRIMITIVE_TYPES
from .display import MAX_DISPLAY_FACES, DisplayMesh, decimate, decimate_for_display
from .document import (
    PRIMITIVE_KEYS,
    REPORT_SCHEMA_VERSION,
    SCHEMA_PATH,
    build_report,
    face_mean_curvature,
    histogram_summaries,
    load_schema,
    mesh_summary,
    quality_summary,
    region_table,
    segmentation_driver,
    segmentation_summary,
)
from .files import curvature_arrays, dumps, write_curvature, write_json, write_labels
from .html import render_html, write_html
from .style import TYPE_COLOURS, label_colours, type_codes
from .writer import WrittenFiles, preload, write_analysis

#: American spelling of :data:`TYPE_COLOURS`, kept for code written against curvhist 0.1.
TYPE_COLORS = TYPE_COLOURS

__all__ = [
    "MAX_DISPLAY_FACES",
    "PRIMITIVE_KEYS",
    "PRIMITIVE_TYPES",
    "REPORT_SCHEMA_VERSION",
    "SCHEMA_PATH",
    "TYPE_COLORS",
    "TYPE_COLOURS",
    "DisplayMesh",
    "WrittenFiles",
    "build_report",
    "curvature_arrays",
    "decimate",
    "decimate_for_display",
    "dumps",
    "face_mean_curvature",
    "histogram_summaries",
    "label_colours",
    "load_schema",
    "mesh_summary",
    "plain",
    "preload",
    "quality_summary",
    "region_table",
    "render_html",
    "segmentation_driver",
    "segmentation_summary",
    "type_codes",
    "write_analysis",
    "write_curvature",
    "write_html",
    "write_json",
    "write_labels",
]
