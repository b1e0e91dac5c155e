//! Boundary refinement: faces along region borders go to the neighbouring primitive that
//! explains them best, with a Potts smoothness term along the face graph.
//!
//! Energy of face f taking label l (PEARL's data + smoothness, Isack and Boykov 2012, without
//! label costs since the labels are fixed here):
//!
//! `E(f, l) = min((d / s_d)^2, C) + min((a / s_a)^2, C) + 2 ln(s_d / m_d) + 2 ln(s_a / m_a)
//!           + lambda x #{g ~ f : label(g) != l}`
//!
//! d = distance of the face centroid to l's primitive, a = angle between the face normal and
//! the primitive's normal there; s_d and s_a are their measured scales for label l: the RMS
//! of d and a over l's own faces, at least the mesh's m_d, m_a (count-weighted median of those
//! RMS over the movable regions, floored by the tessellation: `floor` for d, `4 floor / e` for
//! a, half the median facet angle); C = `CLIP_SIGMAS^2` truncates both terms (outliers cost
//! alike under every label). The log terms are the Gaussian likelihood's normalisation
//! (twice the negative log-likelihood): without them a loosely fitted region, whose own
//! scales are wide, explains any face cheaply and grows over its neighbours.
//!
//! Minimised by alpha-expansion (Boykov, Veksler and Zabih 2001, PEARL's minimiser): for each
//! movable label in turn, the faces within [`REACH_ROWS`] rows of its border either keep their
//! label or take it, whichever assignment of all of them has the lowest energy (a minimum cut,
//! [`super::max_flow`]); cycles over the labels until no face moves (at most `sweeps`). Unlike
//! single-face moves (iterated conditional modes, used until session 6), a whole row of
//! bleeding faces moves at once, where each face alone is within the noise of both primitives.
//! Sequential in label and face order, so the result does not depend on the thread count.
//!
//! No face moves into a failing ("other") region, and its faces move out only by a verified
//! release ([`release_failing`]): they may leave to the neighbours that explain them, and the
//! moves are kept only when the region's remaining faces then pass the fit test. A free form
//! fails after the moves too and cannot be eaten by the primitives around it. (Letting a
//! failing region's faces go to any neighbour that explains them within 3 scales, without
//! the test after, lost at noise 0 and 0.3: `docs/segmentation.md`.)

use rayon::prelude::*;

use super::max_flow::FlowGraph;
use super::verify::{weighted_median, NoiseModel, CLIP_SIGMAS};
use super::{Context, FittedRegion};
use crate::fitting::Prepared;
use crate::vec3::{dot, normalized};
use crate::Vec3;

/// Measured scales of the data term.
#[derive(Debug, Clone, Copy)]
pub struct FaceScales {
    pub distance: f64,
    pub angle: f64,
}

/// Faces one expansion move can reach from the expanding region's border, in face rows.
/// Narrow fillets and chamfers are 2-5 faces wide, so a bleed is a row or two deep; three rows
/// let one move undo it, and further cycles move a border further while the energy falls. The
/// limit also keeps far faces, whose truncated data costs are alike under every label, from
/// being swept up by a region they do not touch.
pub const REACH_ROWS: usize = 3;

/// Relabel border faces in place; returns the number of faces whose final label differs.
pub fn relabel(
    ctx: &Context<'_>,
    noise: &NoiseModel,
    regions: &[FittedRegion],
    face_label: &mut [u32],
) -> usize {
    let mut energy = Energy::new(ctx, noise, regions);
    let mut work = Workspace::new(face_label.len());
    let mut moves: Vec<(u32, u32)> = Vec::new();
    let mut dirty = vec![true; regions.len()];
    for _cycle in 0..ctx.options.sweeps {
        let borders = border_faces_by_label(ctx, face_label, regions.len());
        let mut changed: Vec<(u32, u32)> = Vec::new();
        for (alpha, seeds) in borders.iter().enumerate() {
            if dirty[alpha] && energy.shapes[alpha].is_some() && !seeds.is_empty() {
                energy.expand(alpha as u32, seeds, face_label, &mut work, &mut changed);
            }
        }
        if changed.is_empty() {
            break;
        }
        dirty = labels_near(ctx, face_label, &changed, regions.len());
        moves.extend(changed);
    }
    release_failing(ctx, noise, regions, &mut energy, face_label, &mut work, &mut moves);
    faces_moved(moves, face_label)
}

