//! Splitting a region that mixes primitives into parts that each fit one primitive.
//!
//! The histogram segmentation (paper Section 4.1) proposes regions; on noisy meshes some of them
//! hold two or more primitives (a plane and its fillet, a hole and its countersink), because
//! the curvature scale that tames the noise blurs the boundary between them. Moving boundary
//! faces cannot separate such a region; splitting it can. [`split_region`] does that with the
//! fitted primitives alone, inside the region:
//!
//! 1. **Proposals by fit-driven region growing** (the idea of Efficient RANSAC, Schnabel et al.
//!    2007, restricted to the region and with deterministic seeds): small seed patches spread
//!    over the region are scored by the residual of a closed-form plane or sphere; the best
//!    seeds are grown across the face graph while a face lies within the noise of the refitted
//!    primitive (distance and normal), the primitive's type being chosen again (F test) after
//!    every growth pass, until the part stops growing. The largest part is taken and the rest
//!    of the region searched again.
//! 2. **Assignment** (a Lloyd iteration as in Variational Shape Approximation, Cohen-Steiner et
//!    al. 2004): every face goes to the primitive of least energy (squared distance and normal
//!    angle in noise units) plus a smoothness term over the face graph (iterated conditional
//!    modes, as the energy of PEARL, Isack and Boykov 2012, without graph cuts); the
//!    primitives are refitted on their faces and the faces assigned again.
//! 3. **Clean-up**: every part is connected; parts under [`MIN_PART_FACES`] go to the
//!    neighbouring part they share most edges with.
//! 4. **Verdict**: the split stands only if the parts explain at least [`EXPLAINED_SHARE`] of
//!    the region's area (faces within the noise of their part's primitive), so a free-form
//!    region is never shattered into small primitives: it is left whole (empty result).
//!
//! One file per step: [`seeds`] and [`growth`] (1), [`assignment`] (2), [`cleanup`] (3),
//! [`verdict`] (4); [`region`], [`noise`], [`residual`] and [`fit`] are what they share.
//!
//! Everything runs sequentially in a fixed order with total-order tie breaks, so the result
//! does not depend on the thread count; callers may run regions in parallel.

mod assignment;
mod cleanup;
pub mod dissolve;
pub(crate) mod fit;
mod growth;
mod noise;
mod region;
mod residual;
mod seeds;
mod verdict;

#[cfg(test)]
mod tests;

use crate::mesh::Mesh;
use crate::topology::Topology;
use crate::Vec3;
use assignment::assign;
use cleanup::{connected_parts, merge_parts};
use fit::fit_members;
use noise::Noise;
use region::Region;
use seeds::propose;
use verdict::{explained_share, fits_as_one, lack_of_fit, structured};

/// What [`split_region`] needs about the mesh and its noise.
pub struct SplitContext<'a> {
    pub mesh: &'a Mesh,
    pub topology: &'a Topology,
    /// Unit normal per face of `mesh` (NaN for degenerate faces).
    pub face_normals: &'a [Vec3],
    /// Standard deviation of the vertex displacement along the normal, mesh units.
    pub noise_sigma: f64,
    /// Mean edge length of the mesh, mesh units.
    pub mean_edge: f64,
}

/// Smallest part kept on its own, faces (smaller pieces join a neighbouring part).
pub const MIN_PART_FACES: usize = 40;
/// Share of the region's area the parts must explain for a split to stand.
pub const EXPLAINED_SHARE: f64 = 0.9;
/// Faces per seed patch.
const SEED_PATCH_FACES: usize = 16;
/// Seed patches scored per proposal round.
const SEED_CANDIDATES: usize = 24;
/// Best-scored seeds grown per proposal round (the largest part wins).
const SEEDS_GROWN: usize = 3;
/// Most primitives proposed in one region.
const MAX_PARTS: usize = 12;
/// Vertices (and face centroids) a fit uses at most, strided over the part.
const MAX_FIT_POINTS: usize = 200;
/// Growth passes per seed (each followed by a refit).
const GROWTH_ROUNDS: usize = 6;
/// Type upgrades tried per seed, and the growth an upgrade must bring (consensus ratio; 1.3
/// lost 0.05 one-primitive share at noise 0.3 on the synthetic set).
const UPGRADES: usize = 2;
const UPGRADE_GAIN: f64 = 1.15;
/// Lloyd rounds of the assignment (assign, refit).
const ASSIGN_ROUNDS: usize = 2;
/// Sweeps of iterated conditional modes per assignment.
const ICM_SWEEPS: usize = 4;
/// Smoothness cost per face neighbour with another label, in units of squared noise sigmas.
const SMOOTHNESS: f64 = 2.0;
/// F statistic per extra parameter above which a more complex primitive type is needed.
const F_CRITICAL: f64 = 16.0;
/// A face is within the noise at this many standard deviations (of its distance, of its tilt).
const DISTANCE_SIGMAS: f64 = 3.0;
const TILT_SIGMAS: f64 = 3.5;
/// Faces per patch of the lack-of-fit test.
const LACK_OF_FIT_PATCH_FACES: usize = 12;
/// Levels of re-splitting a structured part ([`split_parts`]).
const RESPLIT_DEPTH: usize = 1;
/// Largest lack-of-fit ratio of a part of a split (1 for pure noise).
const LACK_OF_FIT: f64 = 3.0;
/// Tests for "one primitive explains these faces" (the whole region, or the union of two
/// parts to merge): share of the area within the noise (pure noise leaves about 0.5% of the
/// faces outside) and lack-of-fit ratio. The same levels as the verdict's: 0.95 and 2.0
/// lowered the one-primitive share of the synthetic set at noise 0.15 / 0.3 from 0.679 / 0.468
/// to 0.661 / 0.420 (fewer merges).
const ONE_PRIMITIVE_SHARE: f64 = 0.9;
const ONE_PRIMITIVE_LACK_OF_FIT: f64 = 3.0;

