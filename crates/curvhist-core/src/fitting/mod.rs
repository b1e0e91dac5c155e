//! Robust least-squares fitting of planes, spheres, cylinders, cones and tori to points.
//!
//! Each fit starts from a closed-form estimate (PCA, algebraic sphere and circle fits, normal
//! lines and curvature for axes and radii) and is refined by Levenberg-Marquardt on the
//! geometric (orthogonal) distances, inside an iteratively reweighted loop with Huber weights
//! (threshold 1.345 robust standard deviations of the residuals), so that a few outliers or
//! points of a neighbouring surface do not pull the fit. The Jacobian is taken by forward
//! differences in a local parameterisation of each shape (axis directions are updated on their
//! tangent plane, so a unit axis stays unit and no angle singularity appears).
//!
//! Parameter conventions are those of the synthetic benchmark (`data/synthetic/README.md`):
//! plane `normal` (outward), `offset` (normal . x = offset), `point`; cylinder `axis`, `point`
//! (on the axis), `radius`; cone `apex`, `axis` (from the apex into the cone), `half_angle` in
//! radians; sphere `center`, `radius`; torus `center`, `axis`, `major_radius`, `minor_radius`.
//! Lengths are in mesh units.
//!
//! This file holds the types and the distances; `initial.rs` the closed-form starts, `refine.rs`
//! the robust Levenberg-Marquardt.

use crate::vec3::{add, dot, is_finite, norm, normalized, scale, sub, tangent_basis, Vec3};

mod initial;
mod refine;

pub use initial::{
    cylinder_with_axis, init_cone, init_cylinder, init_plane, init_sphere, init_torus, scan_torus,
};
pub use refine::{fit_best, refine, Fit, FitOptions};

/// The primitive types of the paper (Section 4.2) and "other" (free-form or not fitted).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum PrimitiveType {
    Plane,
    Sphere,
    Cylinder,
    Cone,
    Torus,
    Other,
}

impl PrimitiveType {
    /// The five fitted types, simplest (fewest parameters) first.
    pub const FITTED: [PrimitiveType; 5] = [
        PrimitiveType::Plane,
        PrimitiveType::Sphere,
        PrimitiveType::Cylinder,
        PrimitiveType::Cone,
        PrimitiveType::Torus,
    ];

    /// Lower-case name as in the synthetic README.
    pub fn name(self) -> &'static str {
        match self {
            PrimitiveType::Plane => "plane",
            PrimitiveType::Sphere => "sphere",
            PrimitiveType::Cylinder => "cylinder",
            PrimitiveType::Cone => "cone",
            PrimitiveType::Torus => "torus",
            PrimitiveType::Other => "other",
        }
    }

    /// Degrees of freedom of the surface (plane 3, sphere 4, cylinder 5, cone 6, torus 7).
    pub fn parameter_count(self) -> usize {
        match self {
            PrimitiveType::Plane => 3,
            PrimitiveType::Sphere => 4,
            PrimitiveType::Cylinder => 5,
            PrimitiveType::Cone => 6,
            PrimitiveType::Torus => 7,
            PrimitiveType::Other => 0,
        }
    }
}

/// A fitted surface. Vectors named `axis` and `normal` are unit length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    Plane { normal: Vec3, offset: f64 },
    Sphere { center: Vec3, radius: f64 },
    Cylinder { axis: Vec3, point: Vec3, radius: f64 },
    Cone { apex: Vec3, axis: Vec3, half_angle: f64 },
    Torus { center: Vec3, axis: Vec3, major_radius: f64, minor_radius: f64 },
}

impl Shape {
    pub fn kind(&self) -> PrimitiveType {
        match self {
            Shape::Plane { .. } => PrimitiveType::Plane,
            Shape::Sphere { .. } => PrimitiveType::Sphere,
            Shape::Cylinder { .. } => PrimitiveType::Cylinder,
            Shape::Cone { .. } => PrimitiveType::Cone,
            Shape::Torus { .. } => PrimitiveType::Torus,
        }
    }

    /// Signed distance of `p` to the surface (positive outside the sphere, cylinder, cone or
    /// tube, on the normal's side for a plane). Exact for all but the cone, where it is exact
    /// on the nappe that holds the apex-to-point direction (the one fitted).
    #[inline]
    pub fn distance(&self, p: Vec3) -> f64 {
        self.prepared().distance(p)
    }

