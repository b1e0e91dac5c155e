//! Segmentation by curvature histogram analysis (Section 4.1): edge extraction from histogram
//! valleys, region growing on triangles, recursion, then edge faces handed back to regions.
//!
//! # The algorithm, as implemented
//!
//! 1. **Driving value** (per vertex, normalized by the mean edge length): by default the mean
//!    curvature ([`Driver::Mean`], the paper's), best in F1 on the synthetic set against the
//!    signed and absolute largest principal curvature (see `docs/segmentation.md`).
//! 2. **Scale** ([`choose_rings`]): the histogram chooses it. The dominant peak of the one-ring
//!    histogram is measured (its half width at half maximum on the side away from zero, the
//!    kernel's share removed); when that noise exceeds `noise_target` kernel widths, the ring
//!    count of the curvature estimator is raised, each ring dividing the noise by about 2.2
//!    (the segmentation pilot's measurement on the synthetic set), up to `max_rings`.
//! 3. **Edge extraction with multiple thresholds** (4.1.1, Fig. 12-13) at every recursion node:
//!    the KDE histogram of the node's vertex values, its robust peaks and valleys, the valleys
//!    at most `valley_fraction` of the dominant peak (one per gap between peaks,
//!    [`crate::analysis::significant_valleys`]). Each interval between consecutive thresholds
//!    that holds a histogram peak is homogeneous ("uniform"); intervals without a peak are
//!    tails and transitions ("edge"). With `multiple_thresholds = false` only the extreme pair
//!    of thresholds is used: the paper's literal two-threshold edge extraction.
//! 4. **Region growing** (4.1.2): a face takes the class its majority of vertices holds (two of
//!    three; otherwise edge); connected faces of one class, across shared edges, form a
//!    candidate region. Linear time (breadth-first search over the face adjacency CSR).
//! 5. **Real regions.** A candidate is real when at least `min_region_faces` of its faces lie
//!    more than `erosion` face steps inside it (default 2), and when at most 2% of its inner
//!    edges are sharp (a band of intermediate curvature along a crease holds the crease):
//!    thin strips of intermediate curvature along edges are not regions.
//! 6. **Recursion** (4.1.3): a node with at least two real regions is split and each real region
//!    is segmented again with its own histogram; where the driving value does not split a node,
//!    a second one is tried ([`Driver::secondary_values`]); otherwise the node is a leaf, one
//!    final region. Curvature is computed once on the whole mesh and reused (the submeshes'
//!    cores are away from their borders, where a recomputation would differ). Where neither
//!    splits and more than 2% of the node's inner edges are creases, the node is split into its
//!    crease-bounded patches of any size (`crease_split`; sparse CAD tessellations, whose
//!    vertices all lie on creases, are segmented by this). `max_depth` is a safeguard. The
//!    subtrees of the root's children run in parallel.
//! 7. **Edge faces handed back** (unless `keep_edges`), seeded region growing (Adams and
//!    Bischof) in four steps: (a) bounded: only across smooth edges and only faces whose value
//!    lies in the region's homogeneous interval; (b) leftover smooth patches that meet the
//!    regions mostly across sharp edges become regions (narrow primitives between creases,
//!    `flat_islands`); (c) unbounded, cost `|value(face) - mean value(region)|` plus the angle
//!    between the face's normal and that of the face it is reached from, minimax path key: a
//!    tangent boundary ends half-way in curvature, a sharp edge at the crease; (d) coplanar
//!    sibling pieces merged (`merge_coplanar_siblings`). Faces no region reaches form regions
//!    of their own, so the result is a partition. (e) Regions below a crease split are cut
//!    along creases again (`split_regions_along_creases`).
//!
//! Everything is deterministic: the parallel parts (curvature, KDE, subtrees) are thread-count
//! independent (fixed chunking, results joined in a fixed order), the rest runs in a fixed
//! order with total-order tie breaks.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use rayon::prelude::*;

use crate::analysis::{peaks_and_valleys, significant_valleys};
use crate::curvature::{self, Curvature, CurvatureOptions};
use crate::error::{Error, Result};
use crate::histogram::{kde, Histogram, HistogramSpec};
use crate::mesh::vec3::{cross, norm, sub};
use crate::mesh::Mesh;
use crate::normals::NormalWeighting;
pub use crate::refine::RefineMode;
use crate::topology::{Csr, Topology};

/// Which normalized curvature drives the thresholds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Driver {
    /// `max(|kmin|, |kmax|)`: one-sided, strongest on cylinders and fillets.
    AbsMax,
    /// The principal curvature of largest magnitude, with its sign (convex positive).
    SignedMax,
    /// Mean curvature `(kmin + kmax) / 2`, the paper's histogram.
    Mean,
}

impl Driver {
    /// The value tried where the driving one does not split a node (a sphere and a cylinder of
    /// one radius share their largest curvature, not the other): for [`Driver::SignedMax`] and
    /// [`Driver::AbsMax`] the other principal curvature (the smaller in magnitude; absolute for
    /// AbsMax), for [`Driver::Mean`] the signed largest one.
    pub fn secondary_values(self, curvature: &Curvature, mean_edge: f64) -> Option<Vec<f64>> {
        let pick = |a: f64, b: f64| -> f64 {
            let (smaller, larger) = if a.abs() > b.abs() { (b, a) } else { (a, b) };
            match self {
                Driver::AbsMax => smaller.abs(),
                Driver::SignedMax => smaller,
                Driver::Mean => larger,
            }
        };
        Some(
            curvature
                .kmin
                .par_iter()
                .zip(&curvature.kmax)
                .map(|(&a, &b)| pick(a, b) * mean_edge)
                .collect(),
        )
    }

    /// Per-vertex driving values, multiplied by `mean_edge` (NaN where curvature is NaN).
    pub fn values(self, curvature: &Curvature, mean_edge: f64) -> Vec<f64> {
        curvature
            .kmin
            .par_iter()
            .zip(&curvature.kmax)
            .map(|(&a, &b)| {
                let v = match self {
                    Driver::AbsMax => a.abs().max(b.abs()),
                    Driver::SignedMax => {
                        if a.abs() > b.abs() {
                            a
                        } else {
                            b
                        }
                    }
                    Driver::Mean => 0.5 * (a + b),
                };
                v * mean_edge
            })
            .collect()
    }
}

