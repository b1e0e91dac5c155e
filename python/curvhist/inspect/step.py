"""A STEP file as the nominal (``--nominal part.step``): its analytic B-rep faces are the exact
nominal primitives (issue 11). Needs the optional extra ``curvhist[step]`` (``cadquery-ocp``,
OpenCASCADE's Python bindings).

Each B-rep face is tessellated by OpenCASCADE (``BRepMesh_IncrementalMesh``; the tessellation
gives the alignment its surface and the deviations their triangles) and labelled by its face
index; a plane, cylinder, cone, sphere or torus face is measured on that tessellation like any
region and then given its exact parameters from the B-rep (zero uncertainty), so every nominal
feature (sizes, angles, distances) is the CAD's. Other faces (B-splines, extrusions) keep
their tessellation for the deviations and have no feature.
"""

from __future__ import annotations

import numpy as np

from ..errors import MeshError
from .fit import CHARTS, Fit
from .measure import pair_feature, region_features, related_pairs
from .regions import RegionIndex
from .sheet import Sheet, face_adjacency_neighbours

STEP_SUFFIXES = (".step", ".stp")
#: Chord tolerance of the tessellation as a share of the bounding-box diagonal, and the
#: angular tolerance (radians).
LINEAR_DEFLECTION, ANGULAR_DEFLECTION = 1e-3, 0.2


#: The OpenCASCADE modules read here.
OCP_MODULES = (
    "BRep",
    "BRepAdaptor",
    "BRepMesh",
    "GeomAbs",
    "IFSelect",
    "STEPControl",
    "TopAbs",
    "TopExp",
    "TopLoc",
    "TopoDS",
)


def _ocp() -> dict:
    """The OpenCASCADE modules by name; one line of error without the extra."""
    import importlib

    try:
        return {name: importlib.import_module(f"OCP.{name}") for name in OCP_MODULES}
    except ImportError:
        raise MeshError(
            "a STEP nominal needs OpenCASCADE: pip install 'curvhist[step]' (cadquery-ocp)"
        ) from None


def read_shape(path):
    """The B-rep shape of a STEP file (one line of error otherwise)."""
    ocp = _ocp()
    reader = ocp["STEPControl"].STEPControl_Reader()
    if reader.ReadFile(str(path)) != ocp["IFSelect"].IFSelect_RetDone:
        raise MeshError(f"{path}: not a readable STEP file")
    reader.TransferRoots()
    shape = reader.OneShape()
    if shape.IsNull():
        raise MeshError(f"{path}: the STEP file holds no shape")
    return shape


def _faces(shape):
    ocp = _ocp()
    explorer = ocp["TopExp"].TopExp_Explorer(shape, ocp["TopAbs"].TopAbs_FACE)
    while explorer.More():
        yield ocp["TopoDS"].TopoDS.Face(explorer.Current())
        explorer.Next()


def _xyz(p) -> np.ndarray:
    return np.array([p.X(), p.Y(), p.Z()], float)


def analytic_primitive(face) -> tuple[str, dict] | None:
    """(type, params in curvhist's convention) of a B-rep face, None for a free-form face.
    Plane normals point out of the material (the face's orientation)."""
    ocp = _ocp()
    kinds = ocp["GeomAbs"]
    surface = ocp["BRepAdaptor"].BRepAdaptor_Surface(face, True)
    kind = surface.GetType()
    reversed_face = face.Orientation() == ocp["TopAbs"].TopAbs_REVERSED
    if kind == kinds.GeomAbs_Plane:
        plane = surface.Plane()
        normal = _xyz(plane.Axis().Direction())
        normal = -normal if reversed_face != (not plane.Direct()) else normal
        return "plane", {"normal": normal, "offset": float(normal @ _xyz(plane.Location()))}
    if kind == kinds.GeomAbs_Cylinder:
        cylinder = surface.Cylinder()
        axis = cylinder.Axis()
        point = _xyz(axis.Location())
        return "cylinder", {
            "axis": _xyz(axis.Direction()),
            "point": point,
            "radius": cylinder.Radius(),
        }
    if kind == kinds.GeomAbs_Cone:
        cone = surface.Cone()
        axis, angle = _xyz(cone.Axis().Direction()), cone.SemiAngle()
        axis = axis if angle >= 0 else -axis  # the radius grows along +axis
        return "cone", {"apex": _xyz(cone.Apex()), "axis": axis, "half_angle": abs(angle)}
    if kind == kinds.GeomAbs_Sphere:
        sphere = surface.Sphere()
        return "sphere", {"center": _xyz(sphere.Location()), "radius": sphere.Radius()}
    if kind == kinds.GeomAbs_Torus:
        torus = surface.Torus()
        return "torus", {
            "center": _xyz(torus.Location()),
            "axis": _xyz(torus.Axis().Direction()),
            "major_radius": torus.MajorRadius(),
            "minor_radius": torus.MinorRadius(),
        }
    return None


