//! Coplanar merges of the hand-back (beyond the paper's Section 4.1.2): pieces of one plane cut
//! apart by the edge response of a feature between them are joined again. An island cut off a
//! planar region joins it ([`merge_coplanar_islands`]); sibling regions of one recursion node
//! and one homogeneous interval that became adjacent in the hand-back are merged
//! ([`merge_coplanar_siblings`]). A piece is planar when the mean of its unit face normals is
//! at least the smooth cosine long.

use super::recursion::Interval;
use super::result::Partition;
use super::surface::Surface;
use crate::mesh::vec3::{add, dot, norm, normalized};
use crate::Vec3;

/// Largest angle between the mean normals of two planar pieces merged as one plane.
const COPLANAR_ANGLE_DEGREES: f64 = 5.0;

/// Largest share of sharp edges on the border of two pieces merged as one primitive.
const MAX_SHARP_BORDER_SHARE: f64 = 0.25;

/// The mean unit normal of each of the `count` labels when the label is planar (the mean of
/// its finite face normals at least `smooth_cos` long), else `None`.
fn planar_normals(
    normals: &[Vec3],
    labels: &[i32],
    count: usize,
    smooth_cos: f64,
) -> Vec<Option<Vec3>> {
    let mut sums = vec![[0.0; 3]; count];
    let mut totals = vec![0.0; count];
    for (f, &label) in labels.iter().enumerate() {
        if label >= 0 && normals[f].iter().all(|c| c.is_finite()) {
            sums[label as usize] = add(sums[label as usize], normals[f]);
            totals[label as usize] += 1.0;
        }
    }
    (0..count)
        .map(|r| {
            let planar = totals[r] > 0.0 && norm(sums[r]) / totals[r] >= smooth_cos;
            planar.then(|| normalized(sums[r])).flatten()
        })
        .collect()
}

/// An island (labels `first..end`) that is planar and lies in the plane of a planar
/// neighbouring region (labels below `first`; mean normals within the tight smooth angle) is a
/// band of that plane cut off by an edge response, not a primitive: it joins the region.
/// Islands are relabelled to stay consecutive. Returns the number of islands kept.
pub(super) fn merge_coplanar_islands(
    surface: &Surface,
    labels: &mut [i32],
    (first, end): (u32, u32),
) -> u32 {
    if end == first {
        return 0;
    }
    let (count, smooth_cos) = (end as usize, surface.tight_cos);
    let mean = planar_normals(&surface.face_normals, labels, count, smooth_cos);
    let mut target: Vec<i32> = (0..count as i32).collect();
    for (island, region) in island_neighbours(surface, labels, first) {
        let (i, r) = (island as usize, region as usize);
        if target[i] != i as i32 {
            continue;
        }
        if let (Some(a), Some(b)) = (mean[i], mean[r]) {
            if dot(a, b) >= smooth_cos {
                target[i] = region as i32;
            }
        }
    }
    let mut kept = 0u32;
    for (i, t) in target.iter_mut().enumerate().skip(first as usize) {
        if *t == i as i32 {
            *t = (first + kept) as i32;
            kept += 1;
        }
    }
    for label in labels.iter_mut().filter(|l| **l >= first as i32) {
        *label = target[*label as usize];
    }
    kept
}

/// (island, region) for every island label (at least `first`) adjacent to a region label
/// (below `first`), ascending, once each.
fn island_neighbours(surface: &Surface, labels: &[i32], first: u32) -> Vec<(u32, u32)> {
    let mut pairs: Vec<(u32, u32)> = Vec::new();
    for (f, &label) in labels.iter().enumerate() {
        if label < first as i32 {
            continue;
        }
        for &g in surface.topology.face_neighbors.row(f) {
            let other = labels[g as usize];
            if other >= 0 && other < first as i32 {
                pairs.push((label as u32, other as u32));
            }
        }
    }
    pairs.sort_unstable();
    pairs.dedup();
    pairs
}

