//! Result types of the segmentation (Section 4.1): the recursion tree (Fig. 15, one node a
//! submesh), the final regions with their adjacency, and the labels per face; and
//! [`Partition`], the regions under construction that the stages after the recursion edit.

use rayon::prelude::*;

use super::surface::Surface;
use crate::mesh::Mesh;
use crate::topology::Topology;
use crate::vec3::{cross, norm, sub};

/// Why a recursion node is a leaf or was split.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NodeOutcome {
    /// Two or more real regions: the node was split into its children.
    Split,
    /// No usable threshold (no significant valley).
    NoThreshold,
    /// Thresholds gave fewer than two real regions.
    SingleRegion,
    /// The depth limit was reached.
    DepthLimit,
    /// Too few faces to analyse.
    TooSmall,
}

/// One step of the recursion (Fig. 15): the submesh, its histogram summary and thresholds.
#[derive(Debug, Clone, PartialEq)]
pub struct TreeNode {
    pub id: usize,
    pub parent: Option<usize>,
    pub depth: usize,
    pub face_count: usize,
    pub vertex_count: usize,
    /// The thresholds below are in the secondary curvature (the primary did not split).
    pub secondary: bool,
    /// The node was split along creases (`crease_split`), not by its histogram: its children
    /// are its crease-bounded patches (the histogram summary, if any, is of the failed try).
    pub creases: bool,
    /// Robust peaks and all robust valleys of the node's histogram (normalized values).
    pub peaks: Vec<f64>,
    pub valleys: Vec<f64>,
    /// Density-weighted mean and std of the node's histogram.
    pub mean: f64,
    pub std: f64,
    /// The thresholds used (significant valleys, or their extreme pair).
    pub thresholds: Vec<f64>,
    /// Homogeneous intervals (lo, hi): consecutive thresholds holding a peak.
    pub uniform_intervals: Vec<(f64, f64)>,
    /// Connected candidate regions, and how many of them were real.
    pub candidates: usize,
    pub real_regions: usize,
    /// Faces of the node left as edge faces by this step.
    pub edge_faces: usize,
    pub children: Vec<usize>,
    /// Final region label for leaves.
    pub region: Option<u32>,
    pub outcome: NodeOutcome,
}

impl TreeNode {
    /// A node not analysed yet: no histogram summary, no children, outcome `SingleRegion`.
    pub(super) fn new(
        id: usize,
        parent: Option<usize>,
        depth: usize,
        face_count: usize,
        vertex_count: usize,
    ) -> Self {
        TreeNode {
            id,
            parent,
            depth,
            face_count,
            vertex_count,
            secondary: false,
            creases: false,
            peaks: Vec::new(),
            valleys: Vec::new(),
            mean: f64::NAN,
            std: f64::NAN,
            thresholds: Vec::new(),
            uniform_intervals: Vec::new(),
            candidates: 0,
            real_regions: 0,
            edge_faces: 0,
            children: Vec::new(),
            region: None,
            outcome: NodeOutcome::SingleRegion,
        }
    }
}

/// A final region with its neighbours in the region adjacency graph.
#[derive(Debug, Clone, PartialEq)]
pub struct Region {
    pub label: u32,
    pub face_count: usize,
    /// Faces before the edge faces were handed back.
    pub core_face_count: usize,
    pub area: f64,
    pub vertex_count: usize,
    /// Mean segmentation curvature of its core faces (normalized).
    pub mean_value: f64,
    /// Labels of regions sharing an edge with this one, ascending.
    pub neighbors: Vec<u32>,
    /// The recursion leaf it came from (`None` for edge islands touching no region).
    pub node: Option<usize>,
}

