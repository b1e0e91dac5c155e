//! Merging adjacent regions that are one primitive (Attene et al. 2006 style hierarchical
//! fitting, with the noise test of [`super::verify`] as the stopping rule).
//!
//! Candidate pairs are adjacent regions that both pass the fit test. A cheap screen first:
//! the vertices of one region (strided subsample) under the other's primitive; pairs whose
//! better cross mean square exceeds the clip level (`CLIP_SIGMAS^2 sigma^2`) cannot be one
//! primitive. The cost of a pair is that cross mean square over sigma^2. Pairs are taken
//! greedily by ascending cost (ties by labels): the union is fitted from both primitives as
//! starts, and merged when the residuals of each part under it and then the union's own
//! residuals pass the same chi-square test as a single region.
//! Union-find keeps the labels; a merged region's pairs with its neighbours are pushed again.

use std::cmp::Reverse;
use std::collections::{BTreeSet, BinaryHeap};

use super::verify::{part_ratio, tilted_area_ratio, NoiseModel, RegionResiduals, CLIP_SIGMAS};
use super::{Context, FittedRegion};
use crate::fitting::{fit_best, FitOptions, Shape};
use crate::topology::Topology;

/// A candidate pair in the merge queue: (cost bits, a, b, version of a, version of b).
type Candidate = Reverse<(u64, u32, u32, u32, u32)>;

/// Merge regions in place; `face_label` and `origin` follow. Returns the number of merges.
pub fn merge_regions(
    ctx: &Context<'_>,
    noise: &NoiseModel,
    regions: &mut [FittedRegion],
    face_label: &mut [u32],
    origin: &mut [u32],
) -> usize {
    let mut neighbours = region_neighbours(ctx.topology, face_label, regions.len());
    let mut version = vec![0u32; regions.len()];
    let mut heap: BinaryHeap<Candidate> = BinaryHeap::new();
    let push = |heap: &mut BinaryHeap<_>, regions: &[FittedRegion], version: &[u32], a, b| {
        let (a, b) = if a < b { (a, b) } else { (b, a) };
        if let Some(cost) = screen_cost(ctx, noise, &regions[a as usize], &regions[b as usize]) {
            let key = (cost.to_bits(), a, b, version[a as usize], version[b as usize]);
            heap.push(Reverse(key));
        }
    };
    for a in 0..regions.len() as u32 {
        for &b in neighbours[a as usize].iter().filter(|&&b| b > a) {
            push(&mut heap, regions, &version, a, b);
        }
    }
    let mut merges = 0;
    while let Some(Reverse((_, a, b, va, vb))) = heap.pop() {
        if crate::cancel::is_requested() {
            break; // Ctrl-C: refine_labels returns Cancelled
        }
        if version[a as usize] != va || version[b as usize] != vb {
            continue;
        }
        let Some(union) = fit_union(ctx, noise, &regions[a as usize], &regions[b as usize]) else {
            continue;
        };
        for &f in &regions[b as usize].faces {
            face_label[f as usize] = a;
        }
        origin[a as usize] = origin[a as usize].min(origin[b as usize]);
        regions[a as usize] = union;
        regions[b as usize] = FittedRegion::empty();
        version[a as usize] += 1;
        version[b as usize] += 1;
        let moved = std::mem::take(&mut neighbours[b as usize]);
        for &c in &moved {
            neighbours[c as usize].remove(&b);
            if c != a {
                neighbours[c as usize].insert(a);
                neighbours[a as usize].insert(c);
            }
        }
        neighbours[a as usize].remove(&b);
        neighbours[a as usize].remove(&a);
        let current: Vec<u32> = neighbours[a as usize].iter().copied().collect();
        for c in current {
            push(&mut heap, regions, &version, a, c);
        }
        merges += 1;
    }
    merges
}

/// Labels sharing an edge with each label.
fn region_neighbours(topology: &Topology, face_label: &[u32], count: usize) -> Vec<BTreeSet<u32>> {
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

/// Strided subsample of at most `count` vertex positions.
fn sample(ctx: &Context<'_>, vertices: &[u32], count: usize) -> Vec<crate::Vec3> {
    let stride = vertices.len().div_ceil(count.max(1)).max(1);
    vertices.iter().step_by(stride).map(|&v| ctx.mesh.vertices()[v as usize]).collect()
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
        let points = sample(ctx, &onto.vertices, ctx.options.fit_points);
        let ss: f64 = points.iter().map(|&p| shape.distance(p).powi(2)).sum();
        ss / points.len().max(1) as f64
    };
    let cost = cross(a, b).min(cross(b, a)) / (noise.sigma * noise.sigma);
    (cost <= CLIP_SIGMAS * CLIP_SIGMAS).then_some(cost)
}

/// The union of two regions fitted from both primitives, if it passes the fit test.
fn fit_union(
    ctx: &Context<'_>,
    noise: &NoiseModel,
    a: &FittedRegion,
    b: &FittedRegion,
) -> Option<FittedRegion> {
    let mut faces = [a.faces.as_slice(), b.faces.as_slice()].concat();
    faces.sort_unstable();
    let shape = fit_from(ctx, &[a.shape?, b.shape?], &faces)?;
    // Each part must be explained by the union's primitive on its own (vertex residuals, and
    // face normals: at most TILTED_SHARE more of its area tilted than under its own
    // primitive), then the union.
    let points = ctx.mesh.vertices();
    for part in [a, b] {
        let r = RegionResiduals::compute(&shape, &part.vertices, points, ctx.topology);
        if part_ratio(&r, noise) > 1.0 {
            return None;
        }
        let own = part.shape.map_or(0.0, |s| tilted_area_ratio(ctx, &s, &part.faces, noise));
        if tilted_area_ratio(ctx, &shape, &part.faces, noise) > own + 1.0 {
            return None;
        }
    }
    let mut union = ctx.region(faces, Some(shape));
    ctx.test(&mut union, noise);
    union.passes().then_some(union)
}

/// Best robust fit to the vertices of `faces` (strided subsample) from the given starts.
pub fn fit_from(ctx: &Context<'_>, starts: &[Shape], faces: &[u32]) -> Option<Shape> {
    let vertices = ctx.vertices_of(faces);
    let points = sample(ctx, &vertices, ctx.options.fit_points);
    let size = crate::vec3::bounding_box_diagonal(&points).max(ctx.topology.mean_edge_length);
    let options = FitOptions { scale_floor: 1e-9 * size, ..FitOptions::default() };
    fit_best(starts, &points, size, &options).map(|f| f.shape)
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
