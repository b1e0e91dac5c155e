//! The merge's union test: is the union of two adjacent regions one primitive?
//!
//! The union is fitted from both regions' primitives as starts (on
//! [`crate::refine::RefineOptions::fit_points`] vertices), then three tests, all of
//! [`super::verify`]: each part's vertex residuals under the union's primitive
//! ([`part_ratio`]), each part's face normals (at most [`super::verify::TILTED_SHARE`] more of
//! its area tilted than under its own primitive, [`tilted_area_ratio`]), and the union's own
//! residuals ([`fit_ratio`], [`robust_ratio`]). A sphere part and a cylinder or cone part
//! are also fitted as their joint type, a torus ([`test_union_joint`]), with the same tests.
//!
//! **Bounded samples.** A test never looks at more than [`test_sample_size`] vertices (and
//! twice as many faces) of a part: a strided subsample of its sorted lists. The chi-square
//! test's critical value over its degrees of freedom n is `1 + z sqrt(2 / n)` (Wilson-Hilferty); the
//! test already allows for a relative uncertainty of sigma of at least
//! [`super::verify::MIN_SIGMA_SPREAD`], so a sample whose own resolution `z sqrt(2 / n)` is
//! below that changes what the test can see by less than what it tolerates anyway. The
//! tilted share of a sample of n faces has a standard error of at most `0.5 / sqrt(n)`, a
//! twentieth of the tolerated share at that n. Regions below the sample size (every region of
//! a part of ~50K triangles) are tested on every vertex and face, exactly as before; a
//! union of a large region and a small one costs O(sample) instead of O(region), which made
//! the merge quadratic on a large smooth part (a noisy torus of 1M triangles: 60 s).

use std::borrow::Cow;

use super::split::fit::tube_curvature;
use super::verify::{
    fit_ratio, part_ratio, robust_ratio, tilted_area_ratio, NoiseModel, RegionResiduals,
    MIN_SIGMA_SPREAD, TILTED_SHARE,
};
use super::{Context, FittedRegion};
use crate::fitting::{fit_best, init_torus, scan_torus, FitOptions, PrimitiveType, Shape};
use crate::Vec3;

/// Most vertices (and faces) of a part a union test looks at: the smallest n whose test
/// resolution `z sqrt(2 / n)` is at most [`MIN_SIGMA_SPREAD`] (7,640 at alpha = 0.001).
pub fn test_sample_size(noise: &NoiseModel) -> usize {
    let z = noise.z.max(1.0);
    (2.0 * (z / MIN_SIGMA_SPREAD).powi(2)).ceil() as usize
}

/// A union that passed: its primitive and the results of its own test.
#[derive(Debug, Clone)]
pub struct Union {
    pub shape: Shape,
    /// Residuals of the union's tested vertices (all, or the bounded sample).
    pub residuals: RegionResiduals,
    pub ratio: f64,
    pub robust: f64,
}

/// Strided subsample of at most `count` items (all of them when there are no more).
pub fn strided<T: Copy>(items: &[T], count: usize) -> Cow<'_, [T]> {
    let stride = items.len().div_ceil(count.max(1)).max(1);
    if stride == 1 {
        Cow::Borrowed(items)
    } else {
        Cow::Owned(items.iter().step_by(stride).copied().collect())
    }
}

/// Positions of a strided subsample of at most `count` of `vertices`.
pub fn sample_points(ctx: &Context<'_>, vertices: &[u32], count: usize) -> Vec<Vec3> {
    let points = ctx.mesh.vertices();
    strided(vertices, count).iter().map(|&v| points[v as usize]).collect()
}

/// Positions of at most `count` vertices of the union of `a` and `b`: the strided sample of
/// their merged vertex list when it is no longer than `limit` (small unions, as a fit of the
/// union's own vertices), else each part's strided sample in proportion to its size.
fn union_points(
    ctx: &Context<'_>,
    a: &FittedRegion,
    b: &FittedRegion,
    count: usize,
    limit: usize,
) -> Vec<Vec3> {
    let (na, nb) = (a.vertices.len(), b.vertices.len());
    if na + nb <= limit {
        return sample_points(ctx, &merge_sorted(&a.vertices, &b.vertices), count);
    }
    let from_a = (count as f64 * na as f64 / (na + nb) as f64).round() as usize;
    let mut points = sample_points(ctx, &a.vertices, from_a.max(1));
    points.extend(sample_points(ctx, &b.vertices, count.saturating_sub(from_a).max(1)));
    points
}

/// Best robust fit to `points` from the given starts.
pub fn fit_points(ctx: &Context<'_>, starts: &[Shape], points: &[Vec3]) -> Option<Shape> {
    let size = crate::vec3::bounding_box_diagonal(points).max(ctx.topology.mean_edge_length);
    let options = FitOptions { scale_floor: 1e-9 * size, ..FitOptions::default() };
    fit_best(starts, points, size, &options).map(|f| f.shape)
}

