//! Merging adjacent regions that are one primitive (Attene et al. 2006 style hierarchical
//! fitting, with the noise test of [`super::verify`] as the stopping rule).
//!
//! Candidate pairs are adjacent regions that both pass the fit test. A cheap screen first:
//! the vertices of one region (strided subsample) under the other's primitive; pairs whose
//! better cross mean square exceeds the clip level (`CLIP_SIGMAS^2 sigma^2`) cannot be one
//! primitive. The cost of a pair is that cross mean square over sigma^2. Pairs are taken
//! greedily by ascending cost (ties by labels) and merged when their union passes the union
//! test ([`super::union::test_union`], on bounded samples of large regions).
//! One exception to the screen: two parts of different types neither of which is a limit of
//! the other (a sphere and a cylinder or cone, [`super::union::joint_type`]) can be two halves
//! of a torus, which neither part's primitive explains; such pairs, when small (at most the fit
//! sample of vertices together), are queued after the screened ones (their cost is above the
//! clip level) and tested as a torus ([`super::union::test_union_joint`]).
//! Union-find keeps the labels; a merged region's pairs with its neighbours are pushed again.
//!
//! **Parallel, same result.** The greedy order is serial, but a pair's union test depends only
//! on the two regions, which a version number per region names. Before the loop takes a pair
//! whose test it has not got, it tests that pair and the next few pairs of the queue that
//! share no region with it, in parallel, and keeps the verdicts by (pair, versions); the loop
//! then runs exactly as the serial one would, a verdict of a region that has changed since
//! being unused. The labels do not depend on the thread count.

use std::cmp::Reverse;
use std::collections::{BTreeSet, BinaryHeap, HashMap};

use rayon::prelude::*;

use super::union::{
    joint_type, merge_sorted, sample_points, test_sample_size, test_union, test_union_joint,
    tilt_of, Union,
};
use super::verify::{NoiseModel, CLIP_SIGMAS};
use super::{Context, FittedRegion};
use crate::topology::Topology;

/// A candidate pair in the merge queue: (cost bits, a, b, version of a, version of b).
type Key = (u64, u32, u32, u32, u32);

/// The merge's state: regions with their versions, tilt ratios and neighbour sets.
struct Merger<'c, 'a> {
    ctx: &'c Context<'a>,
    noise: &'c NoiseModel,
    limit: usize,
    version: Vec<u32>,
    /// Per region: its tilt ratio under its own primitive ([`tilt_of`]; 0 without one),
    /// computed when a pair first needs it.
    own_tilt: Vec<Option<f64>>,
    neighbours: Vec<BTreeSet<u32>>,
    heap: BinaryHeap<Reverse<Key>>,
    /// Union tests done ahead of the queue, by key.
    verdicts: HashMap<Key, Option<Union>>,
}

/// Merge regions in place; `face_label` and `origin` follow. Returns the number of merges;
/// `Err(Cancelled)` after Ctrl-C.
pub fn merge_regions(
    ctx: &Context<'_>,
    noise: &NoiseModel,
    regions: &mut [FittedRegion],
    face_label: &mut [u32],
    origin: &mut [u32],
) -> crate::error::Result<usize> {
    let limit = test_sample_size(noise);
    let mut m = Merger {
        ctx,
        noise,
        limit,
        version: vec![0; regions.len()],
        own_tilt: vec![None; regions.len()],
        neighbours: region_neighbours(ctx.topology, face_label, regions.len()),
        heap: BinaryHeap::new(),
        verdicts: HashMap::new(),
    };
    let pairs: Vec<(u32, u32)> = (0..regions.len() as u32)
        .flat_map(|a| {
            m.neighbours[a as usize].iter().filter(move |&&b| b > a).map(move |&b| (a, b))
        })
        .collect();
    m.push_pairs(regions, &pairs);
    let mut merges = 0;
    while let Some(Reverse(key)) = m.heap.pop() {
        crate::cancel::check()?;
        let (_, a, b, va, vb) = key;
        if m.version[a as usize] != va || m.version[b as usize] != vb {
            continue;
        }
        if !m.verdicts.contains_key(&key) {
            m.test_ahead(regions, key);
            crate::cancel::check()?;
        }
        let Some(union) = m.verdicts.remove(&key).flatten() else {
            continue;
        };
        for &f in &regions[b as usize].faces {
            face_label[f as usize] = a;
        }
        origin[a as usize] = origin[a as usize].min(origin[b as usize]);
        m.accept(regions, a, b, union);
        merges += 1;
    }
    Ok(merges)
}

/// A region's tilt ratio under its own primitive (0 without one).
fn own_tilt(ctx: &Context<'_>, noise: &NoiseModel, r: &FittedRegion, limit: usize) -> f64 {
    r.shape.map_or(0.0, |s| tilt_of(ctx, &s, &r.faces, limit, noise))
}