/// Options of [`segment`] and [`segment_values`]. Lengths are in mesh graph steps (rings, face
/// steps), curvatures normalized by the mean edge length: nothing depends on the mesh's scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentationOptions {
    /// Curvature driving the thresholds. Default [`Driver::Mean`], the paper's (measured best
    /// in F1 up to noise 0.15, see `docs/segmentation.md`).
    pub driver: Driver,
    /// Histogram bins, range and kernel width (normalized units). Default the paper's
    /// 1001 bins over [-2, 2], h = 0.01.
    pub histogram: HistogramSpec,
    /// Half-width in bins of the robust extremum window (Sec. 3.2.1). Default 3.
    pub window: usize,
    /// Valleys deeper than this fraction of the dominant peak may be thresholds. Default 0.3.
    /// Raising it accepts shallower valleys (more splits, more noise splits).
    pub valley_fraction: f64,
    /// Every valley pair as thresholds (Fig. 13); `false`: only the extreme pair (Fig. 12).
    pub multiple_thresholds: bool,
    /// Curvature estimator rings; `None` = chosen from the histogram ([`choose_rings`]).
    pub rings: Option<usize>,
    /// Noise the scale choice aims at, in kernel widths h. Default 1.5 (the paper warns the
    /// analysis breaks down when the curvature noise nears h; measured on the synthetic set,
    /// 1.0 picks one ring more than needed at noise 0.05 and 0.15 and loses 0.03-0.04 F1, 1.5
    /// and 2.0 choose the same rings, 3.0 too few). Lowering it picks wider rings.
    pub noise_target: f64,
    /// Upper limit of the chosen ring count. Default 5.
    pub max_rings: usize,
    /// Vertex normal weighting of the curvature estimator. Default Max.
    pub normal_weighting: NormalWeighting,
    /// A candidate region is real when at least this many of its faces are more than
    /// `erosion` face steps from its border. Default 10; raising it drops small features.
    pub min_region_faces: usize,
    /// Face steps of the interior test; `None` = [`DEFAULT_EROSION`] (2).
    pub erosion: Option<usize>,
    /// Recursion depth limit (the root has depth 0). Default 12; a safeguard only.
    pub max_depth: usize,
    /// Leave edge faces unassigned (label -1) instead of handing them back to regions.
    pub keep_edges: bool,
    /// Hand edge faces back in two passes: first only faces whose value lies in the
    /// homogeneous interval a region was found in; connected leftovers of at least
    /// `min_region_faces` faces then become regions of their own (narrow fillets, chamfers and
    /// strips whose every vertex is near an edge), the rest join the most similar neighbour.
    pub bounded_growth: bool,
    /// Where the driving curvature does not split a node, try the other principal curvature
    /// ([`Driver::secondary_values`]). Default true.
    pub secondary_split: bool,
    /// Where the histogram does not split a node (or the node is too small for one) and more
    /// than 2% of its inner edges are creases (normal angle above `20 deg + 8 x` the lower
    /// quartile of the angles), split it into its crease-bounded patches, whatever their size;
    /// regions below such a split are cut along creases again after the hand-back. Default true; what makes sparse CAD
    /// tessellations (planes of a few long triangles, no vertex off a crease) segmentable. No
    /// effect on the synthetic set's dense meshes at noise 0-0.3 but for the striped variant.
    pub crease_split: bool,
    /// Verify and refine the regions by fitted primitives ([`crate::refine`]): merge, move
    /// boundaries, type free forms "other". Default [`RefineMode::Fit`]; `None` is the paper's
    /// histogram-only segmentation. Ignored with `keep_edges`.
    pub refine: RefineMode,
    /// Options of the refinement (merge, boundary step, smoothness weight).
    pub refine_options: crate::refine::RefineOptions,
}

impl Default for SegmentationOptions {
    fn default() -> Self {
        SegmentationOptions {
            driver: Driver::Mean,
            histogram: HistogramSpec::default(),
            window: 3,
            valley_fraction: crate::analysis::DEFAULT_VALLEY_FRACTION,
            multiple_thresholds: true,
            rings: None,
            noise_target: 1.5,
            max_rings: 5,
            normal_weighting: NormalWeighting::Max,
            min_region_faces: 10,
            erosion: None,
            max_depth: 12,
            keep_edges: false,
            bounded_growth: true,
            secondary_split: true,
            crease_split: true,
            refine: RefineMode::Fit,
            refine_options: crate::refine::RefineOptions::default(),
        }
    }
}

impl SegmentationOptions {
    fn validate(&self) -> Result<()> {
        let invalid = |m: String| Err(Error::InvalidParameter(m));
        if !(self.valley_fraction > 0.0 && self.valley_fraction <= 1.0) {
            return invalid(format!(
                "valley_fraction must be in (0, 1], got {}",
                self.valley_fraction
            ));
        }
        if !(self.noise_target > 0.0 && self.noise_target.is_finite()) {
            return invalid(format!("noise_target must be positive, got {}", self.noise_target));
        }
        if self.rings == Some(0) {
            return invalid("rings must be at least 1".into());
        }
        if self.max_rings == 0 || self.max_rings > 16 {
            return invalid(format!("max_rings must be in [1, 16], got {}", self.max_rings));
        }
        if self.min_region_faces == 0 {
            return invalid("min_region_faces must be at least 1".into());
        }
        if self.histogram.bins > 100_000 {
            return invalid(format!(
                "histogram bins must be at most 100000, got {}",
                self.histogram.bins
            ));
        }
        // The histogram checks its own spec; run them now for a clear early error.
        kde(&[], &self.histogram).map(|_| ())
    }
}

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

/// One step of the recursion (Fig. 26): the submesh, its histogram summary and thresholds.
#[derive(Debug, Clone, PartialEq)]
pub struct TreeNode {
    pub id: usize,
    pub parent: Option<usize>,
    pub depth: usize,
    pub face_count: usize,
    pub vertex_count: usize,
    /// The thresholds below are in the secondary driving value (the primary did not split).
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

/// A final region with its neighbours in the region adjacency graph.
#[derive(Debug, Clone, PartialEq)]
pub struct Region {
    pub label: u32,
    pub face_count: usize,
    /// Faces before the edge faces were handed back.
    pub core_face_count: usize,
    pub area: f64,
    pub vertex_count: usize,
    /// Mean driving value of its core faces (normalized).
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
    /// Estimated noise of the one-ring driving value and of the one used, in units of h
    /// (NaN when not measured).
    pub noise_one_ring: f64,
    pub noise_used: f64,
    /// Per-vertex driving values used (normalized).
    pub values: Vec<f64>,
    /// What the fit-verified refinement did (`None` with `refine: None`); its `labels` are
    /// moved into `labels` above and left empty here.
    pub refinement: Option<crate::refine::Refinement>,
}

/// Noise of the dominant peak of a histogram, in the histogram's units: the half width at half
/// maximum on the side away from zero (the folded side of a one-sided value is cut), divided by
/// `sqrt(2 ln 2)`, with the kernel's variance removed. NaN for an empty histogram.
pub fn dominant_peak_noise(histogram: &Histogram, bandwidth: f64) -> f64 {
    let d = &histogram.density;
    let Some((top, &peak)) = d.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)) else {
        return f64::NAN;
    };
    if peak.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return f64::NAN;
    }
    let half = 0.5 * peak;
    let outward_right = histogram.centers[top] >= 0.0;
    let mut i = top;
    let crossing = if outward_right {
        while i + 1 < d.len() && d[i] > half {
            i += 1;
        }
        interpolate_crossing(histogram, i - 1, i, half)
    } else {
        while i > 0 && d[i] > half {
            i -= 1;
        }
        interpolate_crossing(histogram, i + 1, i, half)
    };
    let hwhm = (crossing - histogram.centers[top]).abs();
    let sigma = hwhm / (2.0 * std::f64::consts::LN_2).sqrt();
    (sigma * sigma - bandwidth * bandwidth).max(0.0).sqrt()
}

fn interpolate_crossing(h: &Histogram, inside: usize, outside: usize, level: f64) -> f64 {
    let (a, b) = (h.density[inside], h.density[outside]);
    let t = if a != b { ((a - level) / (a - b)).clamp(0.0, 1.0) } else { 0.0 };
    h.centers[inside] + t * (h.centers[outside] - h.centers[inside])
}