    /// The shape with its trigonometry precomputed, for evaluating many distances.
    #[inline]
    pub fn prepared(&self) -> Prepared {
        match *self {
            Shape::Plane { normal, offset } => Prepared::Plane(PlaneDistance { normal, offset }),
            Shape::Sphere { center, radius } => Prepared::Sphere(SphereDistance { center, radius }),
            Shape::Cylinder { axis, point, radius } => {
                Prepared::Cylinder(CylinderDistance { axis, point, radius })
            }
            Shape::Cone { apex, axis, half_angle } => Prepared::Cone(ConeDistance {
                apex,
                axis,
                cos: half_angle.cos(),
                sin: half_angle.sin(),
            }),
            Shape::Torus { center, axis, major_radius, minor_radius } => {
                Prepared::Torus(TorusDistance { center, axis, major_radius, minor_radius })
            }
        }
    }

    fn local_dimension(&self) -> usize {
        self.kind().parameter_count()
    }

    /// The shape moved by `delta` in its local parameterisation.
    fn perturbed(&self, delta: &[f64]) -> Shape {
        match *self {
            Shape::Plane { normal, offset } => {
                let (e1, e2) = tangent_basis(normal);
                let n = turn(normal, e1, e2, delta[0], delta[1]);
                Shape::Plane { normal: n, offset: offset + delta[2] }
            }
            Shape::Sphere { center, radius } => Shape::Sphere {
                center: add(center, [delta[0], delta[1], delta[2]]),
                radius: radius + delta[3],
            },
            Shape::Cylinder { axis, point, radius } => {
                let (e1, e2) = tangent_basis(axis);
                Shape::Cylinder {
                    axis: turn(axis, e1, e2, delta[0], delta[1]),
                    point: add(point, add(scale(e1, delta[2]), scale(e2, delta[3]))),
                    radius: radius + delta[4],
                }
            }
            Shape::Cone { apex, axis, half_angle } => {
                let (e1, e2) = tangent_basis(axis);
                Shape::Cone {
                    apex: add(apex, [delta[0], delta[1], delta[2]]),
                    axis: turn(axis, e1, e2, delta[3], delta[4]),
                    half_angle: half_angle + delta[5],
                }
            }
            Shape::Torus { center, axis, major_radius, minor_radius } => {
                let (e1, e2) = tangent_basis(axis);
                Shape::Torus {
                    center: add(center, [delta[0], delta[1], delta[2]]),
                    axis: turn(axis, e1, e2, delta[3], delta[4]),
                    major_radius: major_radius + delta[5],
                    minor_radius: minor_radius + delta[6],
                }
            }
        }
    }

    /// Finite-difference steps of the local parameters for a part of size `size`.
    fn steps(&self, size: f64) -> Vec<f64> {
        let length = 1e-7 * size;
        let angle = 1e-7;
        match self {
            Shape::Plane { .. } => vec![angle, angle, length],
            Shape::Sphere { .. } => vec![length; 4],
            Shape::Cylinder { .. } => vec![angle, angle, length, length, length],
            Shape::Cone { .. } => vec![length, length, length, angle, angle, angle],
            Shape::Torus { .. } => vec![length, length, length, angle, angle, length, length],
        }
    }

    /// True when every parameter is finite and radii/angles are in range.
    pub fn is_valid(&self) -> bool {
        let finite = is_finite;
        match *self {
            Shape::Plane { normal, offset } => finite(normal) && offset.is_finite(),
            Shape::Sphere { center, radius } => {
                finite(center) && radius.is_finite() && radius > 0.0
            }
            Shape::Cylinder { axis, point, radius } => {
                finite(axis) && finite(point) && radius.is_finite() && radius > 0.0
            }
            Shape::Cone { apex, axis, half_angle } => {
                finite(apex)
                    && finite(axis)
                    && half_angle > 0.0
                    && half_angle < std::f64::consts::FRAC_PI_2
            }
            Shape::Torus { center, axis, major_radius, minor_radius } => {
                finite(center)
                    && finite(axis)
                    && major_radius.is_finite()
                    && minor_radius.is_finite()
                    && minor_radius > 0.0
                    && major_radius > 0.0
            }
        }
    }

    /// Puts the parameters in the conventions of the README: outward plane normal (the side of
    /// `mean_normal`), cylinder axis point nearest `centroid`, cone axis from the apex towards
    /// `centroid` with a positive half-angle, positive radii.
    pub fn canonical(&self, centroid: Vec3, mean_normal: Vec3) -> Shape {
        match *self {
            Shape::Plane { normal, offset } => {
                if dot(normal, mean_normal) < 0.0 {
                    Shape::Plane { normal: scale(normal, -1.0), offset: -offset }
                } else {
                    *self
                }
            }
            Shape::Sphere { center, radius } => Shape::Sphere { center, radius: radius.abs() },
            Shape::Cylinder { axis, point, radius } => {
                let t = dot(sub(centroid, point), axis);
                Shape::Cylinder { axis, point: add(point, scale(axis, t)), radius: radius.abs() }
            }
            Shape::Cone { apex, axis, half_angle } => {
                let (mut axis, mut half_angle) = (axis, half_angle);
                if dot(sub(centroid, apex), axis) < 0.0 {
                    axis = scale(axis, -1.0);
                    half_angle = -half_angle;
                }
                Shape::Cone { apex, axis, half_angle: half_angle.abs() }
            }
            Shape::Torus { center, axis, major_radius, minor_radius } => Shape::Torus {
                center,
                axis,
                major_radius: major_radius.abs(),
                minor_radius: minor_radius.abs(),
            },
        }
    }
}

