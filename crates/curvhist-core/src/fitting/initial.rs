//! Closed-form initial estimates of the five primitives: PCA planes, algebraic (Kasa) sphere
//! and circle fits, normal lines for axes and apexes, curvature for tube radii.

use nalgebra::{DMatrix, DVector};

use super::Shape;
use crate::linalg::{centroid, principal_axes, scatter, solve_normal, symmetric_eigen};
use crate::vec3::{add, dot, normalized, scale, sub, tangent_basis, Vec3};

/// Algebraic (Kasa) circle fit of 2D points: centre and radius.
fn circle_2d(points: &[[f64; 2]]) -> Option<([f64; 2], f64)> {
    if points.len() < 3 {
        return None;
    }
    let mean = points.iter().fold([0.0, 0.0], |s, p| [s[0] + p[0], s[1] + p[1]]);
    let mean = [mean[0] / points.len() as f64, mean[1] / points.len() as f64];
    let mut a = DMatrix::<f64>::zeros(3, 3);
    let mut b = DVector::<f64>::zeros(3);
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
    let mut a = DMatrix::<f64>::zeros(4, 4);
    let mut b = DVector::<f64>::zeros(4);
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
    let mut a = DMatrix::<f64>::zeros(3, 3);
    let mut b = DVector::<f64>::zeros(3);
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

/// Tube radii [`scan_torus`] tries per factor of ten: neighbouring radii differ by 33%, well
/// within the reach of the refinement.
const TUBE_SCAN_STEPS_PER_DECADE: f64 = 8.0;

/// Torus starts when no fit of the region gives its tube curvature (a torus cut into halves
/// fitted as a sphere and a cone, the sphere's radius 18% off the tube's on the fandisk):
/// [`init_torus`] at tube radii from `smallest` to `largest` (geometric steps, both signs of
/// the curvature), the `keep` starts of least RMS distance to `points`, best first.
pub fn scan_torus(
    points: &[Vec3],
    centroids: &[Vec3],
    normals: &[Vec3],
    (smallest, largest): (f64, f64),
    keep: usize,
) -> Vec<Shape> {
    if !(smallest > 0.0 && largest > smallest && largest.is_finite()) || points.is_empty() {
        return Vec::new();
    }
    let steps = (TUBE_SCAN_STEPS_PER_DECADE * (largest / smallest).log10()).ceil() as usize;
    let ratio = (largest / smallest).powf(1.0 / steps.max(1) as f64);
    let mut scored: Vec<(f64, Shape)> = (0..=steps)
        .flat_map(|i| [1.0, -1.0].map(|sign| sign / (smallest * ratio.powi(i as i32))))
        .filter_map(|k| init_torus(centroids, normals, k))
        .filter(Shape::is_valid)
        .map(|shape| {
            let prepared = shape.prepared();
            let ss: f64 = points.iter().map(|&p| prepared.distance(p).powi(2)).sum();
            (ss, shape)
        })
        .filter(|(ss, _)| ss.is_finite())
        .collect();
    scored.sort_by(|a, b| a.0.total_cmp(&b.0));
    scored.into_iter().take(keep).map(|(_, s)| s).collect()
}
