"""The parts of the generated development set, each a B-rep solid built with gmsh's
OpenCASCADE kernel. Every builder returns a :class:`Design`; dimensions are in mm and
chosen so the part meshes to ~20K-60K triangles at its edge length ``h``, with the narrow
features a stated number of edge lengths wide.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import gmsh

occ = gmsh.model.occ


@dataclass
class Design:
    volumes: list[tuple[int, int]]
    h: float
    description: str
    #: Faces the kernel reports as free-form (B-spline) that the design means to have.
    allowed_other: int = 0
    #: Planar faces meshed with boundary nodes only (STL-like slivers).
    sliver_planes: bool = False
    covers: list[str] = field(default_factory=list)


def curves_in_box(box, dim: int = 1) -> list[int]:
    """Tags of entities of ``dim`` lying inside the axis-aligned ``box`` (x0,y0,z0,x1,y1,z1)."""
    return [t for _, t in gmsh.model.getEntitiesInBoundingBox(*box, dim=dim)]


def _box_edges(volume: int, predicate) -> list[int]:
    """Curves of ``volume`` whose bounding box satisfies ``predicate(x0,y0,z0,x1,y1,z1)``."""
    curves = {
        abs(t)
        for _, t in gmsh.model.getBoundary([(3, volume)], combined=False, recursive=True)
        if _ == 1
    }
    return sorted(c for c in curves if predicate(*gmsh.model.getBoundingBox(1, c)))


def _all_curves(volume: int) -> set[int]:
    surfaces = gmsh.model.getBoundary([(3, volume)], combined=False, oriented=False)
    return {abs(t) for _, t in gmsh.model.getBoundary(surfaces, combined=False, oriented=False)}


def _edges_where(volume: int, predicate) -> list[int]:
    occ.synchronize()
    return sorted(c for c in _all_curves(volume) if predicate(*gmsh.model.getBoundingBox(1, c)))


def _circles_at(volume: int, z: float, radius: float) -> list[int]:
    """Circles of ``volume`` in the plane ``z`` (axis z) with the given radius."""

    def wanted(x0, y0, z0, x1, y1, z1):
        return abs(z0 - z) < 1e-6 and abs(z1 - z) < 1e-6 and abs((x1 - x0) - 2 * radius) < 1e-3

    return [c for c in _edges_where(volume, wanted) if gmsh.model.getType(1, c) == "Circle"]


def _cut(a, b) -> int:
    out, _ = occ.cut([(3, a)], [(3, t) for t in (b if isinstance(b, list) else [b])])
    return out[0][1]


def _fuse(a, b) -> int:
    out, _ = occ.fuse([(3, a)], [(3, t) for t in (b if isinstance(b, list) else [b])])
    return out[0][1]


def _countersunk_hole(x, y, z_top, z_bottom, radius, sink_radius, half_angle_deg=45.0) -> int:
    """Cutter of a through hole with a conical countersink at ``z_top``."""
    depth = (sink_radius - radius) / math.tan(math.radians(half_angle_deg))
    hole = occ.addCylinder(x, y, z_bottom - 1, 0, 0, z_top - z_bottom + 2, radius)
    sink = occ.addCone(x, y, z_top - depth, 0, 0, depth + 1e-9, radius, sink_radius)
    over = occ.addCylinder(x, y, z_top, 0, 0, 1.0, sink_radius)
    return _fuse(_fuse(hole, sink), over)


def chamfer_plate() -> Design:
    """Plate with narrow 45 deg chamfers, 3 edge lengths wide on the top edges and 2 on the
    bottom ones, three countersinks 2, 3 and 5 edge lengths wide, and a through hole with a
    narrow chamfer at both ends."""
    h = 0.8
    plate = occ.addBox(0, 0, 0, 80, 50, 10)
    occ.synchronize()
    top_edges = _edges_where(plate, lambda x0, y0, z0, x1, y1, z1: z0 > 9.9 and z1 > 9.9)
    top_face = [t for _, t in gmsh.model.getEntitiesInBoundingBox(-1, -1, 9.9, 81, 51, 10.1, 2)]
    out = occ.chamfer([plate], top_edges, top_face * len(top_edges), [2.0 * h / math.sqrt(2) * 1.5])
    plate = out[0][1]
    bottom_edges = _edges_where(plate, lambda x0, y0, z0, x1, y1, z1: z1 < 0.1)
    bottom_face = [t for _, t in gmsh.model.getEntitiesInBoundingBox(-1, -1, -0.1, 81, 51, 0.1, 2)]
    out = occ.chamfer(
        [plate], bottom_edges, bottom_face * len(bottom_edges), [2.0 * h / math.sqrt(2)]
    )
    plate = out[0][1]
    cutters = []
    for i, width_faces in enumerate((2, 3, 5)):
        radius = 3.5
        sink = radius + width_faces * h / math.sqrt(2)
        cutters.append(_countersunk_hole(14 + 17 * i, 14, 10, 0, radius, sink))
    # Through hole with a narrow chamfer (cone) at each end.
    x, y, r, c = 60, 36, 5.0, 1.6 * h
    cutters.append(occ.addCylinder(x, y, -1, 0, 0, 12, r))
    cutters.append(occ.addCone(x, y, 10 - c, 0, 0, c + 1, r, r + c + 1))
    cutters.append(occ.addCone(x, y, c, 0, 0, -(c + 1), r, r + c + 1))
    plate = _cut(plate, cutters)
    occ.synchronize()
    return Design(
        [(3, plate)],
        h,
        chamfer_plate.__doc__,
        covers=["narrow chamfers", "countersinks 2-5 faces wide", "cones", "planes"],
    )


def fillet_block() -> Design:
    """Block with large vertical fillets (r = 10 h), small top fillets (r = 2 h, about 3
    faces wide) rolling round them as tori, medium bottom fillets, and a filleted pocket."""
    h = 0.75
    block = occ.addBox(0, 0, 0, 60, 40, 25)
    occ.synchronize()
    vertical = _edges_where(block, lambda x0, y0, z0, x1, y1, z1: z1 - z0 > 24)
    block = occ.fillet([block], vertical, [10 * h])[0][1]
    top = _edges_where(block, lambda x0, y0, z0, x1, y1, z1: z0 > 24.9)
    block = occ.fillet([block], top, [2 * h])[0][1]
    bottom = _edges_where(block, lambda x0, y0, z0, x1, y1, z1: z1 < 0.1)
    block = occ.fillet([block], bottom, [5 * h])[0][1]
    pocket = occ.addBox(15, 10, 15, 30, 20, 11)
    occ.synchronize()
    pocket_vertical = _edges_where(pocket, lambda x0, y0, z0, x1, y1, z1: z1 - z0 > 10.9)
    pocket = occ.fillet([pocket], pocket_vertical, [4 * h])[0][1]
    block = _cut(block, pocket)
    occ.synchronize()
    return Design(
        [(3, block)],
        h,
        fillet_block.__doc__,
        covers=["small fillets (2h)", "large fillets (10h)", "tori at fillet corners", "planes"],
    )


def tangent_blend() -> Design:
    """Stadium plate (planes tangent to half-cylinders) with a stadium pocket, and a bent rod
    on top: vertical cylinder, quarter torus elbow, horizontal cylinder, ball end (all
    tangent), the rod's foot blended into the plate by a concave torus fillet."""
    h = 0.6
    length, half_width, thickness = 50.0, 15.0, 8.0
    plate = occ.addBox(0, -half_width, 0, length, 2 * half_width, thickness)
    ends = [occ.addCylinder(x, 0, 0, 0, 0, thickness, half_width) for x in (0, length)]
    plate = _fuse(plate, ends)
    slot = occ.addBox(18, -4, 4, 14, 8, 5)
    slot_ends = [occ.addCylinder(x, 0, 4, 0, 0, 5, 4) for x in (18, 32)]
    plate = _cut(plate, _fuse(slot, slot_ends))
    # Bent rod: tube radius r, elbow radius R, foot at (x0, 0, thickness).
    r, big_r, x0, rise, run = 3.0, 7.0, 50.0, 6.0, 12.0
    foot = occ.addCylinder(x0, 0, thickness - 1, 0, 0, rise + 1, r)
    elbow = occ.addTorus(0, 0, 0, big_r, r, angle=math.pi / 2)
    occ.rotate([(3, elbow)], 0, 0, 0, 1, 0, 0, math.pi / 2)
    occ.translate([(3, elbow)], x0 - big_r, 0, thickness + rise)
    arm = occ.addCylinder(x0 - big_r, 0, thickness + rise + big_r, -run, 0, 0, r)
    ball = occ.addSphere(x0 - big_r - run, 0, thickness + rise + big_r, r)
    rod = _fuse(foot, [elbow, arm, ball])
    part = _fuse(plate, rod)
    occ.synchronize()
    foot_edge = _edges_where(
        part,
        lambda x0_, y0, z0, x1, y1, z1: (
            abs(z0 - thickness) < 1e-6
            and abs(z1 - thickness) < 1e-6
            and x0_ > x0 - r - 0.1
            and x1 < x0 + r + 0.1
        ),
    )
    part = occ.fillet([part], foot_edge, [2.0])[0][1]
    occ.synchronize()
    return Design(
        [(3, part)],
        h,
        tangent_blend.__doc__,
        covers=[
            "tangent plane-cylinder blends",
            "tangent cylinder-torus blends",
            "tangent cylinder-sphere",
            "concave torus fillet",
        ],
    )


