//! Recursion (Section 4.1.3): the mesh is segmented, then each real region again with its own
//! histogram, until a submesh gives one region. Where the segmentation curvature does not split
//! a node, the secondary curvature is tried; where neither does, the crease split
//! ([`super::crease_split`]). Curvature is computed once on the whole mesh and reused (the
//! submeshes' cores are away from their borders, where a recomputation would differ).
//! `max_depth` is a safeguard. The subtrees of the root's children run in parallel, one loop a
//! worker with its own scratch taking children from a queue, joined in child order: the tree
//! does not depend on the thread count.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use rayon::prelude::*;

use super::options::SegmentationOptions;
use super::regions::DEFAULT_EROSION;
use super::result::{NodeOutcome, TreeNode};
use super::surface::Surface;

/// A homogeneous interval (lo, hi] of the segmentation curvature.
pub(super) type Interval = (f64, f64);

/// A child of a split: its faces and the interval they were classified in.
pub(super) type Child = (Vec<u32>, Interval);

/// Class of a vertex or face outside every homogeneous interval.
pub(super) const EDGE: u16 = u16::MAX;
/// Component id of a face in no candidate region.
pub(super) const NO_COMPONENT: u32 = u32::MAX;

/// What the recursion hands on: the tree, and its leaves (the regions before the hand-back).
pub(super) struct Leaves {
    pub tree: Vec<TreeNode>,
    /// Leaf region of each face (`NO_COMPONENT` = edge face).
    pub face_region: Vec<u32>,
    /// Faces of each leaf region, in label order.
    pub faces: Vec<Vec<u32>>,
    /// The homogeneous interval each leaf's faces were classified in.
    pub intervals: Vec<Interval>,
    /// Seconds of the root node's analysis (the speed bench's share).
    pub root_seconds: super::Lap,
}

/// Scratch of the recursion: per-face and per-vertex arrays reused by every node.
pub(super) struct State<'a> {
    pub surface: &'a Surface<'a>,
    pub values: &'a [f64],
    pub secondary: Option<&'a [f64]>,
    pub options: &'a SegmentationOptions,
    pub erosion: usize,
    /// Stamp of the node a face currently belongs to (for in-node adjacency tests).
    pub face_node: Vec<u32>,
    pub face_class: Vec<u16>,
    pub face_component: Vec<u32>,
    pub face_depth: Vec<u16>,
    pub vertex_stamp: Vec<u32>,
    pub vertex_class: Vec<u16>,
    /// Stamp of the next node analysed with this scratch (unique per scratch).
    next_stamp: u32,
}

/// The nodes (pre-order, local ids: the subtree's root is 0 and has no parent) and the leaves
/// (faces, interval, local node id, in pre-order) of one subtree of the recursion.
struct Subtree {
    nodes: Vec<TreeNode>,
    leaves: Vec<(Vec<u32>, Interval, usize)>,
}

/// The whole recursion from the root (all faces): node ids and region labels follow the tree's
/// pre-order.
pub(super) fn recurse<'a>(
    surface: &'a Surface<'a>,
    values: &'a [f64],
    secondary: Option<&'a [f64]>,
    options: &'a SegmentationOptions,
) -> Leaves {
    let mut state = State::new(surface, values, secondary, options);
    let face_count = surface.mesh.face_count();
    let mut leaves = Leaves {
        tree: Vec::new(),
        face_region: vec![NO_COMPONENT; face_count],
        faces: Vec::new(),
        intervals: Vec::new(),
        root_seconds: super::Lap::default(),
    };
    let everything = (f64::NEG_INFINITY, f64::INFINITY);
    let mut clock = super::Laps::start();
    let all: Vec<u32> = (0..face_count as u32).collect();
    let (root, children) = state.analyse_node(0, &all, None, 0, everything);
    leaves.root_seconds = clock.lap();
    leaves.tree.push(root);
    if children.is_empty() {
        leaves.add(all, everything, 0);
    } else {
        leaves.attach_children(state.into_children_subtrees(children));
    }
    leaves
}

impl Leaves {
    fn add(&mut self, faces: Vec<u32>, interval: Interval, node: usize) {
        let label = self.faces.len() as u32;
        for &f in &faces {
            self.face_region[f as usize] = label;
        }
        self.tree[node].region = Some(label);
        self.faces.push(faces);
        self.intervals.push(interval);
    }

    /// The subtrees of the root's children appended to the tree in child order, their leaves
    /// labelled in pre-order.
    fn attach_children(&mut self, subtrees: Vec<Subtree>) {
        for subtree in subtrees {
            let base = self.tree.len();
            self.tree[0].children.push(base);
            for mut node in subtree.nodes {
                node.id += base;
                node.parent = Some(node.parent.map_or(0, |p| p + base));
                node.children.iter_mut().for_each(|c| *c += base);
                self.tree.push(node);
            }
            for (faces, interval, node) in subtree.leaves {
                self.add(faces, interval, node + base);
            }
        }
    }
}

impl<'a> State<'a> {
    fn new(
        surface: &'a Surface<'a>,
        values: &'a [f64],
        secondary: Option<&'a [f64]>,
        options: &'a SegmentationOptions,
    ) -> Self {
        let (f, v) = (surface.mesh.face_count(), surface.mesh.vertex_count());
        State {
            surface,
            values,
            secondary,
            options,
            erosion: options.erosion.unwrap_or(DEFAULT_EROSION),
            face_node: vec![0; f],
            face_class: vec![EDGE; f],
            face_component: vec![NO_COMPONENT; f],
            face_depth: vec![0; f],
            vertex_stamp: vec![u32::MAX; v],
            vertex_class: vec![EDGE; v],
            next_stamp: 1,
        }
    }

