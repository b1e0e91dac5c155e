//! Edge faces handed back to the regions (the end of Section 4.1.2's region growing: the
//! paper leaves the edge triangles between regions; a partition needs them assigned), unless
//! `keep_edges`. Seeded region growing (Adams and Bischof) in steps: (a) bounded: only across
//! smooth edges and only faces whose value lies in the region's homogeneous interval; (b)
//! leftover smooth patches that meet the regions mostly across sharp edges become regions
//! (narrow primitives between creases, [`flat_islands`]); (c) unbounded, cost `|value(face) -
//! mean value(region)|` plus the angle between the face's normal and that of the face it is
//! reached from, minimax path key: a tangent boundary ends half-way in curvature, a sharp edge
//! at the crease; faces no region reaches form regions of their own, so the result is a
//! partition; (d) coplanar sibling pieces merged ([`super::coplanar`]); (e) regions below a
//! crease split cut along creases again ([`super::crease_split`]).

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use rayon::prelude::*;

use super::coplanar::{merge_coplanar_islands, merge_coplanar_siblings};
use super::crease_split::{below_crease_split, split_regions_along_creases};
use super::options::SegmentationOptions;
use super::recursion::{Interval, Leaves};
use super::regions::flood_fill;
use super::result::Partition;
use super::surface::Surface;
use crate::refine::RefineMode;

/// Every edge face handed back (steps a-e of the module doc).
pub(super) fn hand_back(
    surface: &Surface,
    leaves: &Leaves,
    options: &SegmentationOptions,
    partition: &mut Partition,
) {
    if options.bounded_growth {
        let bounded = Growth::new(surface, &partition.values, Some(&leaves.intervals));
        grow_back(surface, &bounded, &mut partition.labels);
        let first = partition.region_count() as u32;
        let islands = flat_islands(surface, &mut partition.labels, first, options.min_region_faces);
        for value in island_means(surface, &partition.labels, first, islands) {
            partition.push_region(value);
        }
    }
    let unbounded = Growth::new(surface, &partition.values, None);
    grow_back(surface, &unbounded, &mut partition.labels);
    let first = partition.region_count() as u32;
    for _ in 0..label_islands(surface, &mut partition.labels, first, 1) {
        partition.push_region(f64::NAN);
    }
    let siblings: Vec<Option<(usize, Interval)>> = partition
        .nodes
        .iter()
        .enumerate()
        .map(|(r, node)| {
            let parent = leaves.tree[(*node)?].parent?;
            Some((parent, *leaves.intervals.get(r)?))
        })
        .collect();
    merge_coplanar_siblings(surface, partition, &siblings);
    if options.crease_split {
        let below_creases = below_crease_split(&leaves.tree, &partition.nodes);
        let smallest_piece = crease_cut_sizes(&below_creases, options);
        split_regions_along_creases(surface, partition, &smallest_piece);
    }
}

/// The smallest crease-bounded piece that becomes a region of its own, per region: any piece
/// below a crease split (the node was split so); with the fit-verified refinement also a
/// piece of at least `min_region_faces` faces of any other region (the count that makes a
/// histogram region real), because the refinement fits the pieces and merges back those that
/// are one primitive, while its vertex residuals cannot see a plane of sliver triangles
/// carried into a curved region (its vertices all lie on the boundary).
fn crease_cut_sizes(below_creases: &[bool], options: &SegmentationOptions) -> Vec<Option<usize>> {
    let refined = options.refine == RefineMode::Fit;
    below_creases
        .iter()
        .map(|&below| match (below, refined) {
            (true, _) => Some(1),
            (false, true) => Some(options.min_region_faces),
            (false, false) => None,
        })
        .collect()
}

/// Mean finite face value of each of the `count` labels from `first` on (NaN if none).
fn island_means(surface: &Surface, labels: &[i32], first: u32, count: u32) -> Vec<f64> {
    let mut sums = vec![(0.0, 0usize); count as usize];
    for (&label, &value) in labels.iter().zip(&surface.face_values) {
        if label >= first as i32 && value.is_finite() {
            let entry = &mut sums[(label - first as i32) as usize];
            *entry = (entry.0 + value, entry.1 + 1);
        }
    }
    sums.into_iter().map(|(sum, n)| if n > 0 { sum / n as f64 } else { f64::NAN }).collect()
}

/// Which faces a region may take and at what cost, in a pass of [`grow_back`].
struct Growth<'a> {
    surface: &'a Surface<'a>,
    region_values: &'a [f64],
    /// Bounded pass: the homogeneous interval of each region.
    intervals: Option<&'a [Interval]>,
}

