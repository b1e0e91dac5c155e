//! Segmentation by curvature histogram analysis (Section 4.1): edge extraction from histogram
//! valleys, region growing on triangles, recursion, then edge faces handed back to regions.
//!
//! # The stages, one file each, data flowing down the table
//!
//! | stage | file | paper |
//! |---|---|---|
//! | options; the segmentation curvature (mean by default) | [`options`] | Sec. 4.1, 3.1 |
//! | scale: estimator rings chosen from the one-ring histogram's noise | [`scale`] | Sec. 3.1.2 |
//! | per-face values, face normals, smooth and crease angles measured on the mesh | `surface` | - |
//! | recursion over submeshes, secondary curvature, in parallel | `recursion` | Sec. 4.1.3 |
//! | per-node thresholds at histogram valleys, vertex and face classes | `thresholds` | Sec. 4.1.1 |
//! | candidate regions by region growing, the real-region test | `regions` | Sec. 4.1.2 |
//! | crease split of nodes no histogram splits, and of their regions | `crease_split` | - |
//! | edge faces handed back (bounded, islands, unbounded) | `handback` | Sec. 4.1.2 |
//! | coplanar islands and siblings merged | `coplanar` | - |
//! | result types, region table | `result` | Fig. 15 |
//! | verification and refinement by fitted primitives (`refine="fit"`, after the result) | [`crate::refine`] | Sec. 4.2 |
//!
//! With `refine="fit"` the hand-back also cuts every region along its creases (pieces of at
//! least `min_region_faces` faces), and [`crate::refine::apply`] then verifies, splits, merges
//! and moves the boundaries of the finished segmentation.
//!
//! # The algorithm, as implemented
//!
//! 1. **Segmentation curvature** (per vertex, normalized by the mean edge length): by default
//!    the mean curvature ([`SegmentationCurvature::Mean`], the paper's), best in F1 on the
//!    synthetic set against the signed and absolute largest principal curvature (see
//!    `docs/segmentation.md`).
//! 2. **Scale** ([`choose_rings`]): the histogram chooses it (module [`scale`]).
//! 3. **Edge extraction with multiple thresholds** (4.1.1, Fig. 12-13) at every recursion
//!    node: thresholds at the significant valleys of the node's histogram; intervals between
//!    them holding a peak are homogeneous, the others edge.
//! 4. **Region growing** (4.1.2): a face takes the class of two of its three vertices;
//!    connected faces of one class form a candidate region.
//! 5. **Real regions**: enough faces more than `erosion` face steps inside, no crease inside.
//! 6. **Recursion** (4.1.3): a node with at least two real regions is split and each real
//!    region segmented again with its own histogram; else the secondary curvature is tried,
//!    else the crease split; otherwise the node is a leaf, one final region.
//! 7. **Edge faces handed back** (unless `keep_edges`): seeded region growing, bounded then
//!    unbounded, narrow primitives between creases kept, coplanar pieces merged, regions
//!    below a crease split cut along creases again.
//!
//! Everything is deterministic: the parallel parts (curvature, KDE, subtrees) are thread-count
//! independent (fixed chunking, results joined in a fixed order), the rest runs in a fixed
//! order with total-order tie breaks.

mod coplanar;
mod crease_split;
mod handback;
pub mod options;
mod recursion;
mod regions;
mod result;
pub mod scale;
mod surface;
mod thresholds;

pub use crate::refine::RefineMode;
pub use options::{SegmentationCurvature, SegmentationOptions};
pub use regions::DEFAULT_EROSION;
pub(crate) use result::relabelled_region_table;
pub use result::{Lap, NodeOutcome, Region, SegmentSeconds, Segmentation, TreeNode};
pub use scale::{choose_rings, dominant_peak_noise};

use std::sync::Arc;

use crate::curvature::{self, Curvature};
use crate::error::{Error, Result};
use crate::mesh::Mesh;
use crate::topology::Topology;
use recursion::{Leaves, NO_COMPONENT};
use result::Partition;
use surface::Surface;