/// Measured noise reduction of the driving value per extra ring (synthetic set, planar faces).
const NOISE_REDUCTION_PER_RING: f64 = 2.2;

/// The ring count the histogram asks for: from the one-ring noise of the dominant peak,
/// `1 + ceil(log(noise / target) / log(2.2))`, clamped to `[1, max_rings]`. Returns
/// (rings, one-ring noise in units of h).
pub fn choose_rings(
    one_ring_values: &[f64],
    options: &SegmentationOptions,
) -> Result<(usize, f64)> {
    let h = options.histogram.bandwidth;
    let histogram = kde(one_ring_values, &options.histogram)?;
    let noise = dominant_peak_noise(&histogram, h) / h;
    // NaN noise (an empty histogram) keeps one ring too.
    if noise.is_nan() || noise <= options.noise_target {
        return Ok((1, noise));
    }
    let extra = ((noise / options.noise_target).ln() / NOISE_REDUCTION_PER_RING.ln()).ceil();
    let rings = (1.0 + extra).clamp(1.0, options.max_rings as f64) as usize;
    Ok((rings, noise))
}

/// Whole segmentation: curvature (scale chosen from the histogram unless `options.rings` is
/// set), driving values, then [`segment_values`].
pub fn segment(
    mesh: &Mesh,
    topology: &Topology,
    options: &SegmentationOptions,
) -> Result<Segmentation> {
    options.validate()?;
    let mean_edge = topology.mean_edge_length;
    if !(mean_edge > 0.0 && mean_edge.is_finite()) {
        return Err(Error::InvalidParameter("mesh has no edge of positive length".into()));
    }
    let curvature_at = |rings: usize| {
        curvature::compute(
            mesh,
            topology,
            &CurvatureOptions { rings, normal_weighting: options.normal_weighting },
        )
    };
    let (rings, noise_one_ring, curvature) = match options.rings {
        Some(rings) => (rings, f64::NAN, curvature_at(rings)?),
        None => {
            let one_ring = curvature_at(1)?;
            let (rings, noise) =
                choose_rings(&options.driver.values(&one_ring, mean_edge), options)?;
            let chosen = if rings == 1 { one_ring } else { curvature_at(rings)? };
            (rings, noise, chosen)
        }
    };
    let values = options.driver.values(&curvature, mean_edge);
    let secondary = if options.secondary_split {
        options.driver.secondary_values(&curvature, mean_edge)
    } else {
        None
    };
    let noise_used = if rings == 1 && !noise_one_ring.is_nan() {
        noise_one_ring
    } else {
        let histogram = kde(&values, &options.histogram)?;
        dominant_peak_noise(&histogram, options.histogram.bandwidth) / options.histogram.bandwidth
    };
    let mut result = segment_values(mesh, topology, &values, secondary.as_deref(), rings, options)?;
    result.noise_one_ring = noise_one_ring;
    result.noise_used = noise_used;
    result.values = values;
    if options.refine == RefineMode::Fit && !options.keep_edges {
        crate::refine::apply(mesh, topology, &curvature, &options.refine_options, &mut result)?;
    }
    Ok(result)
}

/// Face steps of the interior test by default. Measured on the synthetic set (mean over the
/// parts, F1 at noise 0 / 0.05 / 0.15): 1 step 0.915 / 0.844 / 0.558, 2 steps 0.937 / 0.871 /
/// 0.739, 3 steps 0.885 / 0.869 / 0.696, the ring count 0.915 / 0.867 / 0.696.
pub const DEFAULT_EROSION: usize = 2;

/// Largest share of a real region's inner edges that may be sharp (normal angle above the
/// smooth angle): far above the noise's share (under 0.1% at 0.15 mean edge on the synthetic
/// set) and far below a crease band's (one sharp edge per band width, 10-30%).
const MAX_SHARP_EDGE_SHARE: f64 = 0.02;

/// A homogeneous interval (lo, hi] of the driving value.
type Interval = (f64, f64);

/// A child of a split: its faces and the interval they were classified in.
type Child = (Vec<u32>, Interval);

/// Class of a vertex or face outside every homogeneous interval.
const EDGE: u16 = u16::MAX;
/// Component id of a face in no candidate region.
const NO_COMPONENT: u32 = u32::MAX;

/// Segmentation from given per-vertex driving values (normalized), and optionally secondary
/// values tried where the primary ones do not split a node. `rings` is the scale the values
/// were estimated at (reported in the result).
///
/// Errors: [`Error::LengthMismatch`] if `values` does not have one entry a vertex,
/// [`Error::InvalidParameter`] for invalid options.
pub fn segment_values(
    mesh: &Mesh,
    topology: &Topology,
    values: &[f64],
    secondary: Option<&[f64]>,
    rings: usize,
    options: &SegmentationOptions,
) -> Result<Segmentation> {
    options.validate()?;
    for (what, found) in
        [("values", Some(values.len())), ("secondary values", secondary.map(<[f64]>::len))]
    {
        if let Some(found) = found.filter(|&n| n != mesh.vertex_count()) {
            return Err(Error::LengthMismatch { what, expected: mesh.vertex_count(), found });
        }
    }
    if topology.face_neighbors.len() != mesh.face_count() {
        return Err(Error::InvalidParameter("topology does not belong to this mesh".into()));
    }
    let face_values: Vec<f64> = mesh
        .faces()
        .par_iter()
        .map(|f| f.iter().map(|&v| values[v as usize]).sum::<f64>() / 3.0)
        .collect();
    let face_normals = crate::normals::face_normals(mesh);
    let smooth_cos = smooth_angle_cosine(&face_normals, topology, LOOSE_SMOOTH_ANGLE);
    let tight_cos = smooth_angle_cosine(&face_normals, topology, TIGHT_SMOOTH_ANGLE);
    let crease_cos = angle_quantile_cosine(&face_normals, topology, CREASE_ANGLE, 0.25);
    let mut state = State::new(mesh, topology, values, options);
    state.face_normals = &face_normals;
    state.secondary = secondary;
    state.smooth_cos = smooth_cos;
    state.crease_cos = crease_cos;
    state.recurse();
    let State { tree, face_region, leaf_faces, leaf_intervals, .. } = state;
    let mut labels: Vec<i32> =
        face_region.iter().map(|&r| if r == NO_COMPONENT { -1 } else { r as i32 }).collect();
    let core_counts: Vec<usize> = leaf_faces.iter().map(|faces| faces.len()).collect();
    let mut region_values: Vec<f64> = leaf_faces
        .iter()
        .map(|faces| {
            let finite = faces.iter().map(|&f| face_values[f as usize]).filter(|v| v.is_finite());
            let (sum, count) = finite.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
            if count > 0 {
                sum / count as f64
            } else {
                f64::NAN
            }
        })
        .collect();
    let leaf_nodes: Vec<Option<usize>> = (0..leaf_faces.len())
        .map(|r| tree.iter().position(|n| n.region == Some(r as u32)))
        .collect();
    let mut nodes = leaf_nodes;
    let mut cores = core_counts;
    if !options.keep_edges {
        if options.bounded_growth {
            grow_back(
                topology,
                &face_values,
                &face_normals,
                &region_values,
                Some((&leaf_intervals, tight_cos)),
                &mut labels,
            );
            let first = region_values.len() as u32;
            let islands =
                flat_islands(&face_normals, topology, &mut labels, first, options.min_region_faces);
            // Mean value of each island, in one pass over the faces.
            let mut sums = vec![(0.0, 0usize); islands as usize];
            for (&label, &value) in labels.iter().zip(&face_values) {
                if label >= first as i32 && value.is_finite() {
                    let entry = &mut sums[(label - first as i32) as usize];
                    *entry = (entry.0 + value, entry.1 + 1);
                }
            }
            for (sum, n) in sums {
                nodes.push(None);
                cores.push(0);
                region_values.push(if n > 0 { sum / n as f64 } else { f64::NAN });
            }
        }
        grow_back(topology, &face_values, &face_normals, &region_values, None, &mut labels);
        let islands = label_islands(topology, &mut labels, region_values.len() as u32, 1);
        for _ in 0..islands {
            nodes.push(None);
            cores.push(0);
            region_values.push(f64::NAN);
        }
        let siblings: Vec<Option<(usize, (f64, f64))>> = nodes
            .iter()
            .enumerate()
            .map(|(r, node)| {
                let parent = tree[(*node)?].parent?;
                Some((parent, *leaf_intervals.get(r)?))
            })
            .collect();
        let merged =
            merge_coplanar_siblings(&face_normals, topology, &mut labels, &siblings, smooth_cos);
        region_values = regroup(&merged, &region_values, |a, b| if a.is_nan() { b } else { a });
        cores = regroup(&merged, &cores, |a, b| a + b);
        nodes = regroup(&merged, &nodes, |a, b| a.or(b));
        if options.crease_split {
            // Regions below a crease split stay crease-bounded: the hand-back may have carried
            // edge faces of a patch's histogram split across a crease.
            let below_creases: Vec<bool> = nodes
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
                .collect();
            let origin = split_regions_along_creases(
                &face_normals,
                topology,
                &mut labels,
                &below_creases,
                crease_cos,
            );
            for old in origin {
                region_values.push(region_values[old]);
                cores.push(0);
                nodes.push(None);
            }
        }
    }
    let regions = region_table(mesh, topology, &labels, &region_values, &cores, &nodes);
    Ok(Segmentation {
        labels,
        regions,
        tree,
        rings,
        noise_one_ring: f64::NAN,
        noise_used: f64::NAN,
        values: Vec::new(),
        refinement: None,
    })
}