def turned_part() -> Design:
    """Lathe part along z: cylinder, cone taper, thin cylinder, ball end (sphere), a torus
    groove, a convex torus fillet at the base, and a conical centre drill."""
    h = 0.5
    base = occ.addCylinder(0, 0, 0, 0, 0, 22, 15)
    taper = occ.addCone(0, 0, 22, 0, 0, 14, 15, 8)
    neck = occ.addCylinder(0, 0, 36, 0, 0, 20, 8)
    ball = occ.addSphere(0, 0, 62, 10)
    part = _fuse(base, [taper, neck, ball])
    occ.synchronize()
    base_edge = _edges_where(part, lambda x0, y0, z0, x1, y1, z1: z1 < 0.1)
    part = occ.fillet([part], base_edge, [3.0])[0][1]
    groove = occ.addTorus(0, 0, 11, 15, 2.5)
    drill = occ.addCone(0, 0, -1e-9, 0, 0, 6, 5, 0.0)
    part = _cut(part, [groove, drill])
    occ.synchronize()
    return Design(
        [(3, part)],
        h,
        turned_part.__doc__,
        covers=["cones", "sphere", "tori (groove, fillet)", "cylinder-cone creases"],
    )


def curved_boss() -> Design:
    """Drum (cylinder along x) with bosses and pockets on its curved face: a radial
    cylindrical boss, a flat-bottomed radial blind hole, a spherical dimple, a flat notch,
    and 45 deg chamfers (cones) on both end rims."""
    h = 0.85
    drum = occ.addCylinder(0, 0, 0, 60, 0, 0, 25)
    occ.synchronize()
    rims = _edges_where(drum, lambda x0, y0, z0, x1, y1, z1: True)
    ends = [t for _, t in gmsh.model.getEntitiesInBoundingBox(-0.1, -26, -26, 0.1, 26, 26, 2)]
    ends += [t for _, t in gmsh.model.getEntitiesInBoundingBox(59.9, -26, -26, 60.1, 26, 26, 2)]
    rim_faces = []
    for rim in rims:
        x = gmsh.model.getBoundingBox(1, rim)[0]
        rim_faces.append(ends[0] if x < 30 else ends[1])
    drum = occ.chamfer([drum], rims, rim_faces, [1.5])[0][1]
    boss = occ.addCylinder(20, 0, 0, 0, 0, 32, 6)
    drum = _fuse(drum, boss)
    hole = occ.addCylinder(40, -30, 0, 0, 13, 0, 5)
    dimple = occ.addSphere(40, 0, -29, 8)
    notch = occ.addBox(5, 19, -4, 10, 10, 8)
    drum = _cut(drum, [hole, dimple, notch])
    occ.synchronize()
    return Design(
        [(3, drum)],
        h,
        curved_boss.__doc__,
        covers=[
            "boss on a curved face",
            "pockets on a curved face (hole, dimple, notch)",
            "cylinder-cylinder intersection",
            "chamfer cones",
        ],
    )


