//! Step 1a, proposals: seed patches scored by a closed-form local fit, the best grown
//! ([`super::growth`]), the largest part taken and the rest of the region searched again.

use super::growth::grow;
use super::noise::Noise;
use super::region::{flood, Region};
use super::{
    EXPLAINED_SHARE, MAX_PARTS, MIN_PART_FACES, SEEDS_GROWN, SEED_CANDIDATES, SEED_PATCH_FACES,
};
use crate::fitting::{init_plane, init_sphere, Shape};

/// A primitive proposed by growing a seed, with the faces it explains.
pub(super) struct Proposal {
    pub(super) shape: Shape,
    pub(super) faces: Vec<u32>,
    pub(super) area: f64,
}

/// Primitives proposed one after another: the largest grown part, then the same on the faces
/// left, until under 2% of the area is left or nothing of [`MIN_PART_FACES`] grows any more.
/// `None` when [`MAX_PARTS`] primitives leave more than [`1 - EXPLAINED_SHARE`](EXPLAINED_SHARE)
/// of the area unexplained: the region is not made of a few primitives (free-form).
pub(super) fn propose(region: &Region, noise: &Noise) -> Option<Vec<Shape>> {
    let total = region.total_area(0..region.len());
    let mut free = vec![true; region.len()];
    let mut shapes = Vec::new();
    loop {
        let left = region.total_area((0..region.len()).filter(|&f| free[f]));
        if left <= 0.02 * total {
            break;
        }
        if shapes.len() == MAX_PARTS {
            return (left <= (1.0 - EXPLAINED_SHARE) * total).then_some(shapes);
        }
        let Some(best) = best_proposal(region, &free, noise) else {
            break;
        };
        for &f in &best.faces {
            free[f as usize] = false;
        }
        shapes.push(best.shape);
    }
    (!shapes.is_empty()).then_some(shapes)
}

/// The largest part grown from the best-scored seeds.
pub(super) fn best_proposal(region: &Region, free: &[bool], noise: &Noise) -> Option<Proposal> {
    let seeds = seed_patches(region, free);
    let free_area = region.total_area((0..region.len()).filter(|&f| free[f]));
    let mut best: Option<Proposal> = None;
    // A seed inside a part already grown this round would grow the same part again.
    let mut covered = vec![false; region.len()];
    let mut tried = 0;
    for (seed, patch) in seeds {
        if tried == SEEDS_GROWN {
            break;
        }
        if covered[seed as usize] {
            continue;
        }
        tried += 1;
        let Some(grown) = grow(region, free, patch, noise) else {
            continue;
        };
        grown.faces.iter().for_each(|&f| covered[f as usize] = true);
        if best.as_ref().map_or(true, |b| grown.area > b.area) {
            let dominant = grown.area >= 0.5 * free_area;
            best = Some(grown);
            if dominant {
                break; // no other seed can grow larger than the rest
            }
        }
    }
    best.filter(|p| p.faces.len() >= MIN_PART_FACES)
}

/// Seed patches over the free faces (every k-th free face whose neighbours are all free, its
/// [`SEED_PATCH_FACES`] nearest free faces), best local fit first: the smaller residual RMS of
/// a closed-form plane and sphere (a smooth patch of any primitive is nearly a quadric;
/// patches across a boundary fit neither).
pub(super) fn seed_patches(region: &Region, free: &[bool]) -> Vec<(u32, Vec<u32>)> {
    let inner: Vec<u32> = (0..region.len() as u32)
        .filter(|&f| {
            free[f as usize] && region.neighbors(f as usize).iter().all(|&g| free[g as usize])
        })
        .collect();
    let pool: Vec<u32> = if inner.is_empty() {
        (0..region.len() as u32).filter(|&f| free[f as usize]).collect()
    } else {
        inner
    };
    let stride = pool.len().div_ceil(SEED_CANDIDATES).max(1);
    let mut scored: Vec<(f64, u32, Vec<u32>)> = Vec::new();
    for &f in pool.iter().step_by(stride) {
        let patch = flood(region, free, &[f], SEED_PATCH_FACES, |_| true);
        if patch.len() < SEED_PATCH_FACES / 2 {
            continue;
        }
        let points = region.sample_points(&patch);
        let rms = |shape: Option<Shape>| {
            shape.map_or(f64::INFINITY, |s| {
                let s = s.prepared();
                let sum: f64 = points.iter().map(|&p| s.distance(p).powi(2)).sum();
                (sum / points.len() as f64).sqrt()
            })
        };
        let score = rms(init_plane(&points)).min(rms(init_sphere(&points)));
        if score.is_finite() {
            scored.push((score, f, patch));
        }
    }
    scored.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    scored.into_iter().map(|(_, seed, patch)| (seed, patch)).collect()
}