/// Scratch of the recursion: per-face and per-vertex arrays reused by every node.
struct State<'a> {
    mesh: &'a Mesh,
    topology: &'a Topology,
    values: &'a [f64],
    secondary: Option<&'a [f64]>,
    options: &'a SegmentationOptions,
    erosion: usize,
    /// Node id a face currently belongs to (for in-node adjacency tests).
    face_node: Vec<u32>,
    face_class: Vec<u16>,
    face_component: Vec<u32>,
    face_depth: Vec<u16>,
    vertex_stamp: Vec<u32>,
    vertex_class: Vec<u16>,
    /// Final leaf region of each face (NO_COMPONENT = edge face).
    face_region: Vec<u32>,
    leaf_faces: Vec<Vec<u32>>,
    /// The homogeneous interval each leaf's faces were classified in.
    leaf_intervals: Vec<(f64, f64)>,
    tree: Vec<TreeNode>,
    /// Face normals and the smooth-edge cosine of [`smooth_angle_cosine`] (the crease test).
    face_normals: &'a [crate::Vec3],
    smooth_cos: f64,
    /// Cosine of the crease angle ([`CREASE_ANGLE`]) of the crease split.
    crease_cos: f64,
    /// Stamp of the next node analysed with this scratch (unique per scratch).
    next_stamp: u32,
}

/// The nodes (pre-order, local ids: the subtree's root is 0 and has no parent) and the leaves
/// (faces, interval, local node id, in pre-order) of one subtree of the recursion.
struct Subtree {
    nodes: Vec<TreeNode>,
    leaves: Vec<(Vec<u32>, Interval, usize)>,
}

