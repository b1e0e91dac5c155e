//! Step 3, clean-up: adjacent parts that one primitive explains are merged, every part is
//! connected, parts under [`super::MIN_PART_FACES`] join the neighbour they share most edges with.

use super::fit::fit_members;
use super::noise::Noise;
use super::region::{flood, Region};
use super::verdict::fits_as_one;
use super::MIN_PART_FACES;
use crate::fitting::Shape;

/// Merges adjacent parts whose union one primitive explains ([`fits_as_one`]), the pair
/// sharing most edges first, until no pair merges; the merged primitives are refitted and the
/// unused ones dropped (labels renumbered). Returns whether anything merged.
pub(super) fn merge_parts(
    region: &Region,
    labels: &mut [usize],
    shapes: &mut Vec<Shape>,
    noise: &Noise,
) -> bool {
    let mut merged = false;
    'search: loop {
        for (a, b) in adjacent_pairs(region, labels, shapes.len()) {
            let union: Vec<u32> = (0..region.len() as u32)
                .filter(|&f| labels[f as usize] == a || labels[f as usize] == b)
                .collect();
            let Some(shape) = fit_members(region, &union, &[shapes[a], shapes[b]], noise) else {
                continue;
            };
            if fits_as_one(region, &union, &shape, noise) {
                union.iter().for_each(|&f| labels[f as usize] = a);
                shapes[a] = shape;
                merged = true;
                continue 'search;
            }
        }
        break;
    }
    if merged {
        let mut used: Vec<usize> = labels.to_vec();
        used.sort_unstable();
        used.dedup();
        *shapes = used.iter().map(|&l| shapes[l]).collect();
        labels.iter_mut().for_each(|l| *l = used.binary_search(l).unwrap_or(0));
    }
    merged
}

/// Pairs of labels (a < b) sharing face edges, most shared edges first.
pub(super) fn adjacent_pairs(region: &Region, labels: &[usize], k: usize) -> Vec<(usize, usize)> {
    let mut shared = vec![0usize; k * k];
    for f in 0..region.len() {
        for &g in region.neighbors(f) {
            let (a, b) = (labels[f], labels[g as usize]);
            if a < b {
                shared[a * k + b] += 1;
            }
        }
    }
    let mut pairs: Vec<(usize, usize, usize)> =
        (0..k * k).filter(|&i| shared[i] > 0).map(|i| (shared[i], i / k, i % k)).collect();
    pairs.sort_by(|x, y| y.0.cmp(&x.0).then((x.1, x.2).cmp(&(y.1, y.2))));
    pairs.into_iter().map(|(_, a, b)| (a, b)).collect()
}

/// Connected components of equal labels; components under [`MIN_PART_FACES`] take the label
/// of the neighbouring component they share most edges with (a few passes). Returns the
/// components as local face lists; `labels` is updated.
pub(super) fn connected_parts(region: &Region, labels: &mut [usize]) -> Vec<Vec<u32>> {
    for _ in 0..4 {
        let (component, parts) = components(region, labels);
        let mut changed = false;
        for part in parts.iter().filter(|p| p.len() < MIN_PART_FACES) {
            if let Some(label) = dominant_neighbour_label(region, part, &component, labels) {
                part.iter().for_each(|&f| labels[f as usize] = label);
                changed = true;
            }
        }
        if !changed {
            return parts;
        }
    }
    components(region, labels).1
}

/// Component id per face and the components (faces ascending, components by first face).
pub(super) fn components(region: &Region, labels: &[usize]) -> (Vec<usize>, Vec<Vec<u32>>) {
    let mut component = vec![usize::MAX; region.len()];
    let mut parts: Vec<Vec<u32>> = Vec::new();
    let everywhere = vec![true; region.len()];
    for start in 0..region.len() {
        if component[start] != usize::MAX {
            continue;
        }
        let label = labels[start];
        let part = flood(region, &everywhere, &[start as u32], usize::MAX, |g| {
            labels[g] == label && component[g] == usize::MAX
        });
        for &f in &part {
            component[f as usize] = parts.len();
        }
        parts.push(part);
    }
    (component, parts)
}

/// Label of the other component sharing most edges with `part` (ties: smaller label).
pub(super) fn dominant_neighbour_label(
    region: &Region,
    part: &[u32],
    component: &[usize],
    labels: &[usize],
) -> Option<usize> {
    let own = component[part[0] as usize];
    let mut counts: Vec<(usize, usize)> = Vec::new();
    for &f in part {
        for &g in region.neighbors(f as usize) {
            if component[g as usize] != own {
                let label = labels[g as usize];
                match counts.iter_mut().find(|(l, _)| *l == label) {
                    Some(entry) => entry.1 += 1,
                    None => counts.push((label, 1)),
                }
            }
        }
    }
    counts.into_iter().max_by(|a, b| a.1.cmp(&b.1).then(b.0.cmp(&a.0))).map(|(l, _)| l)
}