/// Regions found in the same homogeneous interval of the same recursion node (`siblings`:
/// parent node and interval of each region, `None` for regions made after the recursion) that
/// became adjacent when the edge faces were handed back, whose border is smooth (at most
/// [`MAX_SHARP_BORDER_SHARE`] sharp) and whose mean normals agree within
/// [`COPLANAR_ANGLE_DEGREES`] (each planar) are pieces of one plane cut apart by the edge
/// response of a feature between them (a row of holes): merged. Labels are renumbered in order
/// of their smallest member, the partition's columns regrouped.
pub(super) fn merge_coplanar_siblings(
    surface: &Surface,
    partition: &mut Partition,
    siblings: &[Option<(usize, Interval)>],
) {
    let count = siblings.len();
    let smooth_cos = surface.smooth_cos;
    let plane_normal = planar_normals(&surface.face_normals, &partition.labels, count, smooth_cos);
    let coplanar_cos = COPLANAR_ANGLE_DEGREES.to_radians().cos();
    let mut root: Vec<usize> = (0..count).collect();
    let border = border_edges(surface, &partition.labels);
    for pair in border.chunk_by(|x, y| (x.0, x.1) == (y.0, y.1)) {
        let (a, b) = (pair[0].0 as usize, pair[0].1 as usize);
        let sharp = pair.iter().filter(|e| e.2).count();
        let same_parent = match (siblings[a], siblings[b]) {
            (Some((pa, ia)), Some((pb, ib))) => pa == pb && ia == ib,
            _ => false,
        };
        let coplanar = match (plane_normal[a], plane_normal[b]) {
            (Some(na), Some(nb)) => dot(na, nb) >= coplanar_cos,
            _ => false,
        };
        if same_parent && coplanar && (sharp as f64) <= MAX_SHARP_BORDER_SHARE * pair.len() as f64 {
            let (ra, rb) = (find(&mut root, a), find(&mut root, b));
            let (low, high) = (ra.min(rb), ra.max(rb));
            root[high] = low;
        }
    }
    let groups = relabel_by_root(&mut root, &mut partition.labels);
    partition.regroup(&groups);
}

/// (a, b, sharp) for every edge between faces of labels a < b, sorted.
fn border_edges(surface: &Surface, labels: &[i32]) -> Vec<(u32, u32, bool)> {
    let mut border: Vec<(u32, u32, bool)> = Vec::new();
    for (f, &a) in labels.iter().enumerate() {
        for &g in surface.topology.face_neighbors.row(f) {
            let b = labels[g as usize];
            if a >= 0 && b > a {
                let sharp = surface.normal_cosine(f, g as usize) < surface.smooth_cos;
                border.push((a as u32, b as u32, sharp));
            }
        }
    }
    border.sort_unstable();
    border
}

/// Union-find root of `r`, with path halving.
fn find(root: &mut [usize], mut r: usize) -> usize {
    while root[r] != r {
        root[r] = root[root[r]];
        r = root[r];
    }
    r
}

/// One new label per union-find set, in order of their smallest member; `labels` rewritten.
/// Returns the old labels of each new one.
fn relabel_by_root(root: &mut [usize], labels: &mut [i32]) -> Vec<Vec<usize>> {
    let count = root.len();
    let mut new_label = vec![usize::MAX; count];
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for r in 0..count {
        let top = find(root, r);
        if new_label[top] == usize::MAX {
            new_label[top] = groups.len();
            groups.push(Vec::new());
        }
        new_label[r] = new_label[top];
        groups[new_label[r]].push(r);
    }
    for label in labels.iter_mut().filter(|l| **l >= 0) {
        *label = new_label[*label as usize] as i32;
    }
    groups
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn planar_normals_need_a_mean_normal_at_least_the_smooth_cosine_long() {
        let s = std::f64::consts::FRAC_1_SQRT_2;
        // Label 0: two faces 90 degrees apart (mean length 0.71); label 1: two equal faces.
        let normals = [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
        let labels = [0, 0, 1, 1];
        let mean = planar_normals(&normals, &labels, 2, 0.9);
        assert_eq!(mean[0], None);
        assert_eq!(mean[1], Some([1.0, 0.0, 0.0]));
        let loose = planar_normals(&normals, &labels, 2, 0.7);
        let expected = [s, 0.0, s];
        assert!(loose[0].unwrap().iter().zip(expected).all(|(a, b)| (a - b).abs() < 1e-12));
    }

    #[test]
    fn sets_are_numbered_by_their_smallest_member() {
        // Sets {0, 2}, {1}, {3, 4} with roots 2, 1, 3.
        let mut root = vec![2, 1, 2, 3, 3];
        let mut labels = vec![4, 3, 2, 1, 0, -1];
        let groups = relabel_by_root(&mut root, &mut labels);
        assert_eq!(groups, vec![vec![0, 2], vec![1], vec![3, 4]]);
        assert_eq!(labels, vec![2, 2, 0, 1, 0, -1]);
    }
}
