//! A face against a primitive: distance and normal tilt, within the noise or not, energy.

use super::noise::Noise;
use super::region::Region;
use crate::fitting::{Prepared, Shape};
use crate::vec3::{add, dot, normalized, scale, sub};
use crate::Vec3;

/// A primitive ready for evaluating distances and normals.
pub(super) struct Surface {
    pub(super) shape: Shape,
    pub(super) prepared: Prepared,
}

impl Surface {
    pub(super) fn new(shape: &Shape) -> Surface {
        Surface { shape: *shape, prepared: shape.prepared() }
    }

    /// Unit surface normal (up to sign) of the surface point nearest `p`: the gradient of the
    /// distance function, in closed form per type.
    pub(super) fn normal(&self, p: Vec3) -> Option<Vec3> {
        let radial = |origin: Vec3, axis: Vec3| {
            let w = sub(p, origin);
            sub(w, scale(axis, dot(w, axis)))
        };
        match self.shape {
            Shape::Plane { normal, .. } => Some(normal),
            Shape::Sphere { center, .. } => normalized(sub(p, center)),
            Shape::Cylinder { axis, point, .. } => normalized(radial(point, axis)),
            Shape::Cone { apex, axis, half_angle } => {
                let u = normalized(radial(apex, axis))?;
                normalized(sub(scale(u, half_angle.cos()), scale(axis, half_angle.sin())))
            }
            Shape::Torus { center, axis, major_radius, .. } => {
                let u = normalized(radial(center, axis))?;
                normalized(sub(p, add(center, scale(u, major_radius))))
            }
        }
    }
}

/// A face against a primitive: mean signed distance of its corners, and the squared sine of
/// the angle between the face normal and the surface normal at the centroid (0 for degenerate
/// faces; the squared angle for small angles).
#[derive(Clone, Copy)]
pub(super) struct Residual {
    pub(super) distance: f64,
    pub(super) tilt_squared: f64,
}

impl Residual {
    pub(super) fn of(region: &Region, f: usize, surface: &Surface) -> Residual {
        let distance = region.corners[f]
            .iter()
            .map(|&v| surface.prepared.distance(region.points[v as usize]))
            .sum::<f64>()
            / 3.0;
        let tilt_squared = match (region.normal[f], surface.normal(region.centroid[f])) {
            (Some(n), Some(m)) => (1.0 - dot(m, n).powi(2)).max(0.0),
            _ => 0.0,
        };
        Residual { distance, tilt_squared }
    }

    pub(super) fn within(&self, noise: &Noise) -> bool {
        self.distance.abs() <= noise.distance_tolerance
            && self.tilt_squared <= noise.tilt_squared_tolerance
    }

    /// Energy in squared noise units (distance: 1 degree of freedom, tilt: 2).
    pub(super) fn energy(&self, noise: &Noise) -> f64 {
        let e = (self.distance / noise.face_sigma).powi(2) + self.tilt_squared / noise.tilt.powi(2);
        if e.is_finite() {
            e
        } else {
            f64::INFINITY
        }
    }
}