/// A [`Shape`] ready for fast distance evaluation: one [`SurfaceDistance`] per type.
#[derive(Debug, Clone, Copy)]
pub enum Prepared {
    Plane(PlaneDistance),
    Sphere(SphereDistance),
    Cylinder(CylinderDistance),
    Cone(ConeDistance),
    Torus(TorusDistance),
}

impl Prepared {
    #[inline]
    pub fn distance(&self, p: Vec3) -> f64 {
        match self {
            Prepared::Plane(s) => s.distance(p),
            Prepared::Sphere(s) => s.distance(p),
            Prepared::Cylinder(s) => s.distance(p),
            Prepared::Cone(s) => s.distance(p),
            Prepared::Torus(s) => s.distance(p),
        }
    }

    /// Central differences of the distance at `p`: component k is
    /// `distance(p + step e_k) - distance(p - step e_k)`, twice `step` times the gradient.
    /// The type is matched once for the six evaluations.
    pub fn distance_differences(&self, p: Vec3, step: f64) -> Vec3 {
        match self {
            Prepared::Plane(s) => central_differences(s, p, step),
            Prepared::Sphere(s) => central_differences(s, p, step),
            Prepared::Cylinder(s) => central_differences(s, p, step),
            Prepared::Cone(s) => central_differences(s, p, step),
            Prepared::Torus(s) => central_differences(s, p, step),
        }
    }
}

/// [`Prepared::distance_differences`] of one type.
#[inline(always)]
fn central_differences<D: SurfaceDistance>(shape: &D, p: Vec3, step: f64) -> Vec3 {
    let mut g = [0.0; 3];
    for (k, gk) in g.iter_mut().enumerate() {
        let (mut a, mut b) = (p, p);
        a[k] += step;
        b[k] -= step;
        *gk = shape.distance(a) - shape.distance(b);
    }
    g
}

/// The signed distance of one primitive type, prepared from a [`Shape`] of that type. Loops
/// over many points are written generically over it ([`with_distance_type`]), so that the
/// distance is inlined and the type is not matched again for every point.
pub trait SurfaceDistance: Copy {
    /// Local parameters of the type ([`PrimitiveType::parameter_count`]).
    const PARAMETERS: usize;
    /// The prepared distance of `shape`, `None` when it is of another type.
    fn of(shape: &Shape) -> Option<Self>;
    fn distance(&self, p: Vec3) -> f64;
}

/// Runs `$body` with `$D` the [`SurfaceDistance`] type of `$shape`'s kind.
macro_rules! with_distance_type {
    ($shape:expr, $D:ident => $body:expr) => {
        match $shape {
            $crate::fitting::Shape::Plane { .. } => {
                type $D = $crate::fitting::PlaneDistance;
                $body
            }
            $crate::fitting::Shape::Sphere { .. } => {
                type $D = $crate::fitting::SphereDistance;
                $body
            }
            $crate::fitting::Shape::Cylinder { .. } => {
                type $D = $crate::fitting::CylinderDistance;
                $body
            }
            $crate::fitting::Shape::Cone { .. } => {
                type $D = $crate::fitting::ConeDistance;
                $body
            }
            $crate::fitting::Shape::Torus { .. } => {
                type $D = $crate::fitting::TorusDistance;
                $body
            }
        }
    };
}
pub(crate) use with_distance_type;

#[derive(Debug, Clone, Copy)]
pub struct PlaneDistance {
    normal: Vec3,
    offset: f64,
}

#[derive(Debug, Clone, Copy)]
pub struct SphereDistance {
    center: Vec3,
    radius: f64,
}

#[derive(Debug, Clone, Copy)]
pub struct CylinderDistance {
    axis: Vec3,
    point: Vec3,
    radius: f64,
}

/// Exact on the nappe that holds the apex-to-point direction (the one fitted).
#[derive(Debug, Clone, Copy)]
pub struct ConeDistance {
    apex: Vec3,
    axis: Vec3,
    cos: f64,
    sin: f64,
}