/// Faces whose label differs from the one they had before `moves` (face, old label, in the
/// order made): a face's first move holds its label from before. (A copy of every label,
/// taken before the moves, was 4 bytes a face at the segmentation's peak memory.)
fn faces_moved(mut moves: Vec<(u32, u32)>, face_label: &[u32]) -> usize {
    moves.sort_by_key(|&(f, _)| f); // stable: each face's first move stays first
    moves.dedup_by_key(|&mut (f, _)| f);
    moves.iter().filter(|&&(f, old)| face_label[f as usize] != old).count()
}

/// Verified release of the failing regions: a region that fails its fit test may be one
/// primitive with a neighbour's faces along its border (a fillet with a row of the plane
/// beside it). For each failing region with a primitive (in label order), its faces may leave
/// to the movable neighbours that explain them ([`Energy::expand`] restricted to its faces,
/// the region's data scales those of the mesh: the hypothesis that it is one primitive at the
/// mesh's noise); the region's remaining faces are refitted and tested, and the moves are
/// kept only when it then passes the fit test. A free form, or a mix no neighbour explains,
/// fails after the moves too and keeps every face. Appends its moves (kept or undone) to
/// `moves`.
fn release_failing(
    ctx: &Context<'_>,
    noise: &NoiseModel,
    regions: &[FittedRegion],
    energy: &mut Energy<'_>,
    face_label: &mut [u32],
    work: &mut Workspace,
    moves: &mut Vec<(u32, u32)>,
) {
    for (r, region) in regions.iter().enumerate() {
        let Some(shape) = region.shape else { continue };
        if region.movable() || region.faces.is_empty() {
            continue;
        }
        let r = r as u32;
        energy.shapes[r as usize] = Some(shape.prepared());
        energy.scales[r as usize] = energy.mesh;
        energy.release = Some(r);
        let changed = release_moves(ctx, energy, (r, &region.faces), face_label, work);
        let verified =
            |labels: &[u32]| refitted(ctx, noise, region, r, labels).is_some_and(|x| x.passes());
        if !changed.is_empty() && !verified(face_label) {
            for &(f, old) in changed.iter().rev() {
                face_label[f as usize] = old;
            }
        }
        moves.extend(changed);
        energy.release = None;
        energy.shapes[r as usize] = None;
    }
}

/// Expansion moves of `r`'s movable neighbours over `r`'s faces (`faces`: those it had),
/// cycled until none moves (at most `sweeps`); returns the faces moved, with their old label,
/// in order. Local: every step looks only at `r`'s faces and their neighbours.
fn release_moves(
    ctx: &Context<'_>,
    energy: &Energy<'_>,
    (r, faces): (u32, &[u32]),
    face_label: &mut [u32],
    work: &mut Workspace,
) -> Vec<(u32, u32)> {
    let mut all = Vec::new();
    for _cycle in 0..ctx.options.sweeps {
        let mut changed = Vec::new();
        for (alpha, seeds) in seeds_beside(ctx, face_label, r, faces) {
            if energy.shapes[alpha as usize].is_some() {
                energy.expand(alpha, &seeds, face_label, work, &mut changed);
            }
        }
        if changed.is_empty() {
            break;
        }
        all.extend(changed);
    }
    all
}

/// The labels beside region `r` (its faces among `faces`), ascending, each with its faces
/// that share an edge with one of `r`'s (ascending).
fn seeds_beside(
    ctx: &Context<'_>,
    face_label: &[u32],
    r: u32,
    faces: &[u32],
) -> Vec<(u32, Vec<u32>)> {
    let mut pairs: Vec<(u32, u32)> = Vec::new();
    for &f in faces.iter().filter(|&&f| face_label[f as usize] == r) {
        for &g in ctx.topology.face_neighbors.row(f as usize) {
            let l = face_label[g as usize];
            if l != r {
                pairs.push((l, g));
            }
        }
    }
    pairs.sort_unstable();
    pairs.dedup();
    let mut out: Vec<(u32, Vec<u32>)> = Vec::new();
    for (l, g) in pairs {
        match out.last_mut() {
            Some((last, seeds)) if *last == l => seeds.push(g),
            _ => out.push((l, vec![g])),
        }
    }
    out
}

