"""Former home of the HTML page and display decimation, kept so that imports written against
curvhist 0.1 still work: see :mod:`curvhist.report.html` and :mod:`curvhist.report.display`."""

from .report.display import MAX_DISPLAY_FACES, DisplayMesh, decimate, decimate_for_display
from .report.html import render_html, write_html

__all__ = [
    "MAX_DISPLAY_FACES",
    "DisplayMesh",
    "decimate",
    "decimate_for_display",
    "render_html",
    "write_html",
]