def sliver_prism() -> Design:
    """STL-like tessellation: a block with a vertical through hole, a horizontal through
    hole and a cylindrical boss; curved faces meshed at edge length h, every plane only
    from its boundary nodes (fans of long thin triangles, as CAD exporters write)."""
    h = 0.45
    block = occ.addBox(0, 0, 0, 70, 40, 20)
    vertical = occ.addCylinder(20, 20, -1, 0, 0, 22, 8)
    horizontal = occ.addCylinder(-1, 28, 10, 72, 0, 0, 5)
    block = _cut(block, [vertical, horizontal])
    boss = occ.addCylinder(50, 15, 20, 0, 0, 8, 6)
    block = _fuse(block, boss)
    occ.synchronize()
    return Design(
        [(3, block)],
        h,
        sliver_prism.__doc__,
        sliver_planes=True,
        covers=["long sliver triangles on planes (STL-like)", "planes with holes", "cylinders"],
    )


def _section(x: float, width: float, height) -> int:
    """Closed planar wire at abscissa ``x``: bottom line, two verticals, a spline top."""
    ys = [width * i / 8 for i in range(9)]
    top = [occ.addPoint(x, y, height(x, y)) for y in ys]
    low = [occ.addPoint(x, 0, 0), occ.addPoint(x, width, 0)]
    curves = [
        occ.addLine(low[0], low[1]),
        occ.addLine(low[1], top[-1]),
        occ.addSpline(top[::-1]),
        occ.addLine(top[0], low[0]),
    ]
    return occ.addWire(curves)