impl<'a> Growth<'a> {
    fn new(
        surface: &'a Surface<'a>,
        region_values: &'a [f64],
        intervals: Option<&'a [Interval]>,
    ) -> Self {
        Growth { surface, region_values, intervals }
    }

    /// Bounded pass: the value within the region's interval, reached across a smooth edge
    /// (the tight angle).
    fn allowed(&self, f: usize, from: usize, label: i32) -> bool {
        let Some(bounds) = self.intervals else {
            return true;
        };
        let (lo, hi) = bounds[label as usize];
        let value = self.surface.face_values[f];
        value > lo && value <= hi && self.surface.normal_cosine(f, from) >= self.surface.tight_cos
    }

    /// `|face value - region value|` as the bits of [`Growth::cost`] (`u64::MAX` when not
    /// finite): a lower bound of the cost, since the angle added is not negative.
    fn value_gap(&self, f: usize, label: i32) -> u64 {
        let gap = (self.surface.face_values[f] - self.region_values[label as usize]).abs();
        if gap.is_finite() {
            gap.to_bits()
        } else {
            u64::MAX
        }
    }

    /// `|face value - region value|` plus the angle (radians) between the normals of `f` and
    /// `from`: commensurate with normalized curvature, which is about the angle the surface
    /// turns over one mean edge length. As bits (non-negative finite floats order like their
    /// bits); NaN last.
    fn cost(&self, f: usize, from: usize, label: i32) -> u64 {
        let c = self.surface.normal_cosine(f, from);
        let dihedral = if c.is_finite() { c.clamp(-1.0, 1.0).acos() } else { std::f64::consts::PI };
        let cost =
            (self.surface.face_values[f] - self.region_values[label as usize]).abs() + dihedral;
        if cost.is_finite() {
            cost.to_bits()
        } else {
            u64::MAX
        }
    }
}

/// Seeded region growing of the unassigned faces (label -1) from the labelled ones, cheapest
/// first ([`Growth::cost`]; the angle makes a sharp crease the meeting line of the two regions
/// on either side), and the key of a face is the largest cost on its growth path (minimax, as
/// a watershed), so a region that has crossed a curvature ridge cannot undercut the region on
/// the ridge's far side. Ties break on face index then label: deterministic.
///
/// A face takes the label of the first of its queue entries to come out, the smallest
/// (key, face, label) queued before; so an entry whose key is above one already queued for
/// its face can never decide, and is not queued ([`Frontier`]): the same labels as queueing
/// every entry, with a fraction of the queue's work.
///
/// Growth flows only through unassigned faces, so each connected piece of them grows alone
/// from its own seeds: the entries of one piece come out in the same order with or without
/// the others' between them. The pieces grow in parallel ([`Pieces`]), with the labels of one
/// queue over the whole mesh.
fn grow_back(surface: &Surface, growth: &Growth, labels: &mut [i32]) {
    let seeds = seed_entries(surface, growth, labels);
    let pieces = Pieces::of_unassigned(surface, labels);
    let tasks = pieces.tasks();
    let mut seeds = pieces.seeds_by_piece(seeds).into_iter();
    let task_seeds: Vec<Vec<Vec<Entry>>> =
        tasks.iter().map(|range| seeds.by_ref().take(range.len()).collect()).collect();
    let fixed: &[i32] = labels;
    let grown: Vec<Vec<i32>> = tasks
        .into_par_iter()
        .zip(task_seeds)
        .map(|(range, seeds)| {
            let mut task_labels = Vec::new();
            for (p, piece_seeds) in range.zip(seeds) {
                task_labels.extend(grow_piece(surface, growth, fixed, &pieces, p, piece_seeds));
            }
            task_labels
        })
        .collect();
    for (&f, label) in pieces.faces.iter().zip(grown.into_iter().flatten()) {
        labels[f as usize] = label;
    }
}

/// The growth of one piece of [`Pieces`] from its seeds (in face then neighbour order), with
/// `labels` the labels before the growth; returns the labels of its faces (-1: not reached).
fn grow_piece(
    surface: &Surface,
    growth: &Growth,
    labels: &[i32],
    pieces: &Pieces,
    piece: usize,
    mut seeds: Vec<Entry>,
) -> Vec<i32> {
    let adjacency = &surface.topology.face_neighbors;
    let local = |f: usize| pieces.local[f] as usize;
    let mut grown = vec![-1i32; pieces.len_of(piece)];
    let mut frontier = Frontier::new(grown.len());
    seeds.retain(|Reverse((cost, f, _))| frontier.improves(local(*f as usize), *cost));
    frontier.heap = BinaryHeap::from(seeds);
    while let Some(Reverse((key, f, label))) = frontier.heap.pop() {
        let f = f as usize;
        if grown[local(f)] >= 0 {
            continue;
        }
        grown[local(f)] = label;
        for &g in adjacency.row(f) {
            let g = g as usize;
            // Faces labelled before lie outside every piece; the others are in this one.
            if labels[g] >= 0 {
                continue;
            }
            let at = local(g);
            // The key queued is at least `key` and at least the value gap: an entry whose
            // bound is above the smallest key queued for `g` cannot decide (as `push` would
            // find), so its angle (an `acos`) is not computed.
            if grown[at] >= 0 || frontier.cannot_improve(at, key) || !growth.allowed(g, f, label) {
                continue;
            }
            if frontier.cannot_improve(at, key.max(growth.value_gap(g, label))) {
                continue;
            }
            // Minimax path cost: crossing a curvature ridge costs the ridge for good.
            frontier.push(key.max(growth.cost(g, f, label)), at, g, label);
        }
    }
    grown
}

