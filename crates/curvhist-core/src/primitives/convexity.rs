//! Step 5 of the primitive detection, continued: the sign of a curved primitive's curvature
//! (paper conventions: convex positive), a boss or ball against a bore or socket, by a vote of
//! the region's vertex normals against the fitted shape's centre of curvature.

use crate::fitting::Shape;
use crate::vec3::{add, dot, is_finite, normalized, scale, sub, Vec3};

/// Convex (boss, ball) when the surface curves away from the outward normals: most vertex
/// normals point away from the centre of curvature. `None` for a plane.
pub fn convexity(
    shape: &Shape,
    points: &[Vec3],
    vertices: &[u32],
    normals: &[Vec3],
) -> Option<bool> {
    let outward = |p: Vec3, n: Vec3, towards_centre: Vec3| {
        dot(n, scale(towards_centre, -1.0)) > 0.0 && is_finite(p)
    };
    let mut votes = 0i64;
    for (p, &v) in points.iter().zip(vertices) {
        let n = normals[v as usize];
        if !is_finite(n) {
            continue;
        }
        let centre_direction = towards_centre(shape, *p)?;
        votes += if outward(*p, n, centre_direction) { 1 } else { -1 };
    }
    Some(votes > 0)
}

/// From `p` towards the nearest centre of curvature of `shape` (the axis of a cylinder or
/// cone, the tube circle of a torus); `None` for a plane.
fn towards_centre(shape: &Shape, p: Vec3) -> Option<Vec3> {
    Some(match *shape {
        Shape::Plane { .. } => return None,
        Shape::Sphere { center, .. } => sub(center, p),
        Shape::Cylinder { axis, point, .. } => {
            let w = sub(point, p);
            sub(w, scale(axis, dot(w, axis)))
        }
        Shape::Cone { apex, axis, .. } => {
            let w = sub(apex, p);
            sub(w, scale(axis, dot(w, axis)))
        }
        Shape::Torus { center, axis, major_radius, .. } => {
            let w = sub(p, center);
            let radial = sub(w, scale(axis, dot(w, axis)));
            let tube = add(center, scale(normalized(radial).unwrap_or([0.0; 3]), major_radius));
            sub(tube, p)
        }
    })
}
