//! Step 4, verdict: whether one primitive explains a set of faces (area within the noise,
//! lack-of-fit analysis of variance), so that a free-form region is never shattered.

use super::noise::Noise;
use super::region::{flood, Region};
use super::residual::{Residual, Surface};
use super::{LACK_OF_FIT_PATCH_FACES, ONE_PRIMITIVE_LACK_OF_FIT, ONE_PRIMITIVE_SHARE};
use crate::fitting::Shape;

/// True when `shape` explains `members` as one primitive: at least [`EXPLAINED_SHARE`] of
/// their area within the noise and residuals without spatial structure ([`lack_of_fit`]), at
/// the levels [`ONE_PRIMITIVE_SHARE`] and [`ONE_PRIMITIVE_LACK_OF_FIT`].
pub(super) fn fits_as_one(region: &Region, members: &[u32], shape: &Shape, noise: &Noise) -> bool {
    let surface = Surface::new(shape);
    let total = region.total_area(members.iter().map(|&f| f as usize));
    let within = region.total_area(
        members
            .iter()
            .map(|&f| f as usize)
            .filter(|&f| Residual::of(region, f, &surface).within(noise)),
    );
    within >= ONE_PRIMITIVE_SHARE * total
        && lack_of_fit(region, members, shape) <= ONE_PRIMITIVE_LACK_OF_FIT
}

/// True when the residuals of `part` under `shape` have spatial structure beyond the noise:
/// lack-of-fit ratio above `limit`, the within-patch variance floored by the noise variance.
/// Never on a mesh whose measured noise is below the floor of [`Noise`] ([`Noise::measured`]):
/// there the residuals are tessellation and fit error (CAD surfaces that are not exact
/// primitives), smooth but far below the noise, and no evidence of two primitives (fandisk:
/// 24 -> 34 regions without this rule).
pub(super) fn structured(
    region: &Region,
    part: &[u32],
    shape: &Shape,
    noise: &Noise,
    limit: f64,
) -> bool {
    noise.measured && lack_of_fit_above(region, part, shape, noise.sigma * noise.sigma) > limit
}

/// Lack-of-fit ratio of `part` against `shape` (one-way analysis of variance of the vertex
/// residuals over patches of about [`LACK_OF_FIT_PATCH_FACES`] faces): the variance of the
/// patch means, scaled by the patch sizes, over the variance within the patches. About 1 when
/// the residuals are noise; a primitive fitted to a free-form surface within the noise leaves
/// smooth, spatially coherent residuals that survive the patch averaging, so the ratio grows
/// with the patch size. Independent of the noise level given. 0 for parts too small to test.
pub(super) fn lack_of_fit(region: &Region, part: &[u32], shape: &Shape) -> f64 {
    lack_of_fit_above(region, part, shape, f64::MIN_POSITIVE)
}

/// [`lack_of_fit`] with the within-patch variance at least `min_variance`.
fn lack_of_fit_above(region: &Region, part: &[u32], shape: &Shape, min_variance: f64) -> f64 {
    let prepared = shape.prepared();
    let mut in_part = vec![false; region.len()];
    part.iter().for_each(|&f| in_part[f as usize] = true);
    let mut vertex_seen = vec![false; region.points.len()];
    let mut patch_sums: Vec<(f64, f64, f64)> = Vec::new(); // (count, sum, sum of squares)
    for &start in part {
        if !in_part[start as usize] {
            continue;
        }
        let patch = flood(region, &in_part, &[start], LACK_OF_FIT_PATCH_FACES, |_| true);
        let mut sums = (0.0, 0.0, 0.0);
        for &f in &patch {
            in_part[f as usize] = false;
            for &v in &region.corners[f as usize] {
                if !std::mem::replace(&mut vertex_seen[v as usize], true) {
                    let d = prepared.distance(region.points[v as usize]);
                    sums = (sums.0 + 1.0, sums.1 + d, sums.2 + d * d);
                }
            }
        }
        if sums.0 >= 2.0 {
            patch_sums.push(sums);
        }
    }
    let patches = patch_sums.len() as f64;
    let count: f64 = patch_sums.iter().map(|s| s.0).sum();
    if patches < 4.0 || count <= patches {
        return 0.0;
    }
    let mean = patch_sums.iter().map(|s| s.1).sum::<f64>() / count;
    let between: f64 = patch_sums.iter().map(|s| s.0 * (s.1 / s.0 - mean).powi(2)).sum();
    let within: f64 = patch_sums.iter().map(|s| s.2 - s.1 * s.1 / s.0).sum();
    let ratio = (between / (patches - 1.0)) / (within / (count - patches)).max(min_variance);
    if ratio.is_finite() {
        ratio
    } else {
        0.0
    }
}

/// Share of the region's area whose faces lie within the noise of their part's primitive.
pub(super) fn explained_share(
    region: &Region,
    labels: &[usize],
    shapes: &[Shape],
    noise: &Noise,
) -> f64 {
    let surfaces: Vec<Surface> = shapes.iter().map(Surface::new).collect();
    let total = region.total_area(0..region.len());
    let explained = region.total_area(
        (0..region.len()).filter(|&f| Residual::of(region, f, &surfaces[labels[f]]).within(noise)),
    );
    if total > 0.0 {
        explained / total
    } else {
        0.0
    }
}