/// Signed distances of `points` to `shape` (no edge correlation: the tests here need none).
fn residuals_of(shape: &Shape, points: &[Vec3]) -> RegionResiduals {
    let prepared = shape.prepared();
    let residuals = points.iter().map(|&p| prepared.distance(p)).collect();
    RegionResiduals { residuals, lag_product: 0.0, edges: 0 }
}

/// The tilt test's ratio of a region's faces under `shape`, on at most `2 x limit` faces
/// (the surface of `limit` vertices: a triangle mesh has about two faces per vertex).
pub fn tilt_of(
    ctx: &Context<'_>,
    shape: &Shape,
    faces: &[u32],
    limit: usize,
    noise: &NoiseModel,
) -> f64 {
    tilted_area_ratio(ctx, shape, &strided(faces, limit.saturating_mul(2)), noise)
}

/// The union of `a` and `b` if it passes the tests of this module; `own_tilt_a/b` are the
/// parts' tilt ratios under their own primitives ([`tilt_of`]).
pub fn test_union(
    ctx: &Context<'_>,
    noise: &NoiseModel,
    a: (&FittedRegion, f64),
    b: (&FittedRegion, f64),
) -> Option<Union> {
    test_union_within(ctx, noise, a, b, test_sample_size(noise))
}

/// [`test_union`] on at most `limit` vertices of each part (`usize::MAX`: all of them).
pub fn test_union_within(
    ctx: &Context<'_>,
    noise: &NoiseModel,
    (a, own_tilt_a): (&FittedRegion, f64),
    (b, own_tilt_b): (&FittedRegion, f64),
    limit: usize,
) -> Option<Union> {
    if crate::cancel::is_requested() {
        return None; // the merge loop returns Cancelled
    }
    let fit_sample = union_points(ctx, a, b, ctx.options.fit_points, limit);
    let shape = fit_points(ctx, &[a.shape?, b.shape?], &fit_sample)?;
    test_union_shape(ctx, noise, (a, own_tilt_a), (b, own_tilt_b), limit, shape)
}

/// The type of which both parts' types are special or limiting cases when neither type is
/// one of the other's: a sphere (a torus of zero major radius) and a cylinder or cone (a torus
/// tube over a short arc of its ring, or far from its axis) can be two halves of one torus.
/// Planes are limits of every curved type and cylinders of cones, so every other pair's
/// union is already fitted as one of the parts' own types.
pub fn joint_type(a: PrimitiveType, b: PrimitiveType) -> Option<PrimitiveType> {
    use PrimitiveType::{Cone, Cylinder, Sphere, Torus};
    match (a, b) {
        (Sphere, Cylinder | Cone) | (Cylinder | Cone, Sphere) => Some(Torus),
        _ => None,
    }
}

/// Most Levenberg-Marquardt iterations per robust round of a joint-type fit: the torus of
/// two halves fitted as sphere and cone lies far from the closed-form start (a major radius
/// of 50 tubes on the fandisk: 20 iterations stop at 80% of it). Joint-type unions have at
/// most `fit_points` vertices, so ten times the default costs about one large union's fit.
const JOINT_FIT_ITERATIONS: usize = 200;

/// Widest torus tube a joint fit starts from, x the union's size: wider tubes are planes or
/// cylinders within any noise (the split's plausibility limit is 1000 sizes).
const TUBE_SCAN_LIMIT: f64 = 1e3;

/// Scanned torus starts refined per joint fit (besides those from the parts' own tubes).
const SCANNED_STARTS: usize = 2;

/// [`test_union`] for a pair the screen rejects because the parts' types differ (neither
/// part's primitive explains the other), fitted as their [`joint_type`] from the closed-form
/// torus starts of the parts' tube curvatures; `None` without a joint type.
pub fn test_union_joint(
    ctx: &Context<'_>,
    noise: &NoiseModel,
    (a, own_tilt_a): (&FittedRegion, f64),
    (b, own_tilt_b): (&FittedRegion, f64),
    limit: usize,
) -> Option<Union> {
    if crate::cancel::is_requested() {
        return None;
    }
    let own = [a.shape?, b.shape?];
    joint_type(own[0].kind(), own[1].kind())?;
    let vertices = merge_sorted(&a.vertices, &b.vertices);
    let points = sample_points(ctx, &vertices, ctx.options.fit_points);
    let faces = merge_sorted(&a.faces, &b.faces);
    let (centroids, normals) = face_samples(ctx, &faces, 2 * ctx.options.fit_points);
    let size = crate::vec3::bounding_box_diagonal(&points).max(ctx.topology.mean_edge_length);
    let tubes = (ctx.topology.mean_edge_length, TUBE_SCAN_LIMIT * size);
    let mut starts = scan_torus(&points, &centroids, &normals, tubes, SCANNED_STARTS);
    starts.extend(
        own.iter()
            .filter_map(|s| tube_curvature(s, &centroids, &normals))
            .filter_map(|k| init_torus(&centroids, &normals, k)),
    );
    let options = FitOptions {
        scale_floor: 1e-9 * size,
        max_iterations: JOINT_FIT_ITERATIONS,
        ..FitOptions::default()
    };
    let shape = fit_best(&starts, &points, size, &options)?.shape;
    test_union_shape(ctx, noise, (a, own_tilt_a), (b, own_tilt_b), limit, shape)
}