impl<'a> State<'a> {
    /// A fresh scratch with the same inputs (for a worker thread).
    fn fork(&self) -> State<'a> {
        let mut state = State::new(self.mesh, self.topology, self.values, self.options);
        state.secondary = self.secondary;
        state.face_normals = self.face_normals;
        state.smooth_cos = self.smooth_cos;
        state.crease_cos = self.crease_cos;
        state
    }

    fn new(
        mesh: &'a Mesh,
        topology: &'a Topology,
        values: &'a [f64],
        options: &'a SegmentationOptions,
    ) -> Self {
        let (f, v) = (mesh.face_count(), mesh.vertex_count());
        State {
            mesh,
            topology,
            values,
            secondary: None,
            options,
            erosion: options.erosion.unwrap_or(DEFAULT_EROSION),
            face_node: vec![0; f],
            face_class: vec![EDGE; f],
            face_component: vec![NO_COMPONENT; f],
            face_depth: vec![0; f],
            vertex_stamp: vec![u32::MAX; v],
            vertex_class: vec![EDGE; v],
            face_region: vec![NO_COMPONENT; f],
            leaf_faces: Vec::new(),
            leaf_intervals: Vec::new(),
            face_normals: &[],
            smooth_cos: -1.0,
            crease_cos: -1.0,
            tree: Vec::new(),
            next_stamp: 1,
        }
    }

    /// Depth-first over the nodes, children in order: node ids and region labels follow the
    /// tree's pre-order. The root is analysed here; the subtrees of its children run in
    /// parallel (their faces are disjoint; each worker has its own scratch, and the results are
    /// joined in child order, so they do not depend on the thread count).
    fn recurse(&mut self) {
        let everything = (f64::NEG_INFINITY, f64::INFINITY);
        let all: Vec<u32> = (0..self.mesh.face_count() as u32).collect();
        let (root, children) = self.analyse_node(0, &all, None, 0, everything);
        self.tree.push(root);
        if children.is_empty() {
            self.add_leaf(all, everything, 0);
            return;
        }
        self.attach_children(children);
    }

    /// The subtrees of the root's children (computed in parallel), appended to the tree in
    /// child order, their leaves labelled in pre-order.
    fn attach_children(&mut self, children: Vec<Child>) {
        let subtrees = self.children_subtrees(children);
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
                self.add_leaf(faces, interval, node + base);
            }
        }
    }

    /// The children's subtrees, in child order, computed in contiguous chunks of children of
    /// about equal face counts, one chunk a worker.
    fn children_subtrees(&self, children: Vec<Child>) -> Vec<Subtree> {
        let workers = rayon::current_num_threads().max(1);
        let total: usize = children.iter().map(|(c, _)| c.len()).sum();
        let target = total.div_ceil(workers);
        let mut chunks: Vec<Vec<Child>> = vec![Vec::new()];
        let mut current = 0usize;
        for child in children {
            if current >= target && chunks.len() < workers {
                chunks.push(Vec::new());
                current = 0;
            }
            current += child.0.len();
            chunks.last_mut().expect("one chunk at least").push(child);
        }
        let per_chunk: Vec<Vec<Subtree>> = chunks
            .into_par_iter()
            .map(|chunk| {
                let mut state = self.fork();
                chunk
                    .into_iter()
                    .map(|(faces, interval)| state.subtree(faces, 1, interval))
                    .collect()
            })
            .collect();
        per_chunk.into_iter().flatten().collect()
    }

    /// Pre-order recursion from one node (local ids; see [`Subtree`]).
    fn subtree(&mut self, faces: Vec<u32>, depth: usize, interval: Interval) -> Subtree {
        let mut nodes: Vec<TreeNode> = Vec::new();
        let mut leaves = Vec::new();
        let mut stack: Vec<(Vec<u32>, Option<usize>, usize, Interval)> =
            vec![(faces, None, depth, interval)];
        while let Some((faces, parent, depth, interval)) = stack.pop() {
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

    fn add_leaf(&mut self, faces: Vec<u32>, interval: Interval, node: usize) {
        let label = self.leaf_faces.len() as u32;
        for &f in &faces {
            self.face_region[f as usize] = label;
        }
        self.tree[node].region = Some(label);
        self.leaf_faces.push(faces);
        self.leaf_intervals.push(interval);
    }

    /// One recursion step: returns the node and its children's faces (empty for a leaf).
    /// The primary driving value is tried first; when it does not split the node, the
    /// secondary one (the other principal curvature), if given.
    fn analyse_node(
        &mut self,
        id: usize,
        faces: &[u32],
        parent: Option<usize>,
        depth: usize,
        interval: (f64, f64),
    ) -> (TreeNode, Vec<Child>) {
        let stamp = self.next_stamp;
        self.next_stamp += 1;
        let mesh_faces = self.mesh.faces();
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
        let mut node = TreeNode {
            id,
            parent,
            depth,
            face_count: faces.len(),
            vertex_count: node_vertices.len(),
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
        };
        if faces.len() < 2 * self.options.min_region_faces {
            node.outcome = NodeOutcome::TooSmall;
            let children = self.crease_children(faces, stamp, interval, &mut node);
            return (node, children);
        }
        let primary = self.values;
        let mut children = self.split(primary, &node_vertices, faces, stamp, &mut node);
        if children.is_none() && node.outcome != NodeOutcome::DepthLimit {
            if let Some(secondary) = self.secondary {
                let mut second = node.clone();
                second.secondary = true;
                if let Some(found) =
                    self.split(secondary, &node_vertices, faces, stamp, &mut second)
                {
                    // Its intervals are in the secondary value: the children keep the node's
                    // interval of the primary value, which the hand-back tests.
                    children = Some(found.into_iter().map(|(c, _)| (c, interval)).collect());
                    node = second;
                }
            }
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

    /// Where the histogram does not split a node: its crease-bounded patches (faces connected
    /// across smooth edges, the loose smooth angle) as children, each keeping the node's
    /// interval, when there are at least two (with `crease_split`). Marks the node split along
    /// creases. Empty otherwise.
    fn crease_children(
        &mut self,
        faces: &[u32],
        stamp: u32,
        interval: Interval,
        node: &mut TreeNode,
    ) -> Vec<Child> {
        if !self.options.crease_split {
            return Vec::new();
        }
        let adjacency = &self.topology.face_neighbors;
        let normals = self.face_normals;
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
                    && crate::mesh::vec3::dot(normals[f], normals[g]).partial_cmp(&self.crease_cos)
                        != Some(std::cmp::Ordering::Less);
                if joins {
                    self.face_component[g] = id;
                }
                joins
            });
            members.sort_unstable();
            patches.push(members);
        }
        // A smooth node (a core with at most the share of sharp edges a real region may hold)
        // is not cut: its sharp edges are noise, and the loops they close are specks.
        let (mut inner, mut sharp) = (0usize, 0usize);
        for &f in faces {
            for &g in adjacency.row(f as usize) {
                if g > f && self.face_node[g as usize] == stamp {
                    inner += 1;
                    let c = crate::mesh::vec3::dot(normals[f as usize], normals[g as usize]);
                    sharp += (c < self.crease_cos) as usize;
                }
            }
        }
        if patches.len() < 2 || (sharp as f64) <= MAX_SHARP_EDGE_SHARE * inner as f64 {
            return Vec::new();
        }
        node.creases = true;
        node.outcome = NodeOutcome::Split;
        node.candidates = patches.len();
        node.real_regions = patches.len();
        node.edge_faces = 0;
        patches.into_iter().map(|p| (p, interval)).collect()
    }

    /// Thresholds from the histogram of `values` over the node's vertices, classes, candidate
    /// regions; `Some(children)` when at least two are real. Fills the node's summary.
    fn split(
        &mut self,
        values: &[f64],
        node_vertices: &[u32],
        faces: &[u32],
        stamp: u32,
        node: &mut TreeNode,
    ) -> Option<Vec<Child>> {
        let mesh_faces = self.mesh.faces();
        let node_values: Vec<f64> = node_vertices.iter().map(|&v| values[v as usize]).collect();
        let Ok(histogram) = kde(&node_values, &self.options.histogram) else {
            node.outcome = NodeOutcome::NoThreshold;
            return None;
        };
        let moments = crate::analysis::moments(&histogram);
        node.mean = moments.mean;
        node.std = moments.std;
        let extrema = peaks_and_valleys(&histogram.density, self.options.window);
        let centers = &histogram.centers;
        node.peaks = extrema.peaks.iter().map(|&i| centers[i]).collect();
        node.valleys = extrema.valleys.iter().map(|&i| centers[i]).collect();
        if node.depth >= self.options.max_depth {
            node.outcome = NodeOutcome::DepthLimit;
            return None;
        }
        let significant =
            significant_valleys(&histogram.density, &extrema, self.options.valley_fraction)
                .unwrap_or_default();
        let mut thresholds: Vec<f64> = significant.iter().map(|&i| centers[i]).collect();
        if !self.options.multiple_thresholds && thresholds.len() > 2 {
            thresholds = vec![thresholds[0], thresholds[thresholds.len() - 1]];
        }
        node.thresholds = thresholds.clone();
        if thresholds.is_empty() {
            node.outcome = NodeOutcome::NoThreshold;
            return None;
        }
        // Interval i is (bounds[i], bounds[i + 1]); uniform when it holds a peak.
        let mut bounds = Vec::with_capacity(thresholds.len() + 2);
        bounds.push(f64::NEG_INFINITY);
        bounds.extend_from_slice(&thresholds);
        bounds.push(f64::INFINITY);
        let uniform: Vec<bool> =
            bounds.windows(2).map(|w| node.peaks.iter().any(|&p| p > w[0] && p < w[1])).collect();
        node.uniform_intervals = bounds
            .windows(2)
            .zip(&uniform)
            .filter(|(_, &u)| u)
            .map(|(w, _)| (w[0], w[1]))
            .collect();

        for &v in node_vertices {
            let value = values[v as usize];
            self.vertex_class[v as usize] = if value.is_finite() {
                let interval = thresholds.partition_point(|&t| t < value);
                if uniform[interval] {
                    interval as u16
                } else {
                    EDGE
                }
            } else {
                EDGE
            };
        }
        for &f in faces {
            let [a, b, c] = mesh_faces[f as usize].map(|v| self.vertex_class[v as usize]);
            let class = if a == b || a == c {
                a
            } else if b == c {
                b
            } else {
                EDGE
            };
            self.face_class[f as usize] = class;
            self.face_component[f as usize] = NO_COMPONENT;
        }
        let components = self.components(faces, stamp);
        node.candidates = components.len();
        let real: Vec<bool> = components.iter().map(|c| self.is_real(c, stamp)).collect();
        node.real_regions = real.iter().filter(|&&r| r).count();
        if node.real_regions < 2 {
            node.outcome = NodeOutcome::SingleRegion;
            return None;
        }
        node.outcome = NodeOutcome::Split;
        let children: Vec<Child> = components
            .into_iter()
            .zip(real)
            .filter(|(_, r)| *r)
            .map(|(mut c, _)| {
                let class = self.face_class[c[0] as usize] as usize;
                // Ascending face order: the child's passes then walk the arrays in order.
                c.sort_unstable();
                (c, (bounds[class], bounds[class + 1]))
            })
            .collect();
        node.edge_faces = faces.len() - children.iter().map(|(c, _)| c.len()).sum::<usize>();
        Some(children)
    }

    /// Connected faces of one non-edge class within the node (breadth-first, seeds in the
    /// node's face order, so the result is deterministic).
    fn components(&mut self, faces: &[u32], stamp: u32) -> Vec<Vec<u32>> {
        let topology = self.topology;
        let adjacency = &topology.face_neighbors;
        let mut components = Vec::new();
        for &seed in faces {
            let s = seed as usize;
            if self.face_class[s] == EDGE || self.face_component[s] != NO_COMPONENT {
                continue;
            }
            let id = components.len() as u32;
            let class = self.face_class[s];
            let mut members = vec![seed];
            self.face_component[s] = id;
            flood_fill(adjacency, &mut members, |_, g| {
                let joins = self.face_node[g] == stamp
                    && self.face_class[g] == class
                    && self.face_component[g] == NO_COMPONENT;
                if joins {
                    self.face_component[g] = id;
                }
                joins
            });
            components.push(members);
        }
        components
    }

    /// At least `min_region_faces` faces more than `erosion` steps from the component border.
    /// A face is on the border when a neighbour is outside the component (mesh boundary edges
    /// do not count). Multi-source breadth-first distance, stopped at the erosion depth.
    fn is_real(&mut self, component: &[u32], stamp: u32) -> bool {
        let needed = self.options.min_region_faces;
        if component.len() < needed {
            return false;
        }
        let topology = self.topology;
        let adjacency = &topology.face_neighbors;
        let id = self.face_component[component[0] as usize];
        let inside = |g: usize, s: &Self| s.face_node[g] == stamp && s.face_component[g] == id;
        let mut frontier: Vec<u32> = Vec::new();
        for &f in component {
            let border = adjacency.row(f as usize).iter().any(|&g| !inside(g as usize, self));
            self.face_depth[f as usize] = if border { 1 } else { 0 };
            if border {
                frontier.push(f);
            }
        }
        // A band along a crease is no region: its inside holds the crease's sharp edges.
        let (mut inner_edges, mut sharp_edges) = (0usize, 0usize);
        for &f in component {
            for &g in adjacency.row(f as usize) {
                if (g as usize) > (f as usize) && inside(g as usize, self) {
                    inner_edges += 1;
                    let c = crate::mesh::vec3::dot(
                        self.face_normals[f as usize],
                        self.face_normals[g as usize],
                    );
                    sharp_edges += (c < self.smooth_cos) as usize;
                }
            }
        }
        if (sharp_edges as f64) > MAX_SHARP_EDGE_SHARE * inner_edges as f64 {
            return false;
        }
        let mut shallow = frontier.len();
        let mut depth = 1u16;
        while (depth as usize) < self.erosion && !frontier.is_empty() {
            depth += 1;
            let mut next = Vec::new();
            for &f in &frontier {
                for &g in adjacency.row(f as usize) {
                    let g_ = g as usize;
                    if inside(g_, self) && self.face_depth[g_] == 0 {
                        self.face_depth[g_] = depth;
                        next.push(g);
                    }
                }
            }
            shallow += next.len();
            frontier = next;
        }
        component.len() - shallow >= needed
    }
}