/// Whole segmentation: curvature (scale chosen from the histogram unless `options.rings` is
/// set), the segmentation curvature per vertex, then [`segment_values`].
pub fn segment(
    mesh: &Mesh,
    topology: &Topology,
    options: &SegmentationOptions,
) -> Result<Segmentation> {
    // The vertex normals are the same at every scale: computed once for the one ring and
    // the scale chosen (as `curvature::compute` computes them).
    let normals = std::sync::OnceLock::new();
    let compute = |rings: usize| {
        let normals = normals.get_or_init(|| {
            crate::normals::vertex_normals(mesh, topology, options.normal_weighting)
        });
        curvature::principal_curvatures(mesh, topology, normals, rings).map(Arc::new)
    };
    segment_with_curvature(mesh, topology, options, &compute)
}

/// The curvature of the mesh at a ring count (with `options.normal_weighting`).
pub type CurvatureSource<'a> = dyn Fn(usize) -> Result<Arc<Curvature>> + Sync + 'a;

/// [`segment`] with the curvature at each ring count taken from `curvature_at`, so that a
/// caller holding it already (the pipeline: the one-ring curvature of the histograms, the
/// fitting scale of the primitives) computes it once for every stage.
pub fn segment_with_curvature(
    mesh: &Mesh,
    topology: &Topology,
    options: &SegmentationOptions,
    curvature_at: &CurvatureSource<'_>,
) -> Result<Segmentation> {
    options.validate()?;
    let mean_edge = topology.mean_edge_length;
    if !(mean_edge > 0.0 && mean_edge.is_finite()) {
        return Err(Error::InvalidParameter("mesh has no edge of positive length".into()));
    }
    let mut clock = Laps::start();
    let scale = scale::curvature_at_scale(topology, options, curvature_at)?;
    let values = options.curvature.values(&scale.curvature, mean_edge);
    let secondary = if options.secondary_split {
        options.curvature.secondary_values(&scale.curvature, mean_edge)
    } else {
        None
    };
    let noise_used = scale::noise_used(&scale, &values, options)?;
    let scale_seconds = clock.lap();
    let refined = options.refine == RefineMode::Fit && !options.keep_edges;
    // The refinement replaces the region table; it reads only each region's value, core
    // faces and leaf.
    let table = if refined { Table::Relabelled } else { Table::Full };
    let input = Values { values: &values, secondary: secondary.as_deref(), rings: scale.rings };
    let mut result = propose(mesh, topology, input, options, table)?;
    result.seconds.scale = scale_seconds;
    result.noise_one_ring = scale.noise_one_ring;
    result.noise_used = noise_used;
    result.values = values;
    crate::cancel::check()?;
    if refined {
        clock.lap();
        crate::refine::apply(
            mesh,
            topology,
            &scale.curvature,
            &options.refine_options,
            &mut result,
        )?;
        crate::cancel::check()?;
        result.seconds.refine = clock.lap();
    }
    Ok(result)
}

/// Segmentation from given per-vertex values of the segmentation curvature (normalized), and
/// optionally secondary values tried where the primary ones do not split a node. `rings` is
/// the scale the values were estimated at (reported in the result).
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
    propose(mesh, topology, Values { values, secondary, rings }, options, Table::Full)
}

/// The per-vertex values [`propose`] segments, and the scale they were estimated at.
struct Values<'a> {
    values: &'a [f64],
    secondary: Option<&'a [f64]>,
    rings: usize,
}

/// How much of the region table [`propose`] fills.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Table {
    /// Every column.
    Full,
    /// Only what the refinement reads before it relabels: each region's value, core face
    /// count and leaf (face and vertex counts, area and neighbours left empty).
    Relabelled,
}