/// Centroids and unit normals of a strided sample of at most `count` of `faces`.
fn face_samples(ctx: &Context<'_>, faces: &[u32], count: usize) -> (Vec<Vec3>, Vec<Vec3>) {
    let (points, triangles) = (ctx.mesh.vertices(), ctx.mesh.faces());
    let sample = strided(faces, count);
    let centroid = |f: u32| {
        let [i, j, k] = triangles[f as usize].map(|v| points[v as usize]);
        crate::vec3::scale(crate::vec3::add(crate::vec3::add(i, j), k), 1.0 / 3.0)
    };
    let centroids = sample.iter().map(|&f| centroid(f)).collect();
    let normals = sample.iter().map(|&f| ctx.face_normals[f as usize]).collect();
    (centroids, normals)
}

/// The tests of this module for a union primitive `shape` already fitted.
fn test_union_shape(
    ctx: &Context<'_>,
    noise: &NoiseModel,
    (a, own_tilt_a): (&FittedRegion, f64),
    (b, own_tilt_b): (&FittedRegion, f64),
    limit: usize,
    shape: Shape,
) -> Option<Union> {
    // Each part must be explained by the union's primitive on its own (vertex residuals, and
    // face normals), then the union. A part whose own primitive tilts most of its area is not
    // that primitive (a fan of sliver triangles on a disc, whose vertices all lie on its rim
    // circle, passes the vertex test as a cylinder with every face tilted) and merges with
    // nothing.
    for (part, own_tilt) in [(a, own_tilt_a), (b, own_tilt_b)] {
        if own_tilt * TILTED_SHARE > 0.5 {
            return None;
        }
        let points = sample_points(ctx, &part.vertices, limit);
        if part_ratio(&residuals_of(&shape, &points), noise) > 1.0 {
            return None;
        }
        if tilt_of(ctx, &shape, &part.faces, limit, noise) > own_tilt + 1.0 {
            return None;
        }
    }
    let residuals = residuals_of(&shape, &union_points(ctx, a, b, limit, limit));
    let ratio = fit_ratio(&residuals, shape.kind(), noise);
    let robust = robust_ratio(&residuals, noise);
    (ratio <= 1.0).then_some(Union { shape, residuals, ratio, robust })
}

/// The union of two sorted lists without duplicates, sorted (linear merge).
pub fn merge_sorted(a: &[u32], b: &[u32]) -> Vec<u32> {
    let mut out = Vec::with_capacity(a.len() + b.len());
    let (mut i, mut j) = (0, 0);
    while i < a.len() && j < b.len() {
        match a[i].cmp(&b[j]) {
            std::cmp::Ordering::Less => {
                out.push(a[i]);
                i += 1;
            }
            std::cmp::Ordering::Greater => {
                out.push(b[j]);
                j += 1;
            }
            std::cmp::Ordering::Equal => {
                out.push(a[i]);
                i += 1;
                j += 1;
            }
        }
    }
    out.extend_from_slice(&a[i..]);
    out.extend_from_slice(&b[j..]);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merge_sorted_is_the_sorted_union() {
        assert_eq!(merge_sorted(&[1, 3, 5, 9], &[2, 3, 9, 12]), vec![1, 2, 3, 5, 9, 12]);
        assert_eq!(merge_sorted(&[], &[4]), vec![4]);
    }

    #[test]
    fn strided_keeps_short_lists_whole() {
        let items: Vec<u32> = (0..10).collect();
        assert!(matches!(strided(&items, 10), Cow::Borrowed(_)));
        assert_eq!(strided(&items, 4).as_ref(), &[0, 3, 6, 9]);
    }

    #[test]
    fn sample_size_follows_the_level() {
        let noise = |z| NoiseModel { sigma: 1.0, measured: 1.0, floor: 0.0, spread: 0.05, z };
        assert_eq!(test_sample_size(&noise(3.09)), 7639);
        assert!(test_sample_size(&noise(2.0)) < test_sample_size(&noise(3.09)));
    }
}