/// Seeded region growing of the unassigned faces (label -1) from the labelled ones, cheapest
/// first; the cost of a face for a region is `|face value - region value|` plus the angle
/// between its normal and the normal of the region's face it is reached from (NaN costs last;
/// the angle makes a sharp crease the meeting line of the two regions on either side),
/// and the key of a face is the largest cost on its growth path (minimax, as a watershed), so a
/// region that has crossed a curvature ridge cannot undercut the region on the ridge's far side.
/// Ties break on face index then label: deterministic.
fn grow_back(
    topology: &Topology,
    face_values: &[f64],
    face_normals: &[crate::Vec3],
    region_values: &[f64],
    intervals: Option<(&[(f64, f64)], f64)>,
    labels: &mut [i32],
) {
    let adjacency = &topology.face_neighbors;
    // Angle (radians) between the normals of adjacent faces: commensurate with normalized
    // curvature, which is about the angle the surface turns over one mean edge length.
    let dihedral = |f: usize, g: usize| {
        let c = crate::mesh::vec3::dot(face_normals[f], face_normals[g]);
        if c.is_finite() {
            c.clamp(-1.0, 1.0).acos()
        } else {
            std::f64::consts::PI
        }
    };
    // Bounded pass: the value within the region's interval, reached across a smooth edge.
    let allowed = |f: usize, from: usize, label: i32| match intervals {
        Some((bounds, smooth_cos)) => {
            let (lo, hi) = bounds[label as usize];
            face_values[f] > lo
                && face_values[f] <= hi
                && crate::mesh::vec3::dot(face_normals[f], face_normals[from]) >= smooth_cos
        }
        None => true,
    };
    let cost = |f: usize, from: usize, label: i32| -> u64 {
        let c = (face_values[f] - region_values[label as usize]).abs() + dihedral(f, from);
        // Non-negative finite floats order like their bits; NaN goes last.
        if c.is_finite() {
            c.to_bits()
        } else {
            u64::MAX
        }
    };
    let mut heap: BinaryHeap<Reverse<(u64, u32, i32)>> = BinaryHeap::new();
    for (f, &label) in labels.iter().enumerate() {
        if label >= 0 {
            continue;
        }
        for &g in adjacency.row(f) {
            let neighbor_label = labels[g as usize];
            if neighbor_label >= 0 && allowed(f, g as usize, neighbor_label) {
                heap.push(Reverse((cost(f, g as usize, neighbor_label), f as u32, neighbor_label)));
            }
        }
    }
    while let Some(Reverse((key, f, label))) = heap.pop() {
        let f = f as usize;
        if labels[f] >= 0 {
            continue;
        }
        labels[f] = label;
        for &g in adjacency.row(f) {
            let g = g as usize;
            if labels[g] < 0 && allowed(g, f, label) {
                // Minimax path cost: crossing a curvature ridge costs the ridge for good.
                heap.push(Reverse((key.max(cost(g, f, label)), g as u32, label)));
            }
        }
    }
}

/// Smooth-edge angles: a floor plus a multiple of the median angle between adjacent face
/// normals (the noise floor), at most 80 degrees. The loose one (20 + 4 x median) decides
/// whether a candidate region or a border holds a crease: it must not fire on noise. The tight
/// one (10 + 3 x median) bounds the first hand-back pass and finds narrow primitives between
/// creases: it must catch 45-degree chamfers at noise 0.05 (measured on the synthetic set:
/// inside a primitive 99% of the angles are under 17 degrees there, across a chamfer's border
/// 95% are over 34).
const LOOSE_SMOOTH_ANGLE: (f64, f64) = (20.0, 4.0);
const TIGHT_SMOOTH_ANGLE: (f64, f64) = (10.0, 3.0);