def tessellate(shape) -> tuple[np.ndarray, np.ndarray, np.ndarray, list]:
    """(vertices, faces, labels, B-rep faces): OpenCASCADE's triangulation of every face,
    outward (reversed faces flipped), welded where face borders share nodes."""
    ocp = _ocp()
    box = _bounding_diagonal(shape)
    ocp["BRepMesh"].BRepMesh_IncrementalMesh(
        shape, LINEAR_DEFLECTION * box, False, ANGULAR_DEFLECTION, True
    )
    vertices, triangles, labels, faces = [], [], [], []
    offset = 0
    for label, face in enumerate(_faces(shape)):
        location = ocp["TopLoc"].TopLoc_Location()
        mesh = ocp["BRep"].BRep_Tool.Triangulation_s(face, location)
        faces.append(face)
        if mesh is None:
            continue
        transform = location.Transformation()
        nodes = np.array(
            [_xyz(mesh.Node(i).Transformed(transform)) for i in range(1, mesh.NbNodes() + 1)]
        )
        corners = (
            np.array([mesh.Triangle(i).Get() for i in range(1, mesh.NbTriangles() + 1)], np.int64)
            - 1
        )
        if face.Orientation() == ocp["TopAbs"].TopAbs_REVERSED:
            corners = corners[:, ::-1]
        vertices.append(nodes)
        triangles.append(corners + offset)
        labels.append(np.full(len(corners), label, np.int64))
        offset += len(nodes)
    if not triangles:
        raise MeshError("the STEP shape has no faces to tessellate")
    points, corners, labels = weld(
        np.concatenate(vertices), np.concatenate(triangles), np.concatenate(labels), 1e-7
    )
    return points, corners, labels, faces


def _bounding_diagonal(shape) -> float:
    from OCP.Bnd import Bnd_Box
    from OCP.BRepBndLib import BRepBndLib

    box = Bnd_Box()
    BRepBndLib.Add_s(shape, box)
    low, high = box.CornerMin(), box.CornerMax()
    return float(np.linalg.norm(_xyz(high) - _xyz(low))) or 1.0


def weld(points: np.ndarray, corners: np.ndarray, labels: np.ndarray, share: float):
    """(points, corners, labels) with the points closer than ``share`` of the bounding-box
    diagonal merged (the nodes a face border shares have the same coordinates in
    OpenCASCADE's triangulations, up to rounding): the core's weld
    (:func:`curvhist._core.repair_mesh`, orientation kept), which also drops the faces the
    weld makes degenerate; ``labels`` follow the faces kept."""
    from .. import _core

    _, points, corners, _, _, kept = _core.repair_mesh(
        np.ascontiguousarray(points, np.float64),
        np.ascontiguousarray(corners, np.int64),
        True,
        False,
        share,
    )
    return np.asarray(points), np.asarray(corners, np.int64), labels[np.asarray(kept, np.int64)]


#: Longest edge of the nominal surface as a share of the bounding-box diagonal: OpenCASCADE
#: meshes a plane with as few triangles as its outline needs (a box face: 2), and the
#: alignment's point-to-plane steps and the deviations need a surface sampled like a scan.
MAX_EDGE_SHARE = 1 / 200


def exact_region(mesh, index, label: int, kind: str, params: dict):
    """The :class:`~.measure.RegionMeasure` of a B-rep face: its exact parameters with no
    uncertainty, its vertices (extents, centroids), area; form error zero by definition."""
    from .measure import BORDER_RINGS, FORM_KINDS, RegionMeasure, _extent

    chart = CHARTS[kind](params)
    theta = chart.start(params)
    points = np.asarray(mesh.vertices, float)[index.vertices(label)]
    fit = Fit(
        kind, chart.params(theta), theta, np.zeros((chart.size,) * 2), 0.0, len(points), chart
    )
    name, iso = FORM_KINDS[kind]
    form = {"kind": name, "iso1101": iso, "value": 0.0, "u": 0.0, "rms": 0.0, "rms_raw": 0.0}
    form |= {"peak_to_valley_raw": 0.0, "method": "exact (STEP B-rep face)"}
    length, width = _extent(kind, fit, points)
    area = float(mesh.face_areas()[index.faces_of(label)].sum())
    return RegionMeasure(label, kind, fit, area, points, length, width, 0.0, form, BORDER_RINGS)


