//! Step 1b, fit-driven growth: a seed's primitive refitted while it spreads over the faces
//! within its noise, with type upgrades by consensus (Efficient RANSAC's criterion).

use super::fit::{fit_members, refit_same_type, FitData};
use super::noise::Noise;
use super::region::{flood, Region};
use super::residual::{Residual, Surface};
use super::seeds::Proposal;
use super::verdict::structured;
use super::{GROWTH_ROUNDS, LACK_OF_FIT, SEED_PATCH_FACES, UPGRADES, UPGRADE_GAIN};
use crate::fitting::{Fit, PrimitiveType, Shape};

/// Grows `patch` over the free faces within the noise of its refitted primitive until the
/// part stops growing; then tries the more complex types fitted to the part (a strip of a
/// torus fits a cylinder within the noise, but only the torus reaches the rest of it) and
/// keeps growing with one whose consensus is clearly larger (Efficient RANSAC's criterion).
pub(super) fn grow(
    region: &Region,
    free: &[bool],
    patch: Vec<u32>,
    noise: &Noise,
) -> Option<Proposal> {
    let shape = fit_members(region, &patch, &[], noise)?;
    let (mut members, mut shape) = grow_with(region, free, patch, shape, noise)?;
    for _ in 0..UPGRADES {
        let Some((upgraded, larger)) = upgrade(region, free, &members, &shape, noise) else {
            break;
        };
        match grow_with(region, free, larger, upgraded, noise) {
            // An upgrade that bridges primitives (structured residuals) is what the verdict
            // would reject: the simpler part stays.
            Some((m, s))
                if m.len() > members.len() && !structured(region, &m, &s, noise, LACK_OF_FIT) =>
            {
                (members, shape) = (m, s)
            }
            _ => break,
        }
    }
    let area = region.total_area(members.iter().map(|&f| f as usize));
    Some(Proposal { shape, faces: members, area })
}

/// `members` and the free faces within the noise of `shape` connected to them (only faces
/// outside `members` are tested: the part grows, the assignment later moves faces that fit
/// another primitive better).
pub(super) fn consensus(
    region: &Region,
    free: &[bool],
    members: &[u32],
    shape: &Shape,
    noise: &Noise,
) -> Vec<u32> {
    let surface = Surface::new(shape);
    let within = |f: usize| Residual::of(region, f, &surface).within(noise);
    flood(region, free, members, usize::MAX, within)
}

/// Growth passes with refits of the same type until the part grows by under 2%.
pub(super) fn grow_with(
    region: &Region,
    free: &[bool],
    mut members: Vec<u32>,
    mut shape: Shape,
    noise: &Noise,
) -> Option<(Vec<u32>, Shape)> {
    for _ in 0..GROWTH_ROUNDS {
        let grown = consensus(region, free, &members, &shape, noise);
        if grown.len() < SEED_PATCH_FACES / 2 {
            return None;
        }
        let stable = grown.len() <= members.len() + members.len() / 50;
        let refit = refit_same_type(region, &grown, shape, noise);
        // Growth that bridges two primitives leaves structured residuals (at high noise the
        // tilt tolerance passes a 45-degree crease): the part stops before it.
        if structured(region, &grown, &refit, noise, LACK_OF_FIT) {
            break;
        }
        (members, shape) = (grown, refit);
        if stable {
            break;
        }
    }
    Some((members, shape))
}

/// The more complex type (fitted to `members`) whose consensus is largest, if it exceeds the
/// part by [`UPGRADE_GAIN`].
pub(super) fn upgrade(
    region: &Region,
    free: &[bool],
    members: &[u32],
    shape: &Shape,
    noise: &Noise,
) -> Option<(Shape, Vec<u32>)> {
    let data = FitData::new(region, members, noise)?;
    let simplest = shape.kind().parameter_count();
    let mut fits: Vec<(PrimitiveType, Fit)> = Vec::new();
    let mut best: Option<(Shape, Vec<u32>)> = None;
    for kind in PrimitiveType::FITTED.into_iter().filter(|k| k.parameter_count() > simplest) {
        let Some(fit) = data.fit(kind, &[*shape], &fits) else {
            continue;
        };
        fits.push((kind, fit));
        let reached = consensus(region, free, members, &fit.shape, noise);
        if best.as_ref().map_or(true, |(_, b)| reached.len() > b.len()) {
            best = Some((fit.shape, reached));
        }
    }
    let wanted = (members.len() as f64 * UPGRADE_GAIN) as usize;
    best.filter(|(_, reached)| reached.len() > wanted)
}