/// [`segment_values`], with the region table filled as `table` says.
fn propose(
    mesh: &Mesh,
    topology: &Topology,
    Values { values, secondary, rings }: Values<'_>,
    options: &SegmentationOptions,
    table: Table,
) -> Result<Segmentation> {
    options.validate()?;
    check_inputs(mesh, topology, values, secondary)?;
    let mut seconds = SegmentSeconds::default();
    let mut clock = Laps::start();
    let surface = Surface::measure(mesh, topology, values);
    seconds.surface = clock.lap();
    let leaves = recursion::recurse(&surface, values, secondary, options);
    crate::cancel::check()?;
    let mut partition = leaf_partition(&surface, &leaves);
    let recursion = clock.lap();
    seconds.root = leaves.root_seconds;
    seconds.subtrees = Lap {
        wall: recursion.wall - leaves.root_seconds.wall,
        cpu: recursion.cpu - leaves.root_seconds.cpu,
    };
    if !options.keep_edges {
        handback::hand_back(&surface, &leaves, options, &mut partition);
        crate::cancel::check()?;
    }
    seconds.handback = clock.lap();
    let regions = match table {
        Table::Full => result::region_table(&surface, &partition),
        Table::Relabelled => result::values_table(&partition),
    };
    seconds.table = clock.lap();
    Ok(Segmentation {
        labels: partition.labels,
        regions,
        tree: leaves.tree,
        rings,
        noise_one_ring: f64::NAN,
        noise_used: f64::NAN,
        values: Vec::new(),
        refinement: None,
        seconds,
    })
}

/// A wall clock and the process CPU clock, read in laps.
pub(super) struct Laps {
    wall: std::time::Instant,
    cpu: f64,
}

impl Laps {
    pub(super) fn start() -> Self {
        Laps { wall: std::time::Instant::now(), cpu: process_cpu_seconds() }
    }

    /// Wall and CPU seconds since the start or the last lap.
    pub(super) fn lap(&mut self) -> Lap {
        let (now, cpu) = (std::time::Instant::now(), process_cpu_seconds());
        let lap = Lap { wall: (now - self.wall).as_secs_f64(), cpu: cpu - self.cpu };
        (self.wall, self.cpu) = (now, cpu);
        lap
    }
}

/// User plus system CPU seconds of this process, all threads (Linux `/proc/self/stat`, at the
/// kernel's clock tick; NaN elsewhere): the bench's CPU/wall ratio per stage.
fn process_cpu_seconds() -> f64 {
    const TICKS_PER_SECOND: f64 = 100.0;
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return f64::NAN;
    };
    // Fields after the command name (which may hold spaces) closed by ')': utime and stime
    // are the 12th and 13th of them.
    let Some((_, after)) = stat.rsplit_once(')') else {
        return f64::NAN;
    };
    let ticks: Vec<f64> =
        after.split_whitespace().skip(11).take(2).filter_map(|t| t.parse().ok()).collect();
    if ticks.len() == 2 {
        (ticks[0] + ticks[1]) / TICKS_PER_SECOND
    } else {
        f64::NAN
    }
}

/// One value a vertex, and a topology of this mesh.
fn check_inputs(
    mesh: &Mesh,
    topology: &Topology,
    values: &[f64],
    secondary: Option<&[f64]>,
) -> Result<()> {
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
    Ok(())
}

/// The recursion's leaves as regions: edge faces unassigned, each region's value the mean of
/// its finite face values.
fn leaf_partition(surface: &Surface, leaves: &Leaves) -> Partition {
    let labels: Vec<i32> =
        leaves.face_region.iter().map(|&r| if r == NO_COMPONENT { -1 } else { r as i32 }).collect();
    let values: Vec<f64> = leaves
        .faces
        .iter()
        .map(|faces| {
            let finite =
                faces.iter().map(|&f| surface.face_values[f as usize]).filter(|v| v.is_finite());
            let (sum, count) = finite.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
            if count > 0 {
                sum / count as f64
            } else {
                f64::NAN
            }
        })
        .collect();
    let nodes = (0..leaves.faces.len())
        .map(|r| leaves.tree.iter().position(|n| n.region == Some(r as u32)))
        .collect();
    let cores = leaves.faces.iter().map(Vec::len).collect();
    Partition { labels, values, cores, nodes }
}