def project(kind: str, params: dict, points: np.ndarray) -> np.ndarray:
    """The closest points of the exact surface (new vertices of the refined tessellation lie
    on chords)."""
    p = {k: np.asarray(v, float) for k, v in params.items()}
    if kind == "plane":
        return points - np.outer(points @ p["normal"] - p["offset"], p["normal"])
    if kind == "sphere":
        w = points - p["center"]
        return p["center"] + p["radius"] * w / np.linalg.norm(w, axis=1, keepdims=True)
    origin = p.get("point", p.get("apex", p.get("center")))
    axis = p["axis"]
    w = points - origin
    h = w @ axis
    radial = w - np.outer(h, axis)
    rho = np.linalg.norm(radial, axis=1)
    unit = radial / np.maximum(rho, 1e-300)[:, None]
    if kind == "cylinder":
        rho, h = np.full_like(rho, float(p["radius"])), h
    elif kind == "cone":
        sin, cos = np.sin(p["half_angle"]), np.cos(p["half_angle"])
        t = np.maximum(rho * sin + h * cos, 0.0)
        rho, h = t * sin, t * cos
    else:  # torus: the tube circle of the meridian plane
        across, tube = rho - p["major_radius"], np.hypot(rho - p["major_radius"], h)
        scale = p["minor_radius"] / np.maximum(tube, 1e-300)
        rho, h = p["major_radius"] + across * scale, h * scale
    return origin + np.outer(h, axis) + rho[:, None] * unit


def _refined(vertices, corners, labels, primitives: dict, size: float):
    """The tessellation with edges under ``size``, new vertices put on their exact face."""
    import trimesh

    vertices, corners, origin = trimesh.remesh.subdivide_to_size(
        vertices, corners, size, return_index=True
    )
    vertices = np.asarray(vertices)
    diagonal = float(np.linalg.norm(np.ptp(vertices, axis=0))) or 1.0
    vertices, corners, labels = weld(
        vertices, np.asarray(corners), labels[origin], 1e-9 * size / diagonal
    )
    index = RegionIndex(corners, labels, len(vertices))
    for label, (kind, params) in primitives.items():
        ids = index.vertices(label)
        inside = ids[index.depth[ids] > 0]  # border vertices stay on the face intersections
        vertices[inside] = project(kind, params, vertices[inside])
    return vertices, corners, labels


def read_step(path, max_edge: float | None = None) -> Sheet:
    """The nominal :class:`Sheet` of a STEP file (module docstring); ``max_edge``: the longest
    edge of its surface (default MAX_EDGE_SHARE of the bounding-box diagonal)."""
    from ..mesh import Mesh

    shape = read_shape(path)
    vertices, corners, labels, faces = tessellate(shape)
    primitives = {}
    for label, face in enumerate(faces):
        found = analytic_primitive(face)
        if found is not None:
            primitives[label] = found
    size = max_edge or MAX_EDGE_SHARE * _bounding_diagonal(shape)
    vertices, corners, labels = _refined(vertices, corners, labels, primitives, size)
    mesh = Mesh(vertices, corners)
    index = RegionIndex(mesh.faces, labels, mesh.vertex_count)
    regions = {
        label: exact_region(mesh, index, label, kind, params)
        for label, (kind, params) in primitives.items()
        if len(index.faces_of(label))
    }
    neighbours = face_adjacency_neighbours(mesh, labels)
    features = [f for label in sorted(regions) for f in region_features(regions[label])]
    for a, b, kinds in related_pairs(regions, neighbours):
        features += [pair_feature(kind, a, b) for kind in kinds]
    return Sheet(mesh, labels, regions, neighbours, features, 0.0, {}, index=index)


def is_step(path) -> bool:
    from pathlib import Path

    return Path(path).suffix.lower() in STEP_SUFFIXES
