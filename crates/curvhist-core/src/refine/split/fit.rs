//! Fitting a primitive to a set of the region's faces: the five types, the simplest that the
//! data allow (F test), and the light robust refits used while parts grow.

use super::noise::Noise;
use super::region::Region;
use super::F_CRITICAL;
use crate::fitting::{
    fit_best, init_cone, init_cylinder, init_plane, init_sphere, init_torus, refine, Fit,
    FitOptions, PrimitiveType, Shape,
};
use crate::linalg::principal_axes;
use crate::vec3::{dot, scale, sub};
use crate::Vec3;

/// The sampled points, face centroids and normals of a set of faces, and the fit settings.
pub(super) struct FitData {
    pub(super) points: Vec<Vec3>,
    pub(super) centroids: Vec<Vec3>,
    pub(super) normals: Vec<Vec3>,
    pub(super) size: f64,
    pub(super) options: FitOptions,
    /// How far a fitted radius may stray within the noise (the distance tolerance).
    pub(super) radius_slack: f64,
}

impl FitData {
    pub(super) fn new(region: &Region, members: &[u32], noise: &Noise) -> Option<FitData> {
        let points = region.sample_points(members);
        if points.len() < 8 {
            return None;
        }
        let (centroids, normals) = region.sample_faces(members);
        let (size, options) = fit_size_and_options(&points, noise);
        let radius_slack = noise.distance_tolerance;
        Some(FitData { points, centroids, normals, size, options, radius_slack })
    }

    /// Best fit of one type from its closed-form starts and from `warm` shapes (of that type,
    /// or giving a torus its tube radius).
    pub(super) fn fit(
        &self,
        kind: PrimitiveType,
        warm: &[Shape],
        fits: &[(PrimitiveType, Fit)],
    ) -> Option<Fit> {
        let mut starts = starts_of(kind, &self.points, &self.centroids, &self.normals, fits);
        starts.extend(warm.iter().copied().filter(|w| w.kind() == kind));
        if kind == PrimitiveType::Torus {
            starts.extend(
                warm.iter()
                    .filter_map(|w| tube_curvature(w, &self.centroids, &self.normals))
                    .filter_map(|k| init_torus(&self.centroids, &self.normals, k)),
            );
        }
        fit_best(&starts, &self.points, self.size, &self.options)
            .filter(|f| plausible(&f.shape, self.size, self.radius_slack))
    }
}

/// The primitive that explains `members` most simply: the five types fitted (simplest first,
/// stopping once one fits at the noise level), the simplest whose clipped residual sum is not
/// significantly above the best's (F test) chosen. `warm` shapes (previous fits) are extra
/// starts.
pub(super) fn fit_members(
    region: &Region,
    members: &[u32],
    warm: &[Shape],
    noise: &Noise,
) -> Option<Shape> {
    let data = FitData::new(region, members, noise)?;
    let mut fits: Vec<(PrimitiveType, Fit)> = Vec::with_capacity(5);
    for kind in PrimitiveType::FITTED {
        if let Some(fit) = data.fit(kind, warm, &fits) {
            let done = fit.robust_scale <= 1.2 * noise.sigma;
            fits.push((kind, fit));
            if done {
                break;
            }
        }
    }
    select(&fits, &data.points, noise)
}

/// Closed-form starts of one type; tori take their tube radius from the sphere and cylinder
/// fits already made (the tube curvature is the larger principal curvature there).
pub(super) fn starts_of(
    kind: PrimitiveType,
    points: &[Vec3],
    centroids: &[Vec3],
    normals: &[Vec3],
    fits: &[(PrimitiveType, Fit)],
) -> Vec<Shape> {
    match kind {
        PrimitiveType::Plane => init_plane(points).into_iter().collect(),
        PrimitiveType::Sphere => init_sphere(points).into_iter().collect(),
        PrimitiveType::Cylinder => init_cylinder(centroids, normals, None),
        PrimitiveType::Cone => init_cone(centroids, normals).into_iter().collect(),
        PrimitiveType::Torus => fits
            .iter()
            .filter_map(|(_, fit)| tube_curvature(&fit.shape, centroids, normals))
            .filter_map(|k| init_torus(centroids, normals, k))
            .collect(),
        PrimitiveType::Other => Vec::new(),
    }
}