def freeform_patch() -> Design:
    """Block lofted through four sections whose top is a smooth wavy B-spline face (free
    form, typed "other"), planar sides (kernel B-splines, identified by exact refit),
    with a vertical cylindrical hole through the free-form face."""
    h = 0.7
    length, width = 60.0, 40.0

    def height(x, y):
        return 14 + 3 * math.sin(x / 12) + 2.5 * math.cos(y / 9) + 0.02 * x * y / 10

    wires = [_section(length * i / 3, width, height) for i in range(4)]
    out = occ.addThruSections(wires, makeSolid=True, makeRuled=False)
    block = [t for d, t in out if d == 3][0]
    hole = occ.addCylinder(38, 22, -1, 0, 0, 30, 5)
    block = _cut(block, hole)
    occ.synchronize()
    return Design(
        [(3, block)],
        h,
        freeform_patch.__doc__,
        allowed_other=1,
        covers=[
            "free-form B-spline face ('other')",
            "hole through a free-form face",
            "planes from exact refit",
        ],
    )


def pulley() -> Design:
    """V-belt pulley: disc with a V-groove (two cones), hub with a concave torus fillet,
    bore with chamfers (cones), rounded rims (convex tori), four lightening holes."""
    h = 1.0
    disc = occ.addCylinder(0, 0, 0, 0, 0, 16, 40)
    ring = occ.addCylinder(0, 0, 4, 0, 0, 8, 45)
    flanks = _fuse(occ.addCone(0, 0, 4, 0, 0, 4, 40, 33), occ.addCone(0, 0, 8, 0, 0, 4, 33, 40))
    disc = _cut(disc, _cut(ring, flanks))
    occ.synchronize()
    rims = _circles_at(disc, 0.0, 40.0) + _circles_at(disc, 16.0, 40.0)
    disc = occ.fillet([disc], rims, [1.5])[0][1]
    hub = occ.addCylinder(0, 0, 16, 0, 0, 12, 14)
    disc = _fuse(disc, hub)
    occ.synchronize()
    foot = _circles_at(disc, 16.0, 14.0)
    disc = occ.fillet([disc], foot, [3.0])[0][1]
    bore = occ.addCylinder(0, 0, -1, 0, 0, 30, 6)
    chamfers = [
        occ.addCone(0, 0, -1, 0, 0, 2.2, 8.2, 6.0),
        occ.addCone(0, 0, 29, 0, 0, -2.2, 8.2, 6.0),
    ]
    holes = [
        occ.addCylinder(24 * math.cos(a), 24 * math.sin(a), -1, 0, 0, 18, 5)
        for a in (math.pi / 4 + k * math.pi / 2 for k in range(4))
    ]
    disc = _cut(disc, [bore, *chamfers, *holes])
    occ.synchronize()
    return Design(
        [(3, disc)],
        h,
        pulley.__doc__,
        covers=[
            "cones (V-groove, bore chamfers)",
            "convex and concave tori",
            "cylinders",
            "planes",
        ],
    )


def ball_socket() -> Design:
    """Plate with a ball on a neck: the cylindrical neck blended into the plate by a concave
    torus fillet, a blind hole and a flat spot on the ball, a spherical socket pocket and a
    spherical dome boss on the plate."""
    h = 0.8
    plate = occ.addBox(-30, -30, 0, 60, 60, 10)
    neck = occ.addCylinder(0, 0, 5, 0, 0, 25, 7)
    ball = occ.addSphere(0, 0, 40, 14)
    part = _fuse(plate, [neck, ball])
    occ.synchronize()
    neck_foot = _circles_at(part, 10.0, 7.0)
    # (A fillet between the ball and the neck would be a kernel B-spline approximation, not
    # an exact torus, so that junction stays a crease.)
    part = occ.fillet([part], neck_foot, [3.0])[0][1]
    flat = occ.addBox(-20, -20, 51, 40, 40, 10)
    blind = occ.addCylinder(8, 0, 40, 10, 0, 0, 3)
    socket = occ.addSphere(-16, -16, 15, 7)
    part = _cut(part, [flat, blind, socket])
    dome = occ.addSphere(16, 16, 9, 8)
    part = _fuse(part, dome)
    occ.synchronize()
    return Design(
        [(3, part)],
        h,
        ball_socket.__doc__,
        covers=[
            "spheres (ball, socket, dome)",
            "torus fillet cylinder-plane",
            "pocket and flat on a sphere",
        ],
    )


DESIGNS: dict[str, Callable[[], Design]] = {
    "chamfer_plate": chamfer_plate,
    "fillet_block": fillet_block,
    "tangent_blend": tangent_blend,
    "turned_part": turned_part,
    "curved_boss": curved_boss,
    "sliver_prism": sliver_prism,
    "freeform_patch": freeform_patch,
    "pulley": pulley,
    "ball_socket": ball_socket,
}