/// `region`'s faces still labelled `label`, refitted from its primitive as the boundary step's
/// refit does, and tested; `None` without faces.
fn refitted(
    ctx: &Context<'_>,
    noise: &NoiseModel,
    region: &FittedRegion,
    label: u32,
    face_label: &[u32],
) -> Option<FittedRegion> {
    let faces: Vec<u32> =
        region.faces.iter().copied().filter(|&f| face_label[f as usize] == label).collect();
    if faces.is_empty() {
        return None;
    }
    let vertices = ctx.vertices_of(&faces);
    let points = super::union::sample_points(ctx, &vertices, ctx.options.fit_points);
    let shape = region.shape.and_then(|s| super::union::fit_points(ctx, &[s], &points));
    let mut refit = ctx.region_with(faces, vertices, shape);
    ctx.test(&mut refit, noise);
    Some(refit)
}

/// The boundary energy: the regions' primitives and scales, and the Potts weight.
struct Energy<'a> {
    ctx: &'a Context<'a>,
    /// The primitive of every movable region ([`FittedRegion::movable`]), else `None`.
    shapes: Vec<Option<Prepared>>,
    scales: Vec<FaceScales>,
    mesh: FaceScales,
    /// While a failing region is released ([`release_failing`]): its label; the moves' bands
    /// then hold only its faces.
    release: Option<u32>,
}

/// One alpha-expansion move's graph: band faces, their two costs, and the pair edges.
struct Move {
    band: Vec<u32>,
    /// Data cost of each band face under alpha (without the Potts terms).
    alpha_cost: Vec<f64>,
    keep: Vec<f64>,
    take: Vec<f64>,
    pairs: Vec<(usize, usize, f64)>,
}

/// State kept across the moves of one [`relabel`] call: the band numbering, each face's data
/// cost under its current label and the flow graph's buffers. The regions' primitives and
/// scales do not change within the call (they are refitted after it), so a face's cost under
/// its own label is computed once, however many bands it falls in, and a face that takes
/// alpha keeps the cost it was moved with.
struct Workspace {
    node_of: BandNodes,
    /// [`Energy::data`] of each face under its label.
    keep: CostCache,
    /// [`Energy::take_cost`] of each face for the alpha of its last band.
    take: CostCache,
    flow: FlowGraph,
}

impl Workspace {
    fn new(faces: usize) -> Self {
        Workspace {
            node_of: BandNodes(vec![0; faces]),
            keep: CostCache::new(faces),
            take: CostCache::new(faces),
            flow: FlowGraph::new(0),
        }
    }
}

/// Band node of each face in the current move, stored plus one: 0 outside the band, so that
/// the zeroed allocation stays unmapped where no band reaches.
struct BandNodes(Vec<u32>);

impl BandNodes {
    #[inline]
    fn get(&self, f: u32) -> Option<usize> {
        self.0[f as usize].checked_sub(1).map(|node| node as usize)
    }

    /// Number face f as band node `node` (< `u32::MAX`: a band has fewer nodes than faces).
    #[inline]
    fn set(&mut self, f: u32, node: usize) {
        self.0[f as usize] = node as u32 + 1;
    }

    #[inline]
    fn clear(&mut self, f: u32) {
        self.0[f as usize] = 0;
    }
}

/// One cost per face with the label it was evaluated for. Labels and costs are separate
/// arrays (12 bytes a face, not a padded 16-byte pair), and a label is stored plus one so that
/// an entry never evaluated is zero: the zeroed allocation stays unmapped, out of the resident
/// memory, where no band reaches.
struct CostCache {
    label_plus_one: Vec<u32>,
    cost: Vec<f64>,
}

impl CostCache {
    fn new(faces: usize) -> Self {
        CostCache { label_plus_one: vec![0; faces], cost: vec![0.0; faces] }
    }

    /// Whether face f's cost was evaluated for label l.
    #[inline]
    fn holds(&self, f: u32, l: u32) -> bool {
        self.label_plus_one[f as usize] == l + 1
    }

    #[inline]
    fn set(&mut self, f: u32, l: u32, cost: f64) {
        self.label_plus_one[f as usize] = l + 1;
        self.cost[f as usize] = cost;
    }

    /// Face f's last evaluated cost.
    #[inline]
    fn cost(&self, f: u32) -> f64 {
        self.cost[f as usize]
    }
}

/// Band faces per parallel task of the cost evaluation (a few microseconds of work each).
const COST_CHUNK: usize = 256;

/// Cost of a face taking a label whose primitive does not explain it: finite (the flow's
/// capacities stay finite) but above any energy the moves can reach, so the face keeps its label.
const UNEXPLAINED: f64 = 1e12;