/// Angle between adjacent face normals below which an edge is smooth, as a cosine:
/// `floor_degrees + factor x median angle`.
fn smooth_angle_cosine(
    face_normals: &[crate::Vec3],
    topology: &Topology,
    floor_and_factor: (f64, f64),
) -> f64 {
    angle_quantile_cosine(face_normals, topology, floor_and_factor, 0.5)
}

/// The crease angle of the crease split: `20 deg + 8 x` the lower quartile of the angles
/// between adjacent face normals, at most 80 degrees. On a noisy mesh it is the loose smooth
/// angle (the quartile is 0.47 of the median on the synthetic set at every noise level, so
/// 8 x quartile = 4 x median); on a CAD tessellation, whose planes give exact zeros but whose
/// curved faces give facet angles of 2-8 degrees (the median), the quartile is 0 and the
/// crease angle 20 degrees: the 35-45 degree creases of a chamfered part stay creases.
const CREASE_ANGLE: (f64, f64) = (20.0, 8.0);

/// `floor_degrees + factor x` the `quantile` of the angles between adjacent face normals (one
/// neighbour a face), at most 80 degrees, as a cosine.
fn angle_quantile_cosine(
    face_normals: &[crate::Vec3],
    topology: &Topology,
    (floor_degrees, factor): (f64, f64),
    quantile: f64,
) -> f64 {
    let mut angles: Vec<f64> = (0..face_normals.len())
        .filter_map(|f| {
            let g = *topology.face_neighbors.row(f).first()? as usize;
            let c = crate::mesh::vec3::dot(face_normals[f], face_normals[g]);
            c.is_finite().then(|| c.clamp(-1.0, 1.0).acos())
        })
        .collect();
    if angles.is_empty() {
        return floor_degrees.to_radians().cos();
    }
    let rank = ((angles.len() as f64 * quantile) as usize).min(angles.len() - 1);
    let (_, value, _) = angles.select_nth_unstable_by(rank, f64::total_cmp);
    (floor_degrees.to_radians() + factor * *value).min(80f64.to_radians()).cos()
}

/// Leftover faces (label -1) as new regions where they form a smooth patch of their own:
/// at least `min_faces` faces connected through smooth edges (the tight angle of
/// [`smooth_angle_cosine`]) that meet the regions mostly (at least half of the border edges)
/// across sharp edges. Such patches are narrow primitives between creases whose every vertex
/// lies near an edge (thin planar strips, chamfers); a band cut off a region along a crease
/// meets its region across smooth edges and is left for the final growth. Coplanar islands are
/// then merged into a planar neighbour ([`merge_coplanar_islands`]). Returns how many regions
/// were made (labels `first, ...`).
fn flat_islands(
    normals: &[crate::Vec3],
    topology: &Topology,
    labels: &mut [i32],
    first: u32,
    min_faces: usize,
) -> u32 {
    let smooth_cos = smooth_angle_cosine(normals, topology, TIGHT_SMOOTH_ANGLE);
    let adjacency = &topology.face_neighbors;
    let smooth = |f: usize, g: usize| crate::mesh::vec3::dot(normals[f], normals[g]) >= smooth_cos;
    const PENDING: i32 = -2;
    let mut next_label = first;
    let mut members = Vec::new();
    for seed in 0..labels.len() {
        if labels[seed] != -1 {
            continue;
        }
        labels[seed] = PENDING;
        members.clear();
        members.push(seed as u32);
        flood_fill(adjacency, &mut members, |f, g| {
            let joins = labels[g] == -1 && smooth(f, g);
            if joins {
                labels[g] = PENDING;
            }
            joins
        });
        // Edges to region faces: a band cut off a region meets it mostly across smooth edges,
        // a narrow primitive meets its neighbours mostly across creases.
        let (mut border, mut smooth_border) = (0usize, 0usize);
        for &f in &members {
            for &g in adjacency.row(f as usize) {
                if labels[g as usize] >= 0 && (labels[g as usize] as u32) < first {
                    border += 1;
                    smooth_border += smooth(f as usize, g as usize) as usize;
                }
            }
        }
        let label = if members.len() >= min_faces && 2 * smooth_border <= border {
            next_label += 1;
            next_label as i32 - 1
        } else {
            PENDING
        };
        members.iter().for_each(|&f| labels[f as usize] = label);
    }
    labels.iter_mut().filter(|l| **l == PENDING).for_each(|l| *l = -1);
    merge_coplanar_islands(normals, topology, labels, first, next_label, smooth_cos)
}

