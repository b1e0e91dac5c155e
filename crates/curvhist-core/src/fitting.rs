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

use crate::linalg::{centroid, principal_axes, scatter, solve_normal, symmetric_eigen};
use crate::robust::median_abs;
use crate::vec3::{add, dot, is_finite, norm, normalized, scale, sub, tangent_basis, Vec3};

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
            Shape::Cone { apex, axis, half_angle } => {
                Prepared::Cone { apex, axis, cos: half_angle.cos(), sin: half_angle.sin() }
            }
            other => Prepared::Other(other),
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

/// A [`Shape`] ready for fast distance evaluation.
#[derive(Debug, Clone, Copy)]
pub enum Prepared {
    Cone { apex: Vec3, axis: Vec3, cos: f64, sin: f64 },
    Other(Shape),
}

impl Prepared {
    #[inline]
    pub fn distance(&self, p: Vec3) -> f64 {
        match *self {
            Prepared::Cone { apex, axis, cos, sin } => {
                let w = sub(p, apex);
                let h = dot(w, axis);
                let rho = (dot(w, w) - h * h).max(0.0).sqrt();
                rho * cos - h * sin
            }
            Prepared::Other(Shape::Plane { normal, offset }) => dot(normal, p) - offset,
            Prepared::Other(Shape::Sphere { center, radius }) => norm(sub(p, center)) - radius,
            Prepared::Other(Shape::Cylinder { axis, point, radius }) => {
                let w = sub(p, point);
                let h = dot(w, axis);
                (dot(w, w) - h * h).max(0.0).sqrt() - radius
            }
            Prepared::Other(Shape::Torus { center, axis, major_radius, minor_radius }) => {
                let w = sub(p, center);
                let h = dot(w, axis);
                let rho = (dot(w, w) - h * h).max(0.0).sqrt();
                let radial = rho - major_radius;
                (radial * radial + h * h).sqrt() - minor_radius
            }
            Prepared::Other(cone @ Shape::Cone { .. }) => cone.prepared().distance(p),
        }
    }
}

fn turn(axis: Vec3, e1: Vec3, e2: Vec3, u: f64, v: f64) -> Vec3 {
    normalized(add(axis, add(scale(e1, u), scale(e2, v)))).unwrap_or(axis)
}

// ---- closed-form circle -----------------------------------------------------------------------

/// Algebraic (Kasa) circle fit of 2D points: centre and radius.
fn circle_2d(points: &[[f64; 2]]) -> Option<([f64; 2], f64)> {
    if points.len() < 3 {
        return None;
    }
    let mean = points.iter().fold([0.0, 0.0], |s, p| [s[0] + p[0], s[1] + p[1]]);
    let mean = [mean[0] / points.len() as f64, mean[1] / points.len() as f64];
    let mut a = nalgebra::DMatrix::<f64>::zeros(3, 3);
    let mut b = nalgebra::DVector::<f64>::zeros(3);
    for p in points {
        let q = [p[0] - mean[0], p[1] - mean[1]];
        let row = [2.0 * q[0], 2.0 * q[1], 1.0];
        let rhs = q[0] * q[0] + q[1] * q[1];
        for i in 0..3 {
            for j in 0..3 {
                a[(i, j)] += row[i] * row[j];
            }
            b[i] += row[i] * rhs;
        }
    }
    let x = solve_normal(&a, &b)?;
    let r2 = x[2] + x[0] * x[0] + x[1] * x[1];
    (r2 > 0.0).then(|| ([x[0] + mean[0], x[1] + mean[1]], r2.sqrt()))
}

// ---- initial estimates -------------------------------------------------------------------------

/// Plane through the centroid, normal = least-variance direction.
pub fn init_plane(points: &[Vec3]) -> Option<Shape> {
    if points.len() < 3 {
        return None;
    }
    let (c, _, vectors) = principal_axes(points);
    let normal = vectors[0];
    Some(Shape::Plane { normal, offset: dot(normal, c) })
}

/// Algebraic sphere fit: 2 c.q + (r^2 - |c|^2) = |q|^2 in centroid coordinates.
pub fn init_sphere(points: &[Vec3]) -> Option<Shape> {
    if points.len() < 4 {
        return None;
    }
    let mean = centroid(points);
    let mut a = nalgebra::DMatrix::<f64>::zeros(4, 4);
    let mut b = nalgebra::DVector::<f64>::zeros(4);
    for p in points {
        let q = sub(*p, mean);
        let row = [2.0 * q[0], 2.0 * q[1], 2.0 * q[2], 1.0];
        let rhs = dot(q, q);
        for i in 0..4 {
            for j in 0..4 {
                a[(i, j)] += row[i] * row[j];
            }
            b[i] += row[i] * rhs;
        }
    }
    let x = solve_normal(&a, &b)?;
    let c = [x[0], x[1], x[2]];
    let r2 = x[3] + dot(c, c);
    (r2 > 0.0).then(|| Shape::Sphere { center: add(c, mean), radius: r2.sqrt() })
}