impl Merger<'_, '_> {
    /// Queue the pairs that pass the screen (costs in parallel).
    fn push_pairs(&mut self, regions: &[FittedRegion], pairs: &[(u32, u32)]) {
        let (ctx, noise) = (self.ctx, self.noise);
        let costs: Vec<Option<f64>> = pairs
            .par_iter()
            .map(|&(a, b)| screen_cost(ctx, noise, &regions[a as usize], &regions[b as usize]))
            .collect();
        for (&(a, b), cost) in pairs.iter().zip(costs) {
            let (a, b) = if a < b { (a, b) } else { (b, a) };
            if let Some(cost) = cost {
                let key =
                    (cost.to_bits(), a, b, self.version[a as usize], self.version[b as usize]);
                self.heap.push(Reverse(key));
            }
        }
    }

    fn current(&self, key: &Key) -> bool {
        self.version[key.1 as usize] == key.3 && self.version[key.2 as usize] == key.4
    }

    /// Test `first` and up to a thread count of the next current pairs of the queue that share
    /// no region with it or with each other, in parallel; keep the verdicts.
    fn test_ahead(&mut self, regions: &[FittedRegion], first: Key) {
        let wanted = rayon::current_num_threads().max(1);
        let mut batch = vec![first];
        let mut used: Vec<u32> = vec![first.1, first.2];
        let mut held = Vec::new();
        while batch.len() < wanted && held.len() < 4 * wanted {
            let Some(Reverse(key)) = self.heap.pop() else { break };
            if !self.current(&key) {
                continue; // stale for good: versions only grow
            }
            held.push(key);
            if !used.contains(&key.1) && !used.contains(&key.2) && !self.verdicts.contains_key(&key)
            {
                used.extend([key.1, key.2]);
                batch.push(key);
            }
        }
        self.heap.extend(held.into_iter().map(Reverse));
        self.fill_tilts(regions, &used);
        let (ctx, noise, tilt, limit) = (self.ctx, self.noise, &self.own_tilt, self.limit);
        let results: Vec<Option<Union>> = batch
            .par_iter()
            .map(|&(cost, a, b, _, _)| {
                let (a, b) = (a as usize, b as usize);
                let (ta, tb) = (tilt[a].unwrap_or(0.0), tilt[b].unwrap_or(0.0));
                let (ra, rb) = ((&regions[a], ta), (&regions[b], tb));
                if f64::from_bits(cost) <= CLIP_SIGMAS * CLIP_SIGMAS {
                    test_union(ctx, noise, ra, rb)
                } else {
                    test_union_joint(ctx, noise, ra, rb, limit)
                }
            })
            .collect();
        self.verdicts.extend(batch.into_iter().zip(results));
    }

    /// Compute the missing own tilt ratios of `labels` (in parallel).
    fn fill_tilts(&mut self, regions: &[FittedRegion], labels: &[u32]) {
        let (ctx, noise, limit) = (self.ctx, self.noise, self.limit);
        let missing: Vec<u32> =
            labels.iter().copied().filter(|&l| self.own_tilt[l as usize].is_none()).collect();
        let tilts: Vec<f64> = missing
            .par_iter()
            .map(|&l| own_tilt(ctx, noise, &regions[l as usize], limit))
            .collect();
        for (l, t) in missing.into_iter().zip(tilts) {
            self.own_tilt[l as usize] = Some(t);
        }
    }

    /// Region `a` becomes the union of `a` and `b`; `b` is emptied; neighbours and queue follow.
    fn accept(&mut self, regions: &mut [FittedRegion], a: u32, b: u32, union: Union) {
        let (ai, bi) = (a as usize, b as usize);
        let faces = merge_sorted(&regions[ai].faces, &regions[bi].faces);
        let vertices = merge_sorted(&regions[ai].vertices, &regions[bi].vertices);
        let merged = FittedRegion {
            faces,
            vertices,
            shape: Some(union.shape),
            residuals: union.residuals,
            ratio: union.ratio,
            robust: union.robust,
        };
        self.own_tilt[ai] = None;
        self.own_tilt[bi] = None;
        regions[ai] = merged;
        regions[bi] = FittedRegion::empty();
        self.version[ai] += 1;
        self.version[bi] += 1;
        let version = &self.version;
        self.verdicts.retain(|k, _| version[k.1 as usize] == k.3 && version[k.2 as usize] == k.4);
        let moved = std::mem::take(&mut self.neighbours[bi]);
        for &c in &moved {
            self.neighbours[c as usize].remove(&b);
            if c != a {
                self.neighbours[c as usize].insert(a);
                self.neighbours[ai].insert(c);
            }
        }
        self.neighbours[ai].remove(&b);
        self.neighbours[ai].remove(&a);
        let pairs: Vec<(u32, u32)> = self.neighbours[ai].iter().map(|&c| (a, c)).collect();
        self.push_pairs(regions, &pairs);
    }
}