#[derive(Debug, Clone, Copy)]
pub struct TorusDistance {
    center: Vec3,
    axis: Vec3,
    major_radius: f64,
    minor_radius: f64,
}

/// Distance of `p` to the axis through `point` along the unit `axis`, and its height along it.
#[inline(always)]
fn radial_and_height(p: Vec3, point: Vec3, axis: Vec3) -> (f64, f64) {
    let w = sub(p, point);
    let h = dot(w, axis);
    ((dot(w, w) - h * h).max(0.0).sqrt(), h)
}

impl SurfaceDistance for PlaneDistance {
    const PARAMETERS: usize = 3;
    fn of(shape: &Shape) -> Option<Self> {
        match shape.prepared() {
            Prepared::Plane(s) => Some(s),
            _ => None,
        }
    }
    #[inline(always)]
    fn distance(&self, p: Vec3) -> f64 {
        dot(self.normal, p) - self.offset
    }
}

impl SurfaceDistance for SphereDistance {
    const PARAMETERS: usize = 4;
    fn of(shape: &Shape) -> Option<Self> {
        match shape.prepared() {
            Prepared::Sphere(s) => Some(s),
            _ => None,
        }
    }
    #[inline(always)]
    fn distance(&self, p: Vec3) -> f64 {
        norm(sub(p, self.center)) - self.radius
    }
}

impl SurfaceDistance for CylinderDistance {
    const PARAMETERS: usize = 5;
    fn of(shape: &Shape) -> Option<Self> {
        match shape.prepared() {
            Prepared::Cylinder(s) => Some(s),
            _ => None,
        }
    }
    #[inline(always)]
    fn distance(&self, p: Vec3) -> f64 {
        radial_and_height(p, self.point, self.axis).0 - self.radius
    }
}

impl SurfaceDistance for ConeDistance {
    const PARAMETERS: usize = 6;
    fn of(shape: &Shape) -> Option<Self> {
        match shape.prepared() {
            Prepared::Cone(s) => Some(s),
            _ => None,
        }
    }
    #[inline(always)]
    fn distance(&self, p: Vec3) -> f64 {
        let (rho, h) = radial_and_height(p, self.apex, self.axis);
        rho * self.cos - h * self.sin
    }
}

impl SurfaceDistance for TorusDistance {
    const PARAMETERS: usize = 7;
    fn of(shape: &Shape) -> Option<Self> {
        match shape.prepared() {
            Prepared::Torus(s) => Some(s),
            _ => None,
        }
    }
    #[inline(always)]
    fn distance(&self, p: Vec3) -> f64 {
        let (rho, h) = radial_and_height(p, self.center, self.axis);
        let radial = rho - self.major_radius;
        (radial * radial + h * h).sqrt() - self.minor_radius
    }
}

fn turn(axis: Vec3, e1: Vec3, e2: Vec3, u: f64, v: f64) -> Vec3 {
    normalized(add(axis, add(scale(e1, u), scale(e2, v)))).unwrap_or(axis)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distance_differences_are_the_six_distances_bit_for_bit() {
        // The boundary step's angles use these differences: the type-matched-once loop must
        // give exactly the values of six separate distance calls.
        let shapes = [
            Shape::Plane { normal: [0.6, 0.0, 0.8], offset: 0.3 },
            Shape::Sphere { center: [0.1, -0.2, 0.3], radius: 1.7 },
            Shape::Cylinder { axis: [0.0, 0.6, 0.8], point: [0.5, 0.0, 0.0], radius: 0.9 },
            Shape::Cone { apex: [0.0, 0.0, -1.0], axis: [0.0, 0.0, 1.0], half_angle: 0.4 },
            Shape::Torus {
                center: [0.2, 0.1, 0.0],
                axis: [0.0, 0.0, 1.0],
                major_radius: 2.0,
                minor_radius: 0.5,
            },
        ];
        for shape in shapes {
            let prepared = shape.prepared();
            for (i, p) in [[0.3, 0.7, -0.2], [1.9, -0.4, 0.35], [0.0, 2.4, 0.1]].iter().enumerate()
            {
                let step = 1e-3 * (i + 1) as f64;
                let mut expected = [0.0; 3];
                for k in 0..3 {
                    let (mut a, mut b) = (*p, *p);
                    a[k] += step;
                    b[k] -= step;
                    expected[k] = prepared.distance(a) - prepared.distance(b);
                }
                let found = prepared.distance_differences(*p, step);
                assert_eq!(found.map(f64::to_bits), expected.map(f64::to_bits), "{shape:?}");
            }
        }
    }
}
