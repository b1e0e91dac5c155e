//! Crease split (beyond the paper, for Section 4.1.3's recursion on sparse CAD tessellations,
//! whose vertices all lie on creases so that no histogram valley separates their faces): where
//! neither curvature splits a node (or the node is too small for a histogram) and more than 2%
//! of its inner edges are creases, the node is split into its crease-bounded patches of any
//! size. After the hand-back, regions below such a split are cut along creases again: the
//! hand-back may have carried edge faces of a patch's histogram split across a crease.

use super::recursion::{Child, Interval, State, NO_COMPONENT};
use super::regions::flood_fill;
use super::result::{NodeOutcome, Partition, TreeNode};
use super::surface::Surface;

impl State<'_> {
    /// Where the histogram does not split a node: its crease-bounded patches (faces connected
    /// across edges below the crease angle) as children, each keeping the node's interval,
    /// when there are at least two and the node holds creases (with `crease_split`). Marks the
    /// node split along creases. Empty otherwise.
    pub(super) fn crease_children(
        &mut self,
        faces: &[u32],
        stamp: u32,
        interval: Interval,
        node: &mut TreeNode,
    ) -> Vec<Child> {
        if !self.options.crease_split {
            return Vec::new();
        }
        let patches = self.crease_patches(faces, stamp);
        // A smooth node (a core with at most the share of sharp edges a real region may hold)
        // is not cut: its sharp edges are noise, and the loops they close are specks.
        let in_node = |g: usize| self.face_node[g] == stamp;
        if patches.len() < 2 || !self.holds_crease(faces, in_node, self.surface.crease_cos) {
            return Vec::new();
        }
        node.creases = true;
        node.outcome = NodeOutcome::Split;
        node.candidates = patches.len();
        node.real_regions = patches.len();
        node.edge_faces = 0;
        patches.into_iter().map(|p| (p, interval)).collect()
    }

    /// The node's faces connected across edges at most the crease angle, each patch in
    /// ascending face order, patches in order of their first face in `faces`.
    fn crease_patches(&mut self, faces: &[u32], stamp: u32) -> Vec<Vec<u32>> {
        let surface = self.surface;
        let adjacency = &surface.topology.face_neighbors;
        for &f in faces {
            self.face_component[f as usize] = NO_COMPONENT;
        }
        let mut patches: Vec<Vec<u32>> = Vec::new();
        for &seed in faces {
            if self.face_component[seed as usize] != NO_COMPONENT {
                continue;
            }
            let id = patches.len() as u32;
            self.face_component[seed as usize] = id;
            let mut members = vec![seed];
            flood_fill(adjacency, &mut members, |f, g| {
                let joins = self.face_node[g] == stamp
                    && self.face_component[g] == NO_COMPONENT
                    && not_a_crease(surface, f, g);
                if joins {
                    self.face_component[g] = id;
                }
                joins
            });
            members.sort_unstable();
            patches.push(members);
        }
        patches
    }
}

/// The edge between faces `f` and `g` is at most the crease angle (false if a normal is NaN).
fn not_a_crease(surface: &Surface, f: usize, g: usize) -> bool {
    surface.normal_cosine(f, g).partial_cmp(&surface.crease_cos) != Some(std::cmp::Ordering::Less)
}

/// Which regions of `nodes` (their recursion leaves) lie below a crease split.
pub(super) fn below_crease_split(tree: &[TreeNode], nodes: &[Option<usize>]) -> Vec<bool> {
    nodes
        .iter()
        .map(|node| {
            let mut at = *node;
            while let Some(n) = at {
                if tree[n].creases {
                    return true;
                }
                at = tree[n].parent;
            }
            false
        })
        .collect()
}