/// An island that is planar and lies in the plane of a planar neighbouring region (mean
/// normals within the smooth angle, each within it of its own faces) is a band of that plane
/// cut off by an edge response, not a primitive: it joins the region. Islands are relabelled
/// to stay consecutive. Returns the number of islands kept.
fn merge_coplanar_islands(
    normals: &[crate::Vec3],
    topology: &Topology,
    labels: &mut [i32],
    first: u32,
    end: u32,
    smooth_cos: f64,
) -> u32 {
    use crate::mesh::vec3::{add, dot, normalized};
    let count = end as usize;
    if end == first {
        return 0;
    }
    let mut sums = vec![[0.0; 3]; count];
    let mut totals = vec![0.0; count];
    for (f, &label) in labels.iter().enumerate() {
        if label >= 0 && normals[f].iter().all(|c| c.is_finite()) {
            sums[label as usize] = add(sums[label as usize], normals[f]);
            totals[label as usize] += 1.0;
        }
    }
    // Planar: the mean unit normal has length at least the smooth cosine.
    let mean: Vec<Option<crate::Vec3>> = (0..count)
        .map(|r| {
            let planar = totals[r] > 0.0 && norm(sums[r]) / totals[r] >= smooth_cos;
            if planar {
                normalized(sums[r])
            } else {
                None
            }
        })
        .collect();
    let mut target: Vec<i32> = (0..count as i32).collect();
    let mut pairs: Vec<(u32, u32)> = Vec::new();
    for (f, &label) in labels.iter().enumerate() {
        if label < first as i32 {
            continue;
        }
        for &g in topology.face_neighbors.row(f) {
            let other = labels[g as usize];
            if other >= 0 && other < first as i32 {
                pairs.push((label as u32, other as u32));
            }
        }
    }
    pairs.sort_unstable();
    pairs.dedup();
    for (island, region) in pairs {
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

/// Largest angle between the mean normals of two planar pieces merged as one plane.
const COPLANAR_ANGLE_DEGREES: f64 = 5.0;

/// Largest share of sharp edges on the border of two pieces merged as one primitive.
const MAX_SHARP_BORDER_SHARE: f64 = 0.25;

/// Regions found in the same homogeneous interval of the same recursion node (siblings) that
/// became adjacent when the edge faces were handed back, whose border is smooth and whose mean
/// normals agree within [`COPLANAR_ANGLE_DEGREES`] (and each is planar: mean unit normal at
/// least the smooth cosine long) are pieces of one plane cut apart by the edge response of a
/// feature between them (a row of holes): merged. Labels are renumbered in order of their
/// smallest member. Returns, for each new label, its old labels.
fn merge_coplanar_siblings(
    normals: &[crate::Vec3],
    topology: &Topology,
    labels: &mut [i32],
    siblings: &[Option<(usize, (f64, f64))>],
    smooth_cos: f64,
) -> Vec<Vec<usize>> {
    use crate::mesh::vec3::{add, dot, normalized};
    let count = siblings.len();
    let mut sums = vec![[0.0; 3]; count];
    let mut totals = vec![0.0; count];
    for (f, &label) in labels.iter().enumerate() {
        if label >= 0 && normals[f].iter().all(|c| c.is_finite()) {
            sums[label as usize] = add(sums[label as usize], normals[f]);
            totals[label as usize] += 1.0;
        }
    }
    let plane_normal: Vec<Option<crate::Vec3>> = (0..count)
        .map(|r| {
            let planar = totals[r] > 0.0 && norm(sums[r]) / totals[r] >= smooth_cos;
            planar.then(|| normalized(sums[r])).flatten()
        })
        .collect();
    // (a, b, sharp) for every border edge with a < b.
    let mut border: Vec<(u32, u32, bool)> = Vec::new();
    for (f, &a) in labels.iter().enumerate() {
        for &g in topology.face_neighbors.row(f) {
            let b = labels[g as usize];
            if a >= 0 && b > a {
                let sharp = dot(normals[f], normals[g as usize]) < smooth_cos;
                border.push((a as u32, b as u32, sharp));
            }
        }
    }
    border.sort_unstable();
    let mut root: Vec<usize> = (0..count).collect();
    fn find(root: &mut [usize], mut r: usize) -> usize {
        while root[r] != r {
            root[r] = root[root[r]];
            r = root[r];
        }
        r
    }
    let coplanar_cos = COPLANAR_ANGLE_DEGREES.to_radians().cos();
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
    let mut new_label = vec![usize::MAX; count];
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for r in 0..count {
        let top = find(&mut root, r);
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

/// The regions flagged in `split` cut along the creases inside them (faces of one label
/// connected across edges whose normals' cosine is at least `crease_cos`, as
/// [`State::crease_children`] cuts a node): the largest piece (ties: the one with the smallest
/// face) keeps the label, the others become new labels `count, count + 1, ...` in order of
/// their smallest face. Returns the old label of each new one.
fn split_regions_along_creases(
    normals: &[crate::Vec3],
    topology: &Topology,
    labels: &mut [i32],
    split: &[bool],
    crease_cos: f64,
) -> Vec<usize> {
    let count = split.len();
    let adjacency = &topology.face_neighbors;
    let mut piece = vec![u32::MAX; labels.len()];
    // (label, size) per piece, pieces numbered in order of their first face.
    let mut pieces: Vec<(i32, usize)> = Vec::new();
    let mut members = Vec::new();
    for seed in 0..labels.len() {
        if labels[seed] < 0 || !split[labels[seed] as usize] || piece[seed] != u32::MAX {
            continue;
        }
        let id = pieces.len() as u32;
        piece[seed] = id;
        members.clear();
        members.push(seed as u32);
        flood_fill(adjacency, &mut members, |f, g| {
            let joins = piece[g] == u32::MAX
                && labels[g] == labels[f]
                && crate::mesh::vec3::dot(normals[f], normals[g]).partial_cmp(&crease_cos)
                    != Some(std::cmp::Ordering::Less);
            if joins {
                piece[g] = id;
            }
            joins
        });
        pieces.push((labels[seed], members.len()));
    }
    let mut keeper: Vec<Option<usize>> = vec![None; count];
    for (id, &(label, size)) in pieces.iter().enumerate() {
        let best = &mut keeper[label as usize];
        if best.map_or(true, |b| size > pieces[b].1) {
            *best = Some(id);
        }
    }
    let mut new_label = vec![-1i32; pieces.len()];
    let mut origin = Vec::new();
    for (id, &(label, _)) in pieces.iter().enumerate() {
        new_label[id] = if keeper[label as usize] == Some(id) {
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
    origin
}

/// Per-group values from per-old-label values, folded in old-label order.
fn regroup<T: Copy>(groups: &[Vec<usize>], values: &[T], fold: impl Fn(T, T) -> T) -> Vec<T> {
    groups
        .iter()
        .map(|members| members[1..].iter().fold(values[members[0]], |acc, &m| fold(acc, values[m])))
        .collect()
}

/// Connected unassigned faces (label -1) of at least `min_faces` faces become regions
/// `first, first + 1, ...` (seeds in face order); smaller ones stay unassigned. Returns how many.
fn label_islands(topology: &Topology, labels: &mut [i32], first: u32, min_faces: usize) -> u32 {
    const PENDING: i32 = -2;
    let adjacency = &topology.face_neighbors;
    let mut next = first;
    let mut members = Vec::new();
    for seed in 0..labels.len() {
        if labels[seed] != -1 {
            continue;
        }
        labels[seed] = PENDING;
        members.clear();
        members.push(seed as u32);
        flood_fill(adjacency, &mut members, |_, g| {
            let joins = labels[g] == -1;
            if joins {
                labels[g] = PENDING;
            }
            joins
        });
        let label = if members.len() >= min_faces {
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

/// Breadth-first flood over the face adjacency from the faces already in `members` (marked by
/// the caller): a neighbour `g` of a member `f` joins when `claim(f, g)` says so, and `claim`
/// marks it so that it is not claimed twice. `members` ends holding the set in visit order.
fn flood_fill(
    adjacency: &Csr,
    members: &mut Vec<u32>,
    mut claim: impl FnMut(usize, usize) -> bool,
) {
    let mut head = 0;
    while head < members.len() {
        let f = members[head] as usize;
        head += 1;
        for &g in adjacency.row(f) {
            if claim(f, g as usize) {
                members.push(g);
            }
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

/// Face count, area, vertex count and neighbours of every region.
pub(crate) fn region_table(
    mesh: &Mesh,
    topology: &Topology,
    labels: &[i32],
    values: &[f64],
    cores: &[usize],
    nodes: &[Option<usize>],
) -> Vec<Region> {
    let count = values.len();
    let areas = face_areas(mesh);
    let mut regions: Vec<Region> = (0..count)
        .map(|r| Region {
            label: r as u32,
            face_count: 0,
            core_face_count: cores[r],
            area: 0.0,
            vertex_count: 0,
            mean_value: values[r],
            neighbors: Vec::new(),
            node: nodes[r],
        })
        .collect();
    let mut pairs: Vec<(u32, u32)> = Vec::new();
    for (f, &label) in labels.iter().enumerate() {
        if label < 0 {
            continue;
        }
        let region = &mut regions[label as usize];
        region.face_count += 1;
        region.area += areas[f];
        for &g in topology.face_neighbors.row(f) {
            let other = labels[g as usize];
            if other >= 0 && other != label {
                pairs.push((label as u32, other as u32));
            }
        }
    }
    pairs.sort_unstable();
    pairs.dedup();
    for (a, b) in pairs {
        regions[a as usize].neighbors.push(b);
    }
    let mut seen: Vec<i32> = Vec::with_capacity(16);
    for v in 0..topology.vertex_faces.len() {
        seen.clear();
        for &f in topology.vertex_faces.row(v) {
            let label = labels[f as usize];
            if label >= 0 && !seen.contains(&label) {
                seen.push(label);
                regions[label as usize].vertex_count += 1;
            }
        }
    }
    regions
}
