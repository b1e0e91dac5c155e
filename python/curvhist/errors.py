"""Exceptions of curvhist.

:class:`MeshError` (a ``ValueError``) means the input cannot be processed: a missing, truncated
or unknown file, NaN coordinates, out-of-range indices, an empty mesh. The command line turns it
into a one-line message and exit code 2.
"""

from ._core import MeshError

__all__ = ["MeshError"]