/// A queue entry of [`grow_back`]: (key, face, label), smallest first.
type Entry = Reverse<(u64, u32, i32)>;

/// The connected pieces of the unassigned faces (label -1), connected across any edge, in
/// order of their first face; each piece's faces in breadth-first order.
struct Pieces {
    /// The faces of piece p are `faces[starts[p]..starts[p + 1]]`.
    faces: Vec<u32>,
    starts: Vec<usize>,
    /// Piece of each face (`u32::MAX`: labelled) and its position in the piece.
    piece: Vec<u32>,
    local: Vec<u32>,
}

/// Faces a parallel task of [`grow_back`] grows at least (whole pieces).
const FACES_PER_TASK: usize = 1 << 13;

impl Pieces {
    fn of_unassigned(surface: &Surface, labels: &[i32]) -> Self {
        let adjacency = &surface.topology.face_neighbors;
        let mut piece = vec![u32::MAX; labels.len()];
        let mut local = vec![u32::MAX; labels.len()];
        let (mut faces, mut starts) = (Vec::new(), vec![0]);
        for seed in 0..labels.len() {
            if labels[seed] >= 0 || piece[seed] != u32::MAX {
                continue;
            }
            let id = starts.len() as u32 - 1;
            piece[seed] = id;
            let mut members = vec![seed as u32];
            flood_fill(adjacency, &mut members, |_, g| {
                let joins = labels[g] < 0 && piece[g] == u32::MAX;
                if joins {
                    piece[g] = id;
                }
                joins
            });
            for (at, &f) in members.iter().enumerate() {
                local[f as usize] = at as u32;
            }
            faces.extend_from_slice(&members);
            starts.push(faces.len());
        }
        Pieces { faces, starts, piece, local }
    }

    fn len_of(&self, piece: usize) -> usize {
        self.starts[piece + 1] - self.starts[piece]
    }

    /// The seeds of each piece, each piece's in their order in `seeds`.
    fn seeds_by_piece(&self, seeds: Vec<Entry>) -> Vec<Vec<Entry>> {
        let mut by_piece: Vec<Vec<Entry>> = vec![Vec::new(); self.starts.len() - 1];
        for entry in seeds {
            by_piece[self.piece[entry.0 .1 as usize] as usize].push(entry);
        }
        by_piece
    }

    /// Consecutive runs of pieces of at least [`FACES_PER_TASK`] faces (the last may hold
    /// fewer), so that many small pieces make one task.
    fn tasks(&self) -> Vec<std::ops::Range<usize>> {
        let mut tasks = Vec::new();
        let mut first = 0;
        for p in 0..self.starts.len() - 1 {
            if self.starts[p + 1] - self.starts[first] >= FACES_PER_TASK {
                tasks.push(first..p + 1);
                first = p + 1;
            }
        }
        if first < self.starts.len() - 1 {
            tasks.push(first..self.starts.len() - 1);
        }
        tasks
    }
}

/// The first entries of [`grow_back`]: each unassigned face reached from each labelled
/// neighbour, in face then neighbour order (gathered in parallel, in that order).
fn seed_entries(surface: &Surface, growth: &Growth, labels: &[i32]) -> Vec<Entry> {
    let adjacency = &surface.topology.face_neighbors;
    labels
        .par_iter()
        .enumerate()
        .with_min_len(1 << 12)
        .filter(|(_, &label)| label < 0)
        .flat_map_iter(|(f, _)| {
            adjacency.row(f).iter().filter_map(move |&g| {
                let neighbor_label = labels[g as usize];
                let allowed = neighbor_label >= 0 && growth.allowed(f, g as usize, neighbor_label);
                allowed.then(|| {
                    Reverse((growth.cost(f, g as usize, neighbor_label), f as u32, neighbor_label))
                })
            })
        })
        .collect()
}