/// The regions with a `smallest_piece` cut along the creases inside them (faces of one label
/// connected across edges at most the crease angle, as [`State::crease_children`] cuts a
/// node): the largest piece (ties: the one with the smallest face) keeps the label, and so do
/// pieces of fewer faces than the region's `smallest_piece`; the others become new regions in
/// order of their smallest face, with the value of the region they were cut from. Regions
/// whose `smallest_piece` is `None` are left alone.
pub(super) fn split_regions_along_creases(
    surface: &Surface,
    partition: &mut Partition,
    smallest_piece: &[Option<usize>],
) {
    let labels = &mut partition.labels;
    let (piece, pieces) = crease_pieces(surface, labels, smallest_piece);
    let count = smallest_piece.len();
    let mut keeper: Vec<Option<usize>> = vec![None; count];
    for (id, &(label, size)) in pieces.iter().enumerate() {
        let best = &mut keeper[label as usize];
        if best.map_or(true, |b| size > pieces[b].1) {
            *best = Some(id);
        }
    }
    let mut new_label = vec![-1i32; pieces.len()];
    let mut origin = Vec::new();
    for (id, &(label, size)) in pieces.iter().enumerate() {
        let small = smallest_piece[label as usize].is_some_and(|least| size < least);
        new_label[id] = if keeper[label as usize] == Some(id) || small {
            label
        } else {
            origin.push(label as usize);
            (count + origin.len() - 1) as i32
        };
    }
    for (label, &p) in labels.iter_mut().zip(&piece) {
        if p != u32::MAX {
            *label = new_label[p as usize];
        }
    }
    for old in origin {
        partition.push_region(partition.values[old]);
    }
}

/// The crease-bounded pieces of the regions to cut: the piece of each face (`u32::MAX` for
/// faces of other regions) and (label, size) of each piece, numbered in order of their first
/// face.
fn crease_pieces(
    surface: &Surface,
    labels: &[i32],
    smallest_piece: &[Option<usize>],
) -> (Vec<u32>, Vec<(i32, usize)>) {
    let adjacency = &surface.topology.face_neighbors;
    let mut piece = vec![u32::MAX; labels.len()];
    let mut pieces: Vec<(i32, usize)> = Vec::new();
    let mut members = Vec::new();
    for seed in 0..labels.len() {
        if labels[seed] < 0
            || smallest_piece[labels[seed] as usize].is_none()
            || piece[seed] != u32::MAX
        {
            continue;
        }
        let id = pieces.len() as u32;
        piece[seed] = id;
        members.clear();
        members.push(seed as u32);
        flood_fill(adjacency, &mut members, |f, g| {
            let joins =
                piece[g] == u32::MAX && labels[g] == labels[f] && not_a_crease(surface, f, g);
            if joins {
                piece[g] = id;
            }
            joins
        });
        pieces.push((labels[seed], members.len()));
    }
    (piece, pieces)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::segmentation::surface::tests::hinge;
    use crate::topology::Topology;

    fn hinge_partition(degrees: f64, split: bool) -> Vec<i32> {
        hinge_cut(degrees, split.then_some(1))
    }

    fn hinge_cut(degrees: f64, smallest_piece: Option<usize>) -> Vec<i32> {
        let mesh = hinge(degrees);
        let topology = Topology::build(&mesh);
        let surface = Surface::measure(&mesh, &topology, &[0.0; 4]);
        let mut partition =
            Partition { labels: vec![0, 0], values: vec![0.5], cores: vec![2], nodes: vec![None] };
        split_regions_along_creases(&surface, &mut partition, &[smallest_piece]);
        assert_eq!(partition.values.len(), *partition.labels.iter().max().unwrap() as usize + 1);
        partition.labels
    }

    #[test]
    fn a_flagged_region_is_cut_at_a_crease_and_the_new_piece_keeps_its_value() {
        // 90 degrees is above the crease angle (at most 80 degrees).
        assert_eq!(hinge_partition(90.0, true), vec![0, 1]);
        assert_eq!(hinge_partition(90.0, false), vec![0, 0]);
        // 10 degrees on a two-face mesh: crease angle 20 + 8 x 10 = 100 -> 80 degrees.
        assert_eq!(hinge_partition(10.0, true), vec![0, 0]);
    }

    #[test]
    fn pieces_under_the_smallest_size_keep_the_label() {
        assert_eq!(hinge_cut(90.0, Some(1)), vec![0, 1]);
        assert_eq!(hinge_cut(90.0, Some(2)), vec![0, 0]);
    }

    #[test]
    fn regions_below_a_crease_split_node_are_flagged() {
        let mut tree: Vec<TreeNode> = (0..3).map(|i| TreeNode::new(i, None, 0, 1, 1)).collect();
        tree[1].parent = Some(0);
        tree[2].parent = Some(1);
        tree[1].creases = true;
        let flagged = below_crease_split(&tree, &[Some(2), Some(0), None, Some(1)]);
        assert_eq!(flagged, vec![true, false, false, true]);
    }
}
