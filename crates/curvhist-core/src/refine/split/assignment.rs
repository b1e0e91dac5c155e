//! Step 2, assignment (a Lloyd iteration as in Variational Shape Approximation): least energy
//! per face plus a Potts smoothness term by iterated conditional modes, primitives refitted.

use super::fit::refit_same_type;
use super::noise::Noise;
use super::region::Region;
use super::residual::{Residual, Surface};
use super::{ASSIGN_ROUNDS, ICM_SWEEPS, SEED_PATCH_FACES, SMOOTHNESS};
use crate::fitting::Shape;

/// Faces assigned to the primitives (least energy plus smoothness), primitives refitted on
/// their faces, twice. Returns the label (index into `shapes`) of every face.
pub(super) fn assign(region: &Region, shapes: &mut [Shape], noise: &Noise) -> Vec<usize> {
    let mut labels = vec![0usize; region.len()];
    for round in 0..ASSIGN_ROUNDS {
        let energy = energies(region, shapes, noise);
        labels = smooth(region, &energy, shapes.len());
        if round + 1 == ASSIGN_ROUNDS {
            break;
        }
        for (k, shape) in shapes.iter_mut().enumerate() {
            let members: Vec<u32> =
                (0..region.len() as u32).filter(|&f| labels[f as usize] == k).collect();
            if members.len() >= SEED_PATCH_FACES {
                *shape = refit_same_type(region, &members, *shape, noise);
            }
        }
    }
    labels
}

/// Energy of every face under every primitive, row-major (face, primitive).
pub(super) fn energies(region: &Region, shapes: &[Shape], noise: &Noise) -> Vec<f64> {
    let surfaces: Vec<Surface> = shapes.iter().map(Surface::new).collect();
    let mut energy = Vec::with_capacity(region.len() * shapes.len());
    for f in 0..region.len() {
        energy.extend(surfaces.iter().map(|s| Residual::of(region, f, s).energy(noise)));
    }
    energy
}

/// Least-energy labels, then iterated conditional modes with a Potts smoothness term (each
/// face in index order takes the label minimising its energy plus [`SMOOTHNESS`] per
/// neighbour labelled otherwise).
pub(super) fn smooth(region: &Region, energy: &[f64], k: usize) -> Vec<usize> {
    let argmin = |costs: &mut dyn Iterator<Item = (usize, f64)>| {
        costs.fold((0usize, f64::INFINITY), |best, (l, c)| if c < best.1 { (l, c) } else { best }).0
    };
    let mut labels: Vec<usize> = (0..region.len())
        .map(|f| argmin(&mut energy[f * k..(f + 1) * k].iter().copied().enumerate()))
        .collect();
    for _ in 0..ICM_SWEEPS {
        let mut changed = false;
        for f in 0..region.len() {
            let neighbours = region.neighbors(f);
            let cost = |l: usize| {
                let others = neighbours.iter().filter(|&&g| labels[g as usize] != l).count();
                energy[f * k + l] + SMOOTHNESS * others as f64
            };
            let best = argmin(&mut (0..k).map(|l| (l, cost(l))));
            if best != labels[f] {
                labels[f] = best;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    labels
}