impl<'a> Energy<'a> {
    fn new(ctx: &'a Context<'a>, noise: &NoiseModel, regions: &[FittedRegion]) -> Self {
        let shapes: Vec<Option<Prepared>> = regions
            .iter()
            .map(|r| if r.movable() { r.shape.map(|s| s.prepared()) } else { None })
            .collect();
        let (scales, mesh) = face_scales(ctx, noise, regions, &shapes);
        Energy { ctx, shapes, scales, mesh, release: None }
    }

    /// Data cost of face f under label l (module doc).
    fn data(&self, f: usize, l: u32) -> f64 {
        let (d, a) = self.deviations(f, l);
        self.cost(l, d, a)
    }

    /// Distance and angle of face f to label l's primitive.
    fn deviations(&self, f: usize, l: u32) -> (f64, f64) {
        let shape = self.shapes[l as usize].as_ref().expect("band labels have a shape");
        data_terms(self.ctx, shape, centroid(self.ctx, f), self.ctx.face_normals[f])
    }

    /// Truncated squared deviations over l's scales plus the scales' log normalisation.
    fn cost(&self, l: u32, d: f64, a: f64) -> f64 {
        let s = self.scales[l as usize];
        let cap = CLIP_SIGMAS * CLIP_SIGMAS;
        let clipped = (d / s.distance).powi(2).min(cap) + (a / s.angle).powi(2).min(cap);
        clipped
            + 2.0 * (s.distance / self.mesh.distance).ln()
            + 2.0 * (s.angle / self.mesh.angle).ln()
    }

    /// Data cost of face f taking alpha: [`Self::data`] when alpha's primitive explains the
    /// face (distance and angle both within `CLIP_SIGMAS` of its scales), else [`UNEXPLAINED`].
    /// A face no primitive explains costs the clipped maximum under every label, so without
    /// this only the Potts term would decide where it goes: on abc_FlatTargetv3 the narrow
    /// B-rep strips beside the fillets then moved from the planes into the fillets as whole
    /// rows (fillets 0.86-0.92 pure, 22 -> 28 regions), which no data supported.
    fn take_cost(&self, f: usize, alpha: u32) -> f64 {
        let s = self.scales[alpha as usize];
        let (d, a) = self.deviations(f, alpha);
        if d.abs() < CLIP_SIGMAS * s.distance && a < CLIP_SIGMAS * s.angle {
            self.cost(alpha, d, a)
        } else {
            UNEXPLAINED
        }
    }

    /// One alpha-expansion move (Boykov, Veksler and Zabih 2001; PEARL's step): every band
    /// face either keeps its label or takes `alpha`, whichever assignment of the whole band
    /// has the lowest energy, found as a minimum cut. A whole row of bleeding faces can move
    /// at once, which single-face moves (ICM) cannot do when each face alone is ambiguous.
    /// Appends the faces that took `alpha` (with their old label) to `changed`.
    fn expand(
        &self,
        alpha: u32,
        seeds: &[u32],
        face_label: &mut [u32],
        work: &mut Workspace,
        changed: &mut Vec<(u32, u32)>,
    ) {
        let band = self.band(alpha, seeds, face_label, &mut work.node_of);
        if band.is_empty() {
            return;
        }
        self.evaluate_keep_costs(&band, face_label, &mut work.keep);
        let take = self.take_costs(alpha, &band, &mut work.take);
        let graph = self.move_graph(alpha, band, take, face_label, work);
        let flow = &mut work.flow;
        flow.reset(graph.band.len());
        for (p, (&k, &t)) in graph.keep.iter().zip(&graph.take).enumerate() {
            let low = k.min(t);
            flow.add_terminal(p, k - low, t - low);
        }
        for &(p, q, w) in &graph.pairs {
            flow.add_pair(p, q, w);
        }
        let cut = flow.min_cut_sink_side();
        for ((&f, &t), &cost) in graph.band.iter().zip(&cut).zip(&graph.alpha_cost) {
            work.node_of.clear(f);
            if t {
                work.keep.set(f, alpha, cost);
                changed.push((f, face_label[f as usize]));
                face_label[f as usize] = alpha;
            }
        }
    }

    /// Evaluate, in parallel, each band face's data cost under its own label where no earlier
    /// move did. A cost is a function of (face, label) alone, so the values do not depend on
    /// which move or thread computed them.
    fn evaluate_keep_costs(&self, band: &[u32], face_label: &[u32], keep: &mut CostCache) {
        let missing: Vec<u32> =
            band.iter().copied().filter(|&f| !keep.holds(f, face_label[f as usize])).collect();
        let values: Vec<f64> = missing
            .par_iter()
            .with_min_len(COST_CHUNK)
            .map(|&f| self.data(f as usize, face_label[f as usize]))
            .collect();
        for (&f, v) in missing.iter().zip(values) {
            keep.set(f, face_label[f as usize], v);
        }
    }