/// Result of a segmentation.
#[derive(Debug, Clone)]
pub struct Segmentation {
    /// Per face: region label `0..regions.len()`, or -1 (edge face, only with `keep_edges`).
    pub labels: Vec<i32>,
    pub regions: Vec<Region>,
    pub tree: Vec<TreeNode>,
    /// Curvature estimator rings used.
    pub rings: usize,
    /// Estimated noise of the one-ring segmentation curvature and of the one used, in units
    /// of h (NaN when not measured).
    pub noise_one_ring: f64,
    pub noise_used: f64,
    /// Per-vertex segmentation curvature used (normalized).
    pub values: Vec<f64>,
    /// What the fit-verified refinement did (`None` with `refine: None`); its `labels` are
    /// moved into `labels` above and left empty here.
    pub refinement: Option<crate::refine::Refinement>,
    /// Wall seconds of the stages (the speed bench reports their shares).
    pub seconds: SegmentSeconds,
}

/// Wall and CPU seconds (all threads: a CPU/wall ratio near 2 on two cores means both are
/// busy) of the segmentation's stages: the histogram proposal's, then the whole refinement
/// (its steps' wall seconds in [`crate::refine::Refinement`]'s `seconds`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SegmentSeconds {
    /// Curvature at the one ring and at the scale chosen, the segmentation values.
    pub scale: Lap,
    /// Face values, face normals and the smooth and crease angles (`surface`).
    pub surface: Lap,
    /// The root node alone, then its subtrees.
    pub root: Lap,
    pub subtrees: Lap,
    /// Edge faces handed back, coplanar merges and crease cuts.
    pub handback: Lap,
    /// The region table.
    pub table: Lap,
    /// The whole refinement call (0 without one).
    pub refine: Lap,
}

/// Wall and process CPU seconds of one stage (CPU NaN where the platform does not say).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Lap {
    pub wall: f64,
    pub cpu: f64,
}

/// Regions under construction: a label per face (-1: not assigned yet) and, per region in
/// label order, its mean segmentation curvature, its core face count (faces it held when the
/// recursion ended) and the recursion leaf it came from.
pub(super) struct Partition {
    pub labels: Vec<i32>,
    pub values: Vec<f64>,
    pub cores: Vec<usize>,
    pub nodes: Vec<Option<usize>>,
}

impl Partition {
    /// A region made after the recursion (no core faces, no leaf), with its value.
    pub fn push_region(&mut self, value: f64) {
        self.values.push(value);
        self.cores.push(0);
        self.nodes.push(None);
    }

    /// The columns of merged regions: `groups[new]` lists the old labels of each new one
    /// (the labels are already renumbered). Value: the first non-NaN one; cores summed; node:
    /// the first one.
    pub fn regroup(&mut self, groups: &[Vec<usize>]) {
        self.values = regroup(groups, &self.values, |a, b| if a.is_nan() { b } else { a });
        self.cores = regroup(groups, &self.cores, |a, b| a + b);
        self.nodes = regroup(groups, &self.nodes, |a, b| a.or(b));
    }

    pub fn region_count(&self) -> usize {
        self.values.len()
    }
}

/// Per-group values from per-old-label values, folded in old-label order.
fn regroup<T: Copy>(groups: &[Vec<usize>], values: &[T], fold: impl Fn(T, T) -> T) -> Vec<T> {
    groups
        .iter()
        .map(|members| members[1..].iter().fold(values[members[0]], |acc, &m| fold(acc, values[m])))
        .collect()
}

/// Face count, area, vertex count and neighbours of every region.
pub(super) fn region_table(surface: &Surface, partition: &Partition) -> Vec<Region> {
    table_of(surface.mesh, surface.topology, partition)
}

/// The region table with only each region's value, core face count and leaf filled (counts,
/// area and neighbours empty): what the refinement reads before it builds its own table.
pub(super) fn values_table(partition: &Partition) -> Vec<Region> {
    (0..partition.region_count()).map(|r| empty_region(partition, r)).collect()
}

/// Region `r` of `partition` with its value, core face count and leaf, nothing counted yet.
fn empty_region(partition: &Partition, r: usize) -> Region {
    Region {
        label: r as u32,
        face_count: 0,
        core_face_count: partition.cores[r],
        area: 0.0,
        vertex_count: 0,
        mean_value: partition.values[r],
        neighbors: Vec::new(),
        node: partition.nodes[r],
    }
}