/// Cylinder of a given axis: circle fit of the points projected on the plane across the axis.
pub fn cylinder_with_axis(points: &[Vec3], axis: Vec3) -> Option<Shape> {
    let axis = normalized(axis)?;
    let (e1, e2) = tangent_basis(axis);
    let flat: Vec<[f64; 2]> = points.iter().map(|&p| [dot(p, e1), dot(p, e2)]).collect();
    let (c, radius) = circle_2d(&flat)?;
    let mean_h = points.iter().map(|&p| dot(p, axis)).sum::<f64>() / points.len() as f64;
    let point = add(add(scale(e1, c[0]), scale(e2, c[1])), scale(axis, mean_h));
    Some(Shape::Cylinder { axis, point, radius })
}

/// Candidate cylinder axes: the direction the normals are perpendicular to (least eigenvector
/// of sum n n^T) and, if given, a hint (e.g. the mean zero-curvature principal direction).
pub fn init_cylinder(points: &[Vec3], normals: &[Vec3], hint: Option<Vec3>) -> Vec<Shape> {
    let mut out = Vec::new();
    if points.len() < 5 {
        return out;
    }
    let (_, vectors) = symmetric_eigen(scatter(normals.iter().copied(), false));
    out.extend(cylinder_with_axis(points, vectors[0]));
    if let Some(h) = hint {
        out.extend(cylinder_with_axis(points, h));
    }
    out
}

/// Cone: axis = direction along which the normals do not vary (least eigenvector of their
/// covariance), apex = the point all tangent planes pass through (least squares of
/// n_i . x = n_i . p_i), half-angle = mean angle of (p - apex) to the axis.
pub fn init_cone(points: &[Vec3], normals: &[Vec3]) -> Option<Shape> {
    if points.len() < 6 {
        return None;
    }
    let (_, vectors) = symmetric_eigen(scatter(normals.iter().copied(), true));
    let mut axis = vectors[0];
    let mut a = nalgebra::DMatrix::<f64>::zeros(3, 3);
    let mut b = nalgebra::DVector::<f64>::zeros(3);
    let mean = centroid(points);
    for (p, n) in points.iter().zip(normals) {
        let q = sub(*p, mean);
        let rhs = dot(*n, q);
        for i in 0..3 {
            for j in 0..3 {
                a[(i, j)] += n[i] * n[j];
            }
            b[i] += n[i] * rhs;
        }
    }
    let x = solve_normal(&a, &b)?;
    let apex = add([x[0], x[1], x[2]], mean);
    if dot(sub(mean, apex), axis) < 0.0 {
        axis = scale(axis, -1.0);
    }
    let mut sum = 0.0;
    let mut count = 0.0;
    for p in points {
        let w = sub(*p, apex);
        let h = dot(w, axis);
        let rho = (dot(w, w) - h * h).max(0.0).sqrt();
        if h.is_finite() && rho.is_finite() && (h > 0.0 || rho > 0.0) {
            sum += rho.atan2(h);
            count += 1.0;
        }
    }
    let half_angle = (sum / count).clamp(1e-3, std::f64::consts::FRAC_PI_2 - 1e-3);
    Some(Shape::Cone { apex, axis, half_angle })
}

/// Torus from the tube centres `p - n / k` (k = signed curvature across the tube, constant
/// 1 / minor radius): a plane fit of the centres gives the axis, a circle fit the centre and
/// the major radius.
pub fn init_torus(points: &[Vec3], normals: &[Vec3], tube_curvature: f64) -> Option<Shape> {
    if points.len() < 7 || !tube_curvature.is_finite() || tube_curvature == 0.0 {
        return None;
    }
    let centres: Vec<Vec3> =
        points.iter().zip(normals).map(|(&p, &n)| sub(p, scale(n, 1.0 / tube_curvature))).collect();
    let (c, _, vectors) = principal_axes(&centres);
    let axis = vectors[0];
    let Shape::Cylinder { point, radius, .. } = cylinder_with_axis(&centres, axis)? else {
        return None;
    };
    let center = add(point, scale(axis, dot(sub(c, point), axis)));
    Some(Shape::Torus {
        center,
        axis,
        major_radius: radius,
        minor_radius: 1.0 / tube_curvature.abs(),
    })
}

// ---- robust Levenberg-Marquardt -----------------------------------------------------------------

/// Options of [`refine`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitOptions {
    /// Reweighting rounds (Huber weights recomputed from the residuals each round). Default 3.
    pub robust_rounds: usize,
    /// Levenberg-Marquardt iterations per round (stops earlier once the weighted cost falls by
    /// less than 1e-7 relative). Default 20.
    pub max_iterations: usize,
    /// Huber threshold in robust standard deviations (1.4826 MAD). Default 1.345.
    pub huber: f64,
    /// Floor of the robust scale, mesh units (keeps noise-free fits from dividing by zero).
    pub scale_floor: f64,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions { robust_rounds: 3, max_iterations: 20, huber: 1.345, scale_floor: 1e-9 }
    }
}