    /// Each band face's [`Self::take_cost`] for alpha, evaluated in parallel where the face's
    /// last band was not alpha's: a face's cost for a label is fixed within the call, and a
    /// later cycle's move of alpha reaches mostly the faces its earlier move did.
    fn take_costs(&self, alpha: u32, band: &[u32], cache: &mut CostCache) -> Vec<f64> {
        let missing: Vec<u32> = band.iter().copied().filter(|&f| !cache.holds(f, alpha)).collect();
        let values: Vec<f64> = missing
            .par_iter()
            .with_min_len(COST_CHUNK)
            .map(|&f| self.take_cost(f as usize, alpha))
            .collect();
        for (&f, v) in missing.iter().zip(values) {
            cache.set(f, alpha, v);
        }
        band.iter().map(|&f| cache.cost(f)).collect()
    }

    /// Faces within [`REACH_ROWS`] rows of `alpha`'s border faces (breadth first over faces
    /// of other movable labels), numbered in `node_of` in the order found.
    fn band(
        &self,
        alpha: u32,
        seeds: &[u32],
        face_label: &[u32],
        node_of: &mut BandNodes,
    ) -> Vec<u32> {
        let neighbors = &self.ctx.topology.face_neighbors;
        let mut band: Vec<u32> = Vec::new();
        let mut frontier: Vec<u32> =
            seeds.iter().copied().filter(|&f| face_label[f as usize] == alpha).collect();
        for _row in 0..REACH_ROWS {
            let mut next = Vec::new();
            for &f in &frontier {
                for &g in neighbors.row(f as usize) {
                    let l = face_label[g as usize];
                    let open = l != alpha
                        && self.shapes[l as usize].is_some()
                        && self.release.map_or(true, |r| r == l);
                    if open && node_of.get(g).is_none() {
                        node_of.set(g, band.len());
                        band.push(g);
                        next.push(g);
                    }
                }
            }
            frontier = next;
        }
        band
    }

    /// Costs of keeping / taking alpha per band face, with the Potts terms: a pair of band
    /// faces p < q (labels lp, lq) costs A = lambda [lp != lq] when both keep, lambda when one
    /// takes alpha, 0 when both do. Written as unary parts plus `(2 lambda - A)` paid when p
    /// keeps and q takes (Kolmogorov and Zabih 2004); a neighbour outside the band is fixed.
    fn move_graph(
        &self,
        alpha: u32,
        band: Vec<u32>,
        alpha_cost: Vec<f64>,
        face_label: &[u32],
        work: &Workspace,
    ) -> Move {
        let lambda = self.ctx.options.smoothness;
        let potts = |a: u32, b: u32| if a != b { lambda } else { 0.0 };
        let node_of = &work.node_of;
        let mut keep: Vec<f64> = band.iter().map(|&f| work.keep.cost(f)).collect();
        let mut take = alpha_cost.clone();
        let mut pairs = Vec::new();
        for (p, &f) in band.iter().enumerate() {
            let lp = face_label[f as usize];
            for &g in self.ctx.topology.face_neighbors.row(f as usize) {
                let lq = face_label[g as usize];
                match node_of.get(g) {
                    None => {
                        keep[p] += potts(lp, lq);
                        take[p] += potts(alpha, lq);
                    }
                    Some(q) if q > p => {
                        let a = potts(lp, lq);
                        take[p] += lambda - a;
                        take[q] -= lambda;
                        pairs.push((p, q, 2.0 * lambda - a));
                    }
                    Some(_) => {}
                }
            }
        }
        Move { band, alpha_cost, keep, take, pairs }
    }
}

/// Labels whose expansion may find a move after the `changed` faces (face, old label) moved:
/// the old and new labels of those faces and of their neighbours. Any other label's move
/// graph is unchanged, and its last move left it optimal, so its expansion is skipped.
fn labels_near(
    ctx: &Context<'_>,
    face_label: &[u32],
    changed: &[(u32, u32)],
    count: usize,
) -> Vec<bool> {
    let mut dirty = vec![false; count];
    for &(f, old) in changed {
        dirty[old as usize] = true;
        dirty[face_label[f as usize] as usize] = true;
        for &g in ctx.topology.face_neighbors.row(f as usize) {
            dirty[face_label[g as usize] as usize] = true;
        }
    }
    dirty
}