/// Labels sharing an edge with each label.
pub(super) fn region_neighbours(
    topology: &Topology,
    face_label: &[u32],
    count: usize,
) -> Vec<BTreeSet<u32>> {
    let mut sets = vec![BTreeSet::new(); count];
    for (f, &l) in face_label.iter().enumerate() {
        for &g in topology.face_neighbors.row(f) {
            let m = face_label[g as usize];
            if m != l {
                sets[l as usize].insert(m);
            }
        }
    }
    sets
}

/// Better cross mean square (one region's vertices under the other's primitive) over
/// sigma^2; `None` when either region fails its test or the pair cannot be one primitive.
fn screen_cost(
    ctx: &Context<'_>,
    noise: &NoiseModel,
    a: &FittedRegion,
    b: &FittedRegion,
) -> Option<f64> {
    if !a.passes() || !b.passes() {
        return None;
    }
    let cross = |from: &FittedRegion, onto: &FittedRegion| {
        let shape = from.shape.expect("passing regions have a shape").prepared();
        let points = sample_points(ctx, &onto.vertices, ctx.options.fit_points);
        let ss: f64 = points.iter().map(|&p| shape.distance(p).powi(2)).sum();
        ss / points.len().max(1) as f64
    };
    let cost = cross(a, b).min(cross(b, a)) / (noise.sigma * noise.sigma);
    (cost <= CLIP_SIGMAS * CLIP_SIGMAS || joint_candidate(ctx, a, b)).then_some(cost)
}

/// A pair the screen rejects is still tested as one primitive of the parts' joint type
/// ([`joint_type`], [`test_union_joint`]) when there is one and the union has at most the
/// fit sample of vertices (its longer fit then costs about one fit of a large union).
fn joint_candidate(ctx: &Context<'_>, a: &FittedRegion, b: &FittedRegion) -> bool {
    let (Some(sa), Some(sb)) = (a.shape, b.shape) else { return false };
    joint_type(sa.kind(), sb.kind()).is_some()
        && a.vertices.len() + b.vertices.len() <= ctx.options.fit_points
}

/// Give every connected piece of a label but its largest to the label it shares most edges
/// with (ties: the smaller label); pieces touching no other label stay.
pub fn absorb_fragments(topology: &Topology, face_label: &mut [u32]) {
    let pieces = label_pieces(topology, face_label);
    let count = face_label.iter().map(|&l| l as usize + 1).max().unwrap_or(0);
    let mut largest = vec![usize::MAX; count];
    for (i, piece) in pieces.iter().enumerate() {
        let l = face_label[piece[0] as usize] as usize;
        if largest[l] == usize::MAX || piece.len() > pieces[largest[l]].len() {
            largest[l] = i;
        }
    }
    let mut order: Vec<usize> = (0..pieces.len())
        .filter(|&i| largest[face_label[pieces[i][0] as usize] as usize] != i)
        .collect();
    order.sort_by_key(|&i| (pieces[i].len(), pieces[i][0]));
    for i in order {
        let own = face_label[pieces[i][0] as usize];
        let mut counts: Vec<(u32, usize)> = Vec::new();
        for &f in &pieces[i] {
            for &g in topology.face_neighbors.row(f as usize) {
                let m = face_label[g as usize];
                if m != own {
                    match counts.iter_mut().find(|c| c.0 == m) {
                        Some(c) => c.1 += 1,
                        None => counts.push((m, 1)),
                    }
                }
            }
        }
        if let Some(&(target, _)) = counts.iter().max_by(|x, y| x.1.cmp(&y.1).then(y.0.cmp(&x.0))) {
            for &f in &pieces[i] {
                face_label[f as usize] = target;
            }
        }
    }
}

/// Connected pieces (faces of one label joined by edges), each in ascending face order, the
/// pieces in order of their first face.
fn label_pieces(topology: &Topology, face_label: &[u32]) -> Vec<Vec<u32>> {
    let mut seen = vec![false; face_label.len()];
    let mut pieces = Vec::new();
    for start in 0..face_label.len() {
        if seen[start] {
            continue;
        }
        seen[start] = true;
        let mut piece = vec![start as u32];
        let mut head = 0;
        while head < piece.len() {
            let f = piece[head] as usize;
            head += 1;
            for &g in topology.face_neighbors.row(f) {
                if !seen[g as usize] && face_label[g as usize] == face_label[f] {
                    seen[g as usize] = true;
                    piece.push(g);
                }
            }
        }
        piece.sort_unstable();
        pieces.push(piece);
    }
    pieces
}