/// Signed curvature across a sphere or cylinder fit (positive where the normals point away
/// from its centre or axis: convex).
pub(crate) fn tube_curvature(shape: &Shape, centroids: &[Vec3], normals: &[Vec3]) -> Option<f64> {
    let (radius, outward) = match *shape {
        Shape::Sphere { center, radius } => {
            let side: f64 =
                centroids.iter().zip(normals).map(|(&p, &n)| dot(sub(p, center), n)).sum();
            (radius, side)
        }
        Shape::Cylinder { axis, point, radius } => {
            let side: f64 = centroids
                .iter()
                .zip(normals)
                .map(|(&p, &n)| {
                    let w = sub(p, point);
                    dot(sub(w, scale(axis, dot(w, axis))), n)
                })
                .sum();
            (radius, side)
        }
        _ => return None,
    };
    (radius > 0.0 && radius.is_finite()).then(|| outward.signum() / radius)
}

/// False for fits that degenerate into another type or into noise (radii beyond 1000 region
/// sizes are planes or cylinders; a torus tube wider than its ring by more than `slack`, the
/// noise's distance tolerance, is a sphere-like spindle). A tube as wide as its ring is a
/// horn torus, the corner of two fillets of one radius (fillet_block's corners, 3.75 / 3.75),
/// whose fits at noise land on either side of equality.
pub(super) fn plausible(shape: &Shape, size: f64, slack: f64) -> bool {
    let limit = 1e3 * size;
    match *shape {
        Shape::Plane { .. } => true,
        Shape::Sphere { radius, .. } | Shape::Cylinder { radius, .. } => radius < limit,
        Shape::Cone { half_angle, .. } => half_angle > 1e-3 && half_angle < 1.56,
        Shape::Torus { major_radius, minor_radius, .. } => {
            major_radius < limit && minor_radius < limit && minor_radius < major_radius + slack
        }
    }
}

/// Simplest type whose clipped residual sum is within an F test of the best fit's, with the
/// noise variance as a floor of the residual variance (a simpler type is kept unless the data
/// show it is worse than the noise allows).
pub(super) fn select(
    fits: &[(PrimitiveType, Fit)],
    points: &[Vec3],
    noise: &Noise,
) -> Option<Shape> {
    let best = fits.iter().min_by(|a, b| a.1.robust_scale.total_cmp(&b.1.robust_scale))?;
    let clip = 3.0 * best.1.robust_scale.max(noise.sigma);
    let rss = |shape: &Shape| -> f64 {
        let s = shape.prepared();
        points.iter().map(|&p| s.distance(p).powi(2).min(clip * clip)).sum()
    };
    let n = points.len() as f64;
    let best_rss = rss(&best.1.shape);
    let dof = (n - best.0.parameter_count() as f64).max(1.0);
    let variance = (best_rss / dof).max(noise.sigma * noise.sigma);
    fits.iter()
        .find(|(kind, fit)| {
            let extra = (best.0.parameter_count() as f64 - kind.parameter_count() as f64).max(1.0);
            (rss(&fit.shape) - best_rss).max(0.0) / extra / variance <= F_CRITICAL
        })
        .map(|(_, fit)| fit.shape)
}

/// Robust refit of `shape` on `members`, keeping its type (falls back to `shape`).
pub(super) fn refit_same_type(
    region: &Region,
    members: &[u32],
    shape: Shape,
    noise: &Noise,
) -> Shape {
    let points = region.sample_points(members);
    let (size, options) = fit_size_and_options(&points, noise);
    refine(shape, &points, size, &options).map_or(shape, |f| f.shape)
}

/// The size of a point set (twice its RMS spread, at least the noise step) and the light
/// robust fit the split uses while it grows parts (2 robust rounds, 12 iterations).
pub(super) fn fit_size_and_options(points: &[Vec3], noise: &Noise) -> (f64, FitOptions) {
    let (_, spread, _) = principal_axes(points);
    let size = 2.0 * (spread[0] + spread[1] + spread[2]).sqrt().max(noise.step);
    let options = FitOptions {
        robust_rounds: 2,
        max_iterations: 12,
        scale_floor: 1e-9 * size,
        ..FitOptions::default()
    };
    (size, options)
}
