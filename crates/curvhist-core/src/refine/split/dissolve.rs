//! Dissolving regions that their neighbours' primitives explain (the label cost of PEARL,
//! Isack and Boykov 2012: a model whose points other models explain as well is dropped).
//!
//! At high noise the scale rule widens the curvature to several rings, and the histogram
//! segmentation turns the blurred band along a tangent or shallow boundary (cylinder to cone,
//! plane to chamfer) into a region of its own. A torus or a large cylinder fits such a band
//! within the noise, so it passes the fit test and is never split, yet about half its area
//! belongs to each neighbour. The boundary step cannot remove it either: face by face, the
//! band's own primitive explains its faces at least as well as a neighbour's.
//!
//! The decision is per region. Every face of a candidate region goes to the neighbouring
//! primitive nearest to its corners; the region dissolves when its vertices, each under the
//! primitive of its face's neighbour, pass the merge's part test ([`part_ratio`]: chi-square
//! with all n residuals as degrees of freedom, since those primitives were fitted elsewhere)
//! and each neighbour's share passes the face-normal test ([`tilted_area_ratio`]). Then the
//! neighbours explain the band within the noise without its primitive's parameters, which is
//! the simpler model. A true narrow feature (a chamfer of a few faces at noise 0.15) lies
//! several sigmas off both neighbours and stays.
//!
//! Candidates are taken smallest first; a region that has received faces is not dissolved
//! later, and a dissolved region receives none (its verdict was computed against the
//! neighbours as they were). Verdicts are computed in parallel, applied in a fixed order:
//! the result does not depend on the thread count.

use std::collections::BTreeSet;

use rayon::prelude::*;

use crate::fitting::Prepared;
use crate::refine::merge::region_neighbours;
use crate::refine::verify::{part_ratio, tilted_area_ratio, NoiseModel, RegionResiduals};
use crate::refine::{Context, FittedRegion};

/// Regions dissolved into their neighbours; `face_label` and `regions` follow (dissolved
/// regions are left empty, the receiving ones refitted). Returns the number dissolved.
pub fn dissolve_explained(
    ctx: &Context<'_>,
    noise: &NoiseModel,
    regions: &mut [FittedRegion],
    face_label: &mut [u32],
) -> usize {
    let mut total = 0;
    for _ in 0..DISSOLVE_ROUNDS {
        let count = dissolve_round(ctx, noise, regions, face_label);
        total += count;
        if count == 0 {
            break;
        }
    }
    total
}

/// Rounds of [`dissolve_round`] at most (a region that received faces in one round may
/// dissolve in the next, against its refitted neighbours).
const DISSOLVE_ROUNDS: usize = 4;

/// One round: verdicts against the regions as they are, applied smallest first.
fn dissolve_round(
    ctx: &Context<'_>,
    noise: &NoiseModel,
    regions: &mut [FittedRegion],
    face_label: &mut [u32],
) -> usize {
    let neighbours = region_neighbours(ctx.topology, face_label, regions.len());
    let verdicts: Vec<Option<Vec<(u32, u32)>>> = (0..regions.len())
        .into_par_iter()
        .map(|r| explained_by_neighbours(ctx, noise, regions, &neighbours[r], r))
        .collect();
    let mut order: Vec<usize> = (0..regions.len()).filter(|&r| verdicts[r].is_some()).collect();
    order.sort_by_key(|&r| (regions[r].faces.len(), r));
    let (mut received, mut dissolved) = (vec![false; regions.len()], vec![false; regions.len()]);
    let mut count = 0;
    for r in order {
        let Some(moves) = &verdicts[r] else { continue };
        if received[r] || moves.iter().any(|&(_, to)| dissolved[to as usize]) {
            continue;
        }
        for &(f, to) in moves {
            face_label[f as usize] = to;
            received[to as usize] = true;
        }
        dissolved[r] = true;
        regions[r] = FittedRegion::empty();
        count += 1;
    }
    if count > 0 {
        ctx.refit_changed(noise, regions, face_label);
    }
    count
}

/// The moves (face, neighbour label) that dissolve region `r`, when its neighbours' passing
/// primitives explain it (see the module documentation); `None` otherwise. Only regions
/// smaller than each neighbour they would give faces to are candidates (a band is narrower
/// than the faces it separates).
fn explained_by_neighbours(
    ctx: &Context<'_>,
    noise: &NoiseModel,
    regions: &[FittedRegion],
    neighbours: &BTreeSet<u32>,
    r: usize,
) -> Option<Vec<(u32, u32)>> {
    let region = &regions[r];
    if region.faces.is_empty() || region.shape.is_none() {
        return None;
    }
    let targets: Vec<(u32, Prepared)> = neighbours
        .iter()
        .filter(|&&n| {
            let other = &regions[n as usize];
            other.passes() && other.faces.len() > region.faces.len()
        })
        .map(|&n| (n, regions[n as usize].shape.expect("passing regions have a shape").prepared()))
        .collect();
    if targets.is_empty() {
        return None;
    }
    let (points, mesh_faces) = (ctx.mesh.vertices(), ctx.mesh.faces());
    let moves: Vec<(u32, u32)> = region
        .faces
        .iter()
        .map(|&f| {
            let corners = mesh_faces[f as usize].map(|v| points[v as usize]);
            let cost = |p: &Prepared| corners.iter().map(|&c| p.distance(c).powi(2)).sum::<f64>();
            let best = targets
                .iter()
                .map(|(n, p)| (cost(p), *n))
                .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
                .expect("a target");
            (f, best.1)
        })
        .collect();
    let residuals = vertex_residuals(ctx, region, &moves, &targets);
    if part_ratio(&residuals, noise) > 1.0 {
        return None;
    }
    for (n, _) in &targets {
        let faces: Vec<u32> = moves.iter().filter(|m| m.1 == *n).map(|m| m.0).collect();
        let shape = regions[*n as usize].shape.expect("passing regions have a shape");
        if !faces.is_empty() && tilted_area_ratio(ctx, &shape, &faces, noise) > 1.0 {
            return None;
        }
    }
    Some(moves)
}

/// Residual of each vertex of `region` under the primitive its faces move to (the smaller
/// distance when its faces move to different neighbours).
fn vertex_residuals(
    ctx: &Context<'_>,
    region: &FittedRegion,
    moves: &[(u32, u32)],
    targets: &[(u32, Prepared)],
) -> RegionResiduals {
    let (points, mesh_faces) = (ctx.mesh.vertices(), ctx.mesh.faces());
    let mut residual = vec![f64::INFINITY; region.vertices.len()];
    for &(f, to) in moves {
        let prepared = &targets.iter().find(|t| t.0 == to).expect("a target").1;
        for v in mesh_faces[f as usize] {
            if let Ok(i) = region.vertices.binary_search(&v) {
                let d = prepared.distance(points[v as usize]);
                if d.abs() < residual[i].abs() {
                    residual[i] = d;
                }
            }
        }
    }
    RegionResiduals { residuals: residual, lag_product: 0.0, edges: 0 }
}