/// The region table of labels made after the segmentation (the refinement's): per region its
/// value, core face count and leaf node as given.
pub(crate) fn relabelled_region_table(
    mesh: &Mesh,
    topology: &Topology,
    labels: &[i32],
    values: &[f64],
    cores: &[usize],
    nodes: &[Option<usize>],
) -> Vec<Region> {
    let partition = Partition {
        labels: labels.to_vec(),
        values: values.to_vec(),
        cores: cores.to_vec(),
        nodes: nodes.to_vec(),
    };
    table_of(mesh, topology, &partition)
}

fn table_of(mesh: &Mesh, topology: &Topology, partition: &Partition) -> Vec<Region> {
    let labels = &partition.labels;
    let mut regions = values_table(partition);
    let areas = face_areas(mesh);
    for (f, &label) in labels.iter().enumerate().filter(|(_, &l)| l >= 0) {
        regions[label as usize].face_count += 1;
        regions[label as usize].area += areas[f];
    }
    for (a, b) in adjacent_label_pairs(topology, labels) {
        regions[a as usize].neighbors.push(b);
    }
    count_vertices(topology, labels, &mut regions);
    regions
}

/// Every ordered pair of different labels sharing an edge, ascending, once each.
fn adjacent_label_pairs(topology: &Topology, labels: &[i32]) -> Vec<(u32, u32)> {
    let mut pairs: Vec<(u32, u32)> = labels
        .par_iter()
        .enumerate()
        .filter(|(_, &label)| label >= 0)
        .flat_map_iter(|(f, &label)| {
            topology.face_neighbors.row(f).iter().filter_map(move |&g| {
                let other = labels[g as usize];
                (other >= 0 && other != label).then_some((label as u32, other as u32))
            })
        })
        .collect();
    pairs.par_sort_unstable();
    pairs.dedup();
    pairs
}

/// Vertices of each region: a vertex counts once for every region among its faces (counted
/// over chunks of vertices in parallel; integer counts, so the same whatever the split).
fn count_vertices(topology: &Topology, labels: &[i32], regions: &mut [Region]) {
    let vertex_faces = &topology.vertex_faces;
    let count_chunk = |vertices: std::ops::Range<usize>| {
        let mut counts = vec![0usize; regions.len()];
        let mut seen: Vec<i32> = Vec::with_capacity(16);
        for v in vertices {
            seen.clear();
            for &f in vertex_faces.row(v) {
                let label = labels[f as usize];
                if label >= 0 && !seen.contains(&label) {
                    seen.push(label);
                    counts[label as usize] += 1;
                }
            }
        }
        counts
    };
    const VERTICES_PER_TASK: usize = 1 << 16;
    let chunks: Vec<Vec<usize>> = (0..vertex_faces.len().div_ceil(VERTICES_PER_TASK))
        .into_par_iter()
        .map(|c| {
            let start = c * VERTICES_PER_TASK;
            count_chunk(start..(start + VERTICES_PER_TASK).min(vertex_faces.len()))
        })
        .collect();
    for counts in chunks {
        for (region, count) in regions.iter_mut().zip(counts) {
            region.vertex_count += count;
        }
    }
}

/// Area of every face.
fn face_areas(mesh: &Mesh) -> Vec<f64> {
    let vertices = mesh.vertices();
    mesh.faces()
        .par_iter()
        .map(|&[a, b, c]| {
            let [pa, pb, pc] = [a, b, c].map(|v| vertices[v as usize]);
            0.5 * norm(cross(sub(pb, pa), sub(pc, pa)))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regroup_folds_the_members_in_label_order() {
        let mut partition = Partition {
            labels: Vec::new(),
            values: vec![f64::NAN, 0.5, 0.25],
            cores: vec![3, 4, 5],
            nodes: vec![None, Some(7), Some(2)],
        };
        partition.regroup(&[vec![0, 1], vec![2]]);
        assert_eq!(partition.values, vec![0.5, 0.25]);
        assert_eq!(partition.cores, vec![7, 5]);
        assert_eq!(partition.nodes, vec![Some(7), Some(2)]);
    }
}