/// Split the region `faces` (face indices of `ctx.mesh`, one connected region) into parts that
/// each fit one primitive within the noise. Returns the parts (each connected, together every
/// face of the region; one part = the whole region when it is already one primitive), or an
/// empty vector when the region is not made of primitives (free-form: keep it whole, type it
/// "other") or cannot be analysed (too small, invalid face indices).
pub fn split_region(ctx: &SplitContext<'_>, faces: &[u32]) -> Vec<Vec<u32>> {
    split_region_with(ctx, faces, None)
}

/// [`split_region`] of a region that already has a primitive, `own`: when `own` explains the
/// region as one primitive by the split's own test (area within the noise, lack of fit), the
/// region is kept whole without the fits of the five types (most regions of a part, so the
/// split of every region costs about one residual pass each).
pub fn split_region_with(
    ctx: &SplitContext<'_>,
    faces: &[u32],
    own: Option<&crate::fitting::Shape>,
) -> Vec<Vec<u32>> {
    if let Some(shape) = own {
        let noise = Noise::new(ctx.noise_sigma, ctx.mean_edge);
        match Region::build(ctx, faces) {
            Some(region) => {
                let all: Vec<u32> = (0..region.len() as u32).collect();
                if fits_as_one(&region, &all, shape, &noise) {
                    return vec![region.faces];
                }
            }
            None => return Vec::new(),
        }
    }
    let Some(mut out) = split_parts(ctx, faces, RESPLIT_DEPTH) else {
        return Vec::new();
    };
    out.iter_mut().for_each(|p: &mut Vec<u32>| p.sort_unstable());
    out.sort_by_key(|p| p[0]);
    out
}

/// [`split_region`]'s work: `None` for a free form. A part whose residuals are structured
/// (lack of fit above [`LACK_OF_FIT`]: it holds two primitives one fit bridges) is split the
/// same way once more (`depth` levels, its own seeds and growth). A structured part that
/// re-split cannot resolve (a chamfer two or three faces wide with a row of each plane
/// beside it, below what the noise lets the seeds tell apart) is kept as one part, so the
/// rest of the region is not lost with it (a loop of chamfers round a plate, proposed as one
/// region, used to stay one "other" region of purity 0.12), when the split still looks like
/// a few primitives and not like a free form, which is structured or fragmented everywhere:
/// the unresolved parts hold at most half the area, the proposal ended before [`MAX_PARTS`]
/// primitives, and the primitives fall into at most one connected part more than there are
/// primitives (a free form at noise 0.3 needs all [`MAX_PARTS`] and breaks into twice as
/// many parts). Otherwise the split stands only when no part stays structured.
fn split_parts(ctx: &SplitContext<'_>, faces: &[u32], depth: usize) -> Option<Vec<Vec<u32>>> {
    let region = Region::build(ctx, faces)?;
    if region.len() < 2 * MIN_PART_FACES {
        return None;
    }
    let noise = Noise::new(ctx.noise_sigma, ctx.mean_edge);
    let all: Vec<u32> = (0..region.len() as u32).collect();
    if fit_members(&region, &all, &[], &noise)
        .is_some_and(|shape| fits_as_one(&region, &all, &shape, &noise))
    {
        return Some(vec![region.faces.clone()]);
    }
    let mut shapes = propose(&region, &noise)?;
    let mut labels = assign(&region, &mut shapes, &noise);
    if merge_parts(&region, &mut labels, &mut shapes, &noise) {
        labels = assign(&region, &mut shapes, &noise);
    }
    let parts = connected_parts(&region, &mut labels);
    let explained = explained_share(&region, &labels, &shapes, &noise);
    if explained < EXPLAINED_SHARE {
        return None;
    }
    let mut out: Vec<Vec<u32>> = Vec::new();
    let mut unresolved_area = 0.0;
    for part in parts {
        let global: Vec<u32> = part.iter().map(|&f| region.faces[f as usize]).collect();
        let shape = &shapes[labels[part[0] as usize]];
        if !noise.measured && lack_of_fit(&region, &part, shape) > LACK_OF_FIT {
            return None; // a clean mesh: the verdict of the unfloored ratio, no re-split
        }
        if !structured(&region, &part, shape, &noise, LACK_OF_FIT) {
            out.push(global);
        } else if depth == 0 {
            return None;
        } else if let Some(pieces) = split_parts(ctx, &global, depth - 1) {
            out.extend(pieces);
        } else {
            unresolved_area += region.total_area(part.iter().map(|&f| f as usize));
            out.push(global);
        }
    }
    let few = shapes.len() < MAX_PARTS && out.len() <= shapes.len() + 1;
    let mostly_resolved = unresolved_area <= 0.5 * region.total_area(0..region.len());
    (unresolved_area == 0.0 || (few && mostly_resolved)).then_some(out)
}