/// The result of a robust fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fit {
    pub shape: Shape,
    /// Robust residual scale: 1.4826 x median |residual| over the fitted points.
    pub robust_scale: f64,
    /// RMS of the residuals over the fitted points.
    pub rms: f64,
}

fn residuals(shape: &Shape, points: &[Vec3], out: &mut Vec<f64>) {
    let shape = shape.prepared();
    out.clear();
    out.extend(points.iter().map(|&p| shape.distance(p)));
}

fn weighted_cost(shape: &Shape, points: &[Vec3], weights: &[f64]) -> f64 {
    let shape = shape.prepared();
    points.iter().zip(weights).map(|(&p, &w)| w * shape.distance(p).powi(2)).sum()
}

/// Robust refinement of `start` on `points` (region size `size` sets the difference steps).
pub fn refine(start: Shape, points: &[Vec3], size: f64, options: &FitOptions) -> Option<Fit> {
    let n = points.len();
    let p = start.local_dimension();
    if n <= p || !start.is_valid() {
        return None;
    }
    let mut shape = start;
    let mut r = Vec::with_capacity(n);
    let mut weights = vec![1.0; n];
    for _round in 0..options.robust_rounds.max(1) {
        residuals(&shape, points, &mut r);
        let sigma = (1.4826 * median_abs(&mut r.clone())).max(options.scale_floor);
        let threshold = options.huber * sigma;
        for (w, &ri) in weights.iter_mut().zip(&r) {
            let a = ri.abs();
            *w = if a <= threshold { 1.0 } else { threshold / a };
        }
        shape = levenberg_marquardt(shape, points, &weights, size, options.max_iterations);
    }
    residuals(&shape, points, &mut r);
    let rms = (r.iter().map(|x| x * x).sum::<f64>() / n as f64).sqrt();
    let robust_scale = 1.4826 * median_abs(&mut r);
    (shape.is_valid() && rms.is_finite()).then_some(Fit { shape, robust_scale, rms })
}

fn levenberg_marquardt(
    start: Shape,
    points: &[Vec3],
    weights: &[f64],
    size: f64,
    max_iterations: usize,
) -> Shape {
    let p = start.local_dimension();
    let mut shape = start;
    let mut cost = weighted_cost(&shape, points, weights);
    let mut lambda = 1e-3;
    let zero = vec![0.0; p];
    for _ in 0..max_iterations {
        let steps = shape.steps(size);
        let base = shape.perturbed(&zero).prepared();
        let moved: Vec<Prepared> = (0..p)
            .map(|j| {
                let mut d = zero.clone();
                d[j] = steps[j];
                shape.perturbed(&d).prepared()
            })
            .collect();
        let mut jtj = nalgebra::DMatrix::<f64>::zeros(p, p);
        let mut jtr = nalgebra::DVector::<f64>::zeros(p);
        let mut row = vec![0.0; p];
        for (&point, &w) in points.iter().zip(weights) {
            let r0 = base.distance(point);
            for j in 0..p {
                row[j] = (moved[j].distance(point) - r0) / steps[j];
            }
            for i in 0..p {
                jtr[i] += w * row[i] * r0;
                for j in i..p {
                    jtj[(i, j)] += w * row[i] * row[j];
                }
            }
        }
        for i in 0..p {
            for j in 0..i {
                jtj[(i, j)] = jtj[(j, i)];
            }
        }
        let mut improved = false;
        // A few damping increases per iteration: at the optimum no step helps, and trying
        // ever larger damping would only repeat the residual evaluation.
        for _trial in 0..6 {
            let mut a = jtj.clone();
            for i in 0..p {
                a[(i, i)] += lambda * jtj[(i, i)].max(1e-12);
            }
            let Some(delta) = solve_normal(&a, &(-&jtr)) else {
                lambda *= 10.0;
                continue;
            };
            let candidate = shape.perturbed(&delta);
            let candidate_cost = weighted_cost(&candidate, points, weights);
            if candidate.is_valid() && candidate_cost < cost {
                let relative = (cost - candidate_cost) / cost.max(f64::MIN_POSITIVE);
                shape = candidate;
                cost = candidate_cost;
                lambda = (lambda / 3.0).max(1e-12);
                improved = relative > 1e-7;
                break;
            }
            lambda *= 4.0;
        }
        // Converged (no meaningful decrease) or damped to a standstill.
        if cost <= 0.0 || (!improved && lambda > 1e6) {
            break;
        }
        if !improved && lambda <= 1e6 && cost_converged(lambda) {
            break;
        }
    }
    shape
}

/// With moderate damping a step that does not lower the cost means the optimum is reached.
fn cost_converged(lambda: f64) -> bool {
    lambda < 1e-2
}

/// Best of several starts of one type, by the robust scale of the refined fit.
pub fn fit_best(starts: &[Shape], points: &[Vec3], size: f64, options: &FitOptions) -> Option<Fit> {
    starts
        .iter()
        .filter_map(|&s| refine(s, points, size, options))
        .min_by(|a, b| a.robust_scale.total_cmp(&b.robust_scale))
}
