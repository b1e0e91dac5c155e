"""Strict readers of the text mesh formats: ASCII PLY, OFF, OBJ and ASCII STL.

trimesh reads these leniently: a PLY header that declares more vertices than there are makes
face lines into vertices, missing faces are not noticed, an OBJ index 0 becomes the last vertex.
These readers check every count a format states against what the file holds and raise
:class:`~curvhist.errors.MeshError` naming the line and what was expected.

One module per format (:mod:`.ply`, :mod:`.off`, :mod:`.obj`, :mod:`.stl`); the tokenizer
(:mod:`.tokens`) and the checks and arrays they share (:mod:`.shared`).
"""

from .obj import read_obj
from .off import read_off
from .ply import PlyElement, declared_elements, read_ascii_ply
from .shared import (
    RawMesh,
    as_indices,
    check_index_range,
    check_vertices,
    fan_triangles,
    plural,
    prefixed,
)
from .stl import read_ascii_stl
from .tokens import Tokens, blank_comments

__all__ = [
    "PlyElement",
    "RawMesh",
    "Tokens",
    "as_indices",
    "blank_comments",
    "check_index_range",
    "check_vertices",
    "declared_elements",
    "fan_triangles",
    "plural",
    "prefixed",
    "read_ascii_ply",
    "read_ascii_stl",
    "read_obj",
    "read_off",
]