/// The queue of one piece's growth ([`grow_piece`]) with the smallest key queued for each of
/// its faces so far (by position in the piece).
struct Frontier {
    heap: BinaryHeap<Entry>,
    smallest: Vec<u64>,
}

impl Frontier {
    fn new(face_count: usize) -> Self {
        Frontier { heap: BinaryHeap::new(), smallest: vec![u64::MAX; face_count] }
    }

    /// A lower bound on every key of an entry of `face` that is at least `key`: such an entry
    /// cannot decide, and need not be built.
    fn cannot_improve(&self, face: usize, key: u64) -> bool {
        key > self.smallest[face]
    }

    /// Whether an entry of `face` with `key` can still decide its label (its key is at most the
    /// smallest queued: an equal key may carry a smaller label); if so it becomes the smallest.
    fn improves(&mut self, face: usize, key: u64) -> bool {
        let smallest = &mut self.smallest[face];
        if key > *smallest {
            return false;
        }
        *smallest = key;
        true
    }

    /// Queues `face` (at position `at` in the piece) with `key` and `label` if it can decide.
    fn push(&mut self, key: u64, at: usize, face: usize, label: i32) {
        if self.improves(at, key) {
            self.heap.push(Reverse((key, face as u32, label)));
        }
    }
}

/// Marks unassigned faces claimed by a fill.
const PENDING: i32 = -2;

/// Leftover faces (label -1) as new regions where they form a smooth patch of their own:
/// at least `min_faces` faces connected through smooth edges (the tight angle) that meet the
/// regions mostly (at least half of the border edges) across sharp edges. Such patches are
/// narrow primitives between creases whose every vertex lies near an edge (thin planar strips,
/// chamfers); a band cut off a region along a crease meets its region across smooth edges and
/// is left for the final growth. Coplanar islands are then merged into a planar neighbour
/// ([`merge_coplanar_islands`]). Returns how many regions were made (labels `first, ...`).
fn flat_islands(surface: &Surface, labels: &mut [i32], first: u32, min_faces: usize) -> u32 {
    let adjacency = &surface.topology.face_neighbors;
    let smooth = |f: usize, g: usize| surface.normal_cosine(f, g) >= surface.tight_cos;
    // Edges to region faces: a band cut off a region meets it mostly across smooth edges,
    // a narrow primitive meets its neighbours mostly across creases.
    let meets_creases = |members: &[u32], labels: &[i32]| {
        let (mut border, mut smooth_border) = (0usize, 0usize);
        for &f in members {
            for &g in adjacency.row(f as usize) {
                if labels[g as usize] >= 0 && (labels[g as usize] as u32) < first {
                    border += 1;
                    smooth_border += smooth(f as usize, g as usize) as usize;
                }
            }
        }
        members.len() >= min_faces && 2 * smooth_border <= border
    };
    let made = label_unassigned(surface, labels, first, smooth, meets_creases);
    merge_coplanar_islands(surface, labels, (first, first + made))
}

/// Connected unassigned faces (label -1) of at least `min_faces` faces become regions
/// `first, first + 1, ...` (seeds in face order); smaller ones stay unassigned. Returns how many.
fn label_islands(surface: &Surface, labels: &mut [i32], first: u32, min_faces: usize) -> u32 {
    let big_enough = |members: &[u32], _: &[i32]| members.len() >= min_faces;
    label_unassigned(surface, labels, first, |_, _| true, big_enough)
}

/// Unassigned faces (label -1), connected across the edges where `connected(f, g)`, become
/// regions `first, first + 1, ...` (seeds in face order) where `keep(members, labels)`; the
/// others stay unassigned. Returns how many regions were made.
fn label_unassigned(
    surface: &Surface,
    labels: &mut [i32],
    first: u32,
    connected: impl Fn(usize, usize) -> bool,
    keep: impl Fn(&[u32], &[i32]) -> bool,
) -> u32 {
    let adjacency = &surface.topology.face_neighbors;
    let mut next = first;
    let mut members = Vec::new();
    for seed in 0..labels.len() {
        if labels[seed] != -1 {
            continue;
        }
        labels[seed] = PENDING;
        members.clear();
        members.push(seed as u32);
        flood_fill(adjacency, &mut members, |f, g| {
            let joins = labels[g] == -1 && connected(f, g);
            if joins {
                labels[g] = PENDING;
            }
            joins
        });
        let label = if keep(&members, labels) {
            next += 1;
            next as i32 - 1
        } else {
            PENDING
        };
        members.iter().for_each(|&f| labels[f as usize] = label);
    }
    labels.iter_mut().filter(|l| **l == PENDING).for_each(|l| *l = -1);
    next - first
}