    /// The children's subtrees, in child order, computed in parallel by one loop a worker,
    /// each with its own scratch (this one for the first), taking the next child from a shared
    /// queue, largest first, so that no core idles while children are left whatever their
    /// sizes, and no more scratches are held than there are workers (a node's result does not
    /// depend on what a scratch held before: every array is set for the node's faces and
    /// vertices before it is read, and each scratch's stamps are its own).
    fn into_children_subtrees(self, children: Vec<Child>) -> Vec<Subtree> {
        let (surface, values, secondary, options) =
            (self.surface, self.values, self.secondary, self.options);
        let mut order: Vec<usize> = (0..children.len()).collect();
        order.sort_by_key(|&c| std::cmp::Reverse(children[c].0.len()));
        let count = children.len();
        let queue: Vec<Mutex<Option<Child>>> =
            children.into_iter().map(|c| Mutex::new(Some(c))).collect();
        let next = AtomicUsize::new(0);
        let workers = rayon::current_num_threads().clamp(1, count.max(1));
        let mut scratches: Vec<Option<State<'a>>> = vec![Some(self)];
        scratches.resize_with(workers, || None);
        let done: Vec<Vec<(usize, Subtree)>> = scratches
            .into_par_iter()
            .map(|scratch| {
                let mut state =
                    scratch.unwrap_or_else(|| State::new(surface, values, secondary, options));
                let mut finished = Vec::new();
                while let Some(&c) = order.get(next.fetch_add(1, Ordering::Relaxed)) {
                    let child = queue[c].lock().ok().and_then(|mut slot| slot.take());
                    if let Some((faces, interval)) = child {
                        finished.push((c, state.subtree(faces, 1, interval)));
                    }
                }
                finished
            })
            .collect();
        let mut subtrees: Vec<(usize, Subtree)> = done.into_iter().flatten().collect();
        subtrees.sort_unstable_by_key(|(c, _)| *c);
        subtrees.into_iter().map(|(_, subtree)| subtree).collect()
    }

    /// Pre-order recursion from one node (local ids; see [`Subtree`]).
    fn subtree(&mut self, faces: Vec<u32>, depth: usize, interval: Interval) -> Subtree {
        let mut nodes: Vec<TreeNode> = Vec::new();
        let mut leaves = Vec::new();
        let mut stack: Vec<(Vec<u32>, Option<usize>, usize, Interval)> =
            vec![(faces, None, depth, interval)];
        while let Some((faces, parent, depth, interval)) = stack.pop() {
            if crate::cancel::is_requested() {
                break; // segment_values returns Error::Cancelled
            }
            let id = nodes.len();
            if let Some(p) = parent {
                nodes[p].children.push(id);
            }
            let (node, children) = self.analyse_node(id, &faces, parent, depth, interval);
            nodes.push(node);
            if children.is_empty() {
                leaves.push((faces, interval, id));
            } else {
                // Reverse so that the first child is processed (and labelled) first.
                for (child, child_interval) in children.into_iter().rev() {
                    stack.push((child, Some(id), depth + 1, child_interval));
                }
            }
        }
        Subtree { nodes, leaves }
    }

    /// One recursion step: returns the node and its children's faces (empty for a leaf).
    /// The primary curvature is tried first; when it does not split the node, the secondary
    /// one, if given; when neither does, the crease split.
    fn analyse_node(
        &mut self,
        id: usize,
        faces: &[u32],
        parent: Option<usize>,
        depth: usize,
        interval: Interval,
    ) -> (TreeNode, Vec<Child>) {
        let stamp = self.next_stamp;
        self.next_stamp += 1;
        let node_vertices = self.mark_node(faces, stamp);
        let mut node = TreeNode::new(id, parent, depth, faces.len(), node_vertices.len());
        if faces.len() < 2 * self.options.min_region_faces {
            node.outcome = NodeOutcome::TooSmall;
            let children = self.crease_children(faces, stamp, interval, &mut node);
            return (node, children);
        }
        let primary = self.values;
        let mut children = self.histogram_split(primary, &node_vertices, faces, stamp, &mut node);
        if children.is_none() && node.outcome != NodeOutcome::DepthLimit {
            children = self.secondary_split(&node_vertices, faces, stamp, interval, &mut node);
        }
        match children {
            Some(children) => (node, children),
            None if node.outcome == NodeOutcome::DepthLimit => (node, Vec::new()),
            None => {
                let children = self.crease_children(faces, stamp, interval, &mut node);
                (node, children)
            }
        }
    }

    /// The split by the secondary curvature, if given and it splits; then `node` becomes its
    /// summary. Its intervals are in the secondary curvature: the children keep the node's
    /// interval of the primary one, which the hand-back tests.
    fn secondary_split(
        &mut self,
        node_vertices: &[u32],
        faces: &[u32],
        stamp: u32,
        interval: Interval,
        node: &mut TreeNode,
    ) -> Option<Vec<Child>> {
        let secondary = self.secondary?;
        let mut second = node.clone();
        second.secondary = true;
        let found = self.histogram_split(secondary, node_vertices, faces, stamp, &mut second)?;
        *node = second;
        Some(found.into_iter().map(|(c, _)| (c, interval)).collect())
    }

    /// Marks the node's faces with `stamp`; returns its vertices in first-seen order.
    fn mark_node(&mut self, faces: &[u32], stamp: u32) -> Vec<u32> {
        let mesh_faces = self.surface.mesh.faces();
        let mut node_vertices = Vec::new();
        for &f in faces {
            self.face_node[f as usize] = stamp;
            for &v in &mesh_faces[f as usize] {
                if self.vertex_stamp[v as usize] != stamp {
                    self.vertex_stamp[v as usize] = stamp;
                    node_vertices.push(v);
                }
            }
        }
        node_vertices
    }
}