/// Faces with a neighbour of another label, grouped by their label (ascending within each).
/// The scan of every face is parallel; rayon's collect keeps the faces in order.
fn border_faces_by_label(ctx: &Context<'_>, face_label: &[u32], count: usize) -> Vec<Vec<u32>> {
    let border: Vec<u32> = (0..face_label.len() as u32)
        .into_par_iter()
        .filter(|&f| on_border(ctx, face_label, f as usize))
        .collect();
    let mut groups = vec![Vec::new(); count];
    for f in border {
        groups[face_label[f as usize] as usize].push(f);
    }
    groups
}

fn on_border(ctx: &Context<'_>, face_label: &[u32], f: usize) -> bool {
    ctx.topology.face_neighbors.row(f).iter().any(|&g| face_label[g as usize] != face_label[f])
}

/// Centroid of face f, computed where it is needed: a table of them was 24 bytes a face
/// at the segmentation's peak memory, for three vertex reads beside a primitive's distance.
fn centroid(ctx: &Context<'_>, f: usize) -> Vec3 {
    let v = ctx.mesh.vertices();
    let [p, q, r] = ctx.mesh.faces()[f].map(|i| v[i as usize]);
    [0, 1, 2].map(|k| (p[k] + q[k] + r[k]) / 3.0)
}

/// Unit normal of the primitive at `p` (central differences of the distance), or `None`.
pub(super) fn shape_normal(shape: &Prepared, p: Vec3, step: f64) -> Option<Vec3> {
    normalized(shape.distance_differences(p, step))
}

/// Squared distance and angle over their scales, both truncated.
fn data_terms(ctx: &Context<'_>, shape: &Prepared, centroid: Vec3, normal: Vec3) -> (f64, f64) {
    let d = shape.distance(centroid);
    let step = 1e-3 * ctx.topology.mean_edge_length;
    let a = match shape_normal(shape, centroid, step) {
        Some(n) => dot(n, normal).abs().min(1.0).acos(),
        None => std::f64::consts::FRAC_PI_2,
    };
    (d, if a.is_finite() { a } else { std::f64::consts::FRAC_PI_2 })
}

/// Scales of the data term per region: the RMS distance and angle of the region's own faces
/// (strided subsample), at least the mesh's (count-weighted median over the regions, floored by
/// the tessellation). A coarse primitive (a hole wall of a few facets) explains its own faces
/// at its own chord error, and keeps them.
fn face_scales(
    ctx: &Context<'_>,
    noise: &NoiseModel,
    regions: &[FittedRegion],
    shapes: &[Option<Prepared>],
) -> (Vec<FaceScales>, FaceScales) {
    let per_region: Vec<Option<(f64, f64, f64)>> = regions
        .par_iter()
        .zip(shapes.par_iter())
        .map(|(r, shape)| {
            let shape = shape.as_ref()?;
            let stride = r.faces.len().div_ceil(ctx.options.fit_points.max(1)).max(1);
            let (mut dd, mut aa, mut n) = (0.0, 0.0, 0.0);
            for &f in r.faces.iter().step_by(stride) {
                let f = f as usize;
                let (d, a) = data_terms(ctx, shape, centroid(ctx, f), ctx.face_normals[f]);
                dd += d * d;
                aa += a * a;
                n += 1.0;
            }
            (n >= 1.0).then(|| ((dd / n).sqrt(), (aa / n).sqrt(), r.faces.len() as f64))
        })
        .collect();
    let counted = || per_region.iter().flatten();
    let mut d: Vec<(f64, f64)> = counted().map(|x| (x.0, x.2)).collect();
    let mut a: Vec<(f64, f64)> = counted().map(|x| (x.1, x.2)).collect();
    let e = ctx.topology.mean_edge_length;
    let angle_floor = 4.0 * noise.floor / e;
    let mesh = FaceScales {
        distance: weighted_median(&mut d).unwrap_or(0.0).max(noise.floor),
        angle: weighted_median(&mut a).unwrap_or(0.0).max(angle_floor),
    };
    let out: Vec<FaceScales> = per_region
        .iter()
        .map(|x| match x {
            Some((dr, ar, _)) => {
                FaceScales { distance: dr.max(mesh.distance), angle: ar.max(mesh.angle) }
            }
            None => mesh,
        })
        .collect();
    (out, mesh)
}
