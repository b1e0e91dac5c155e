//! Fit-verified regions (issue 9, item 2): the curvature-histogram segmentation (Section 4.1)
//! proposes regions, fitted primitives (Section 4.2) decide.
//!
//! 1. **Fit** every proposed region ([`crate::primitives::detect`]: type and shape).
//! 2. **Noise and test** ([`verify`]): the mesh's noise sigma from the regions' residuals, and a
//!    chi-square test of each region's residuals against it. A region that fails is
//!    free-form ("other") and is protected: no face moves into or out of it.
//! 3. **Merge** ([`merge`]): adjacent regions whose union passes the same test, greedily by
//!    cost, with union-find (B-rep half cylinders, plane patchworks of sliver triangles).
//! 4. **Boundaries** ([`boundary`]): faces along region borders go to the neighbouring
//!    primitive that explains them best (distance and normal agreement over their measured
//!    scales) with a Potts smoothness term, by alpha-expansion moves solved as minimum cuts
//!    ([`max_flow`]), PEARL's minimiser (Isack and Boykov 2012).
//!
//! Everything is deterministic: per-region work runs in parallel into per-region slots, the
//! greedy merge and the expansion moves run in a fixed order with total-order tie breaks.

pub mod boundary;
pub mod max_flow;
pub mod merge;
pub mod split;
pub mod union;
pub mod verify;

use rayon::prelude::*;

use crate::curvature::Curvature;
use crate::error::{Error, Result};
use crate::fitting::{PrimitiveType, Shape};
use crate::mesh::Mesh;
use crate::primitives::{self, CurvatureView, PrimitiveOptions};
use crate::topology::Topology;
use verify::{NoiseModel, RegionResiduals};

/// Whether the histogram segmentation is verified and refined by fitted primitives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RefineMode {
    /// The paper's histogram-only segmentation.
    None,
    /// Fit-verified regions (this module). The default.
    Fit,
}

impl RefineMode {
    pub fn name(self) -> &'static str {
        match self {
            RefineMode::None => "none",
            RefineMode::Fit => "fit",
        }
    }

    pub fn parse(name: &str) -> Result<Self> {
        name.parse()
    }
}

impl std::str::FromStr for RefineMode {
    type Err = Error;

    fn from_str(name: &str) -> Result<Self> {
        match name {
            "none" => Ok(RefineMode::None),
            "fit" => Ok(RefineMode::Fit),
            other => Err(Error::InvalidParameter(format!(
                "unknown refine {other:?}: expected 'fit' or 'none'"
            ))),
        }
    }
}

/// Options of [`refine_labels`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefineOptions {
    /// Split regions that fail the fit test ([`split::split_region`]). Default true.
    pub split: bool,
    /// Merge adjacent regions whose union passes the fit test. Default true.
    pub merge: bool,
    /// Move border faces to the primitive that explains them best (ICM). Default true.
    pub boundary: bool,
    /// Potts weight per face neighbour with another label, in units of the data term (one
    /// unit = a face one measured sigma off the primitive). Default [`default_smoothness`]
    /// of the default test level: -ln(0.001) = 6.91.
    pub smoothness: f64,
    /// Most cycles of expansion moves over the labels. Default 8 (they stop earlier once no
    /// face moves).
    pub sweeps: usize,
    /// Vertices each fit uses (strided subsample). Default 300.
    pub fit_points: usize,
    /// One-sided level alpha of the fit tests (a one-primitive region with the measured noise
    /// fails with this probability). Default 0.001.
    pub test_level: f64,
}

impl Default for RefineOptions {
    fn default() -> Self {
        RefineOptions {
            split: true,
            merge: true,
            boundary: true,
            smoothness: default_smoothness(0.001),
            sweeps: 8,
            fit_points: 300,
            test_level: 0.001,
        }
    }
}

/// Potts weight from the test level alpha: `-ln(alpha)`, half the `1 - alpha` quantile of
/// chi-square with 2 degrees of freedom (`-2 ln(alpha)`, the data term's two squared
/// deviations). A lone face crossing a straight border adds two border edges, so it moves
/// only when its data improve by that quantile: by more than the noise of two measured terms
/// explains at the tests' level. (The weight 2 of the single-face moves used before made the
/// expansion moves follow the noise at 0.15 edge: leave-one-part-out one-primitive share
/// 0.718 -> 0.692 instead of 0.750, `docs/segmentation.md`.)
pub fn default_smoothness(test_level: f64) -> f64 {
    -test_level.ln()
}

/// Result of [`refine_labels`].
#[derive(Debug, Clone)]
pub struct Refinement {
    /// Per face: the refined region label, `0..kinds.len()`.
    pub labels: Vec<i32>,
    /// Per refined region: the fitted type, or `Other` when its fit failed the noise test.
    pub kinds: Vec<PrimitiveType>,
    /// Per refined region: the fit test's statistic over its critical value (<= 1 passes).
    pub fit_ratios: Vec<f64>,
    /// Per refined region: the proposed (input) label it grew from (the smallest merged one).
    pub origin: Vec<u32>,
    pub noise: NoiseModel,
    /// Regions split, regions merged away, and faces moved by the boundary step.
    pub splits: usize,
    pub merges: usize,
    pub moved_faces: usize,
    /// Wall seconds of each step (for the speed bench; not part of the result).
    pub seconds: StageSeconds,
}

/// Wall seconds of the refinement's steps.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageSeconds {
    /// First fits of the proposed regions, residuals and the noise model.
    pub fit: f64,
    /// Boundary steps (ICM, fragments, refits), both passes.
    pub boundary: f64,
    /// Splits of failing regions, with their fits.
    pub split: f64,
    pub merge: f64,
}

/// A region during refinement: its faces, vertices (sorted), primitive and test.
#[derive(Debug, Clone)]
pub struct FittedRegion {
    pub faces: Vec<u32>,
    pub vertices: Vec<u32>,
    pub shape: Option<Shape>,
    pub residuals: RegionResiduals,
    /// Fit test ratio (<= 1 passes; infinite without a shape).
    pub ratio: f64,
    /// Robust fit test ratio ([`verify::robust_ratio`]; <= 1: the boundary step may move the
    /// region's faces).
    pub robust: f64,
}

impl FittedRegion {
    /// A region without faces (merged away).
    pub fn empty() -> Self {
        FittedRegion {
            faces: Vec::new(),
            vertices: Vec::new(),
            shape: None,
            residuals: RegionResiduals::default(),
            ratio: f64::INFINITY,
            robust: f64::INFINITY,
        }
    }

    pub fn passes(&self) -> bool {
        self.shape.is_some() && self.ratio <= 1.0
    }

    /// The region's primitive explains its bulk: its border faces may move (and others join).
    pub fn movable(&self) -> bool {
        self.shape.is_some() && (self.ratio <= 1.0 || self.robust <= 1.0)
    }

    pub fn kind(&self) -> PrimitiveType {
        match self.shape {
            Some(s) if self.ratio <= 1.0 => s.kind(),
            _ => PrimitiveType::Other,
        }
    }
}

/// Everything the steps share.
pub struct Context<'a> {
    pub mesh: &'a Mesh,
    pub topology: &'a Topology,
    pub face_normals: &'a [crate::Vec3],
    pub options: &'a RefineOptions,
}

/// Refine the proposed `labels` (one per face, `0..R`, every face labelled) of a segmentation
/// whose curvature was estimated at `rings`.
pub fn refine_labels(
    mesh: &Mesh,
    topology: &Topology,
    curvature: &Curvature,
    rings: usize,
    labels: &[i32],
    options: &RefineOptions,
) -> Result<Refinement> {
    if labels.len() != mesh.face_count() {
        return Err(Error::LengthMismatch {
            what: "labels",
            expected: mesh.face_count(),
            found: labels.len(),
        });
    }
    if labels.iter().any(|&l| l < 0) {
        return Err(Error::InvalidParameter("refinement needs every face labelled".into()));
    }
    let mut seconds = StageSeconds::default();
    let mut clock = std::time::Instant::now();
    let mut lap = |slot: &mut f64| {
        let now = std::time::Instant::now();
        *slot += (now - clock).as_secs_f64();
        clock = now;
    };
    let face_normals = crate::normals::face_normals(mesh);
    let ctx = Context { mesh, topology, face_normals: &face_normals, options };
    let count = labels.iter().map(|&l| l as usize + 1).max().unwrap_or(0);
    let shapes = {
        let wide: Vec<i64> = labels.iter().map(|&l| l as i64).collect();
        fit_shapes(&ctx, curvature, rings, &wide, count)?
    };
    let groups = group_faces(labels, count);
    let mut regions: Vec<FittedRegion> = groups
        .into_par_iter()
        .zip(shapes.into_par_iter())
        .map(|(faces, shape)| ctx.region(faces, shape))
        .collect();
    crate::cancel::check()?;
    let floor = verify::tessellation_floor(&face_normals, topology);
    let measured: Vec<(PrimitiveType, &RegionResiduals)> = regions
        .iter()
        .map(|r| (r.shape.map_or(PrimitiveType::Other, |s| s.kind()), &r.residuals))
        .collect();
    let noise = verify::noise_model(&measured, floor, verify::normal_quantile(options.test_level));
    for r in &mut regions {
        ctx.test(r, &noise);
    }
    let mut face_label: Vec<u32> = labels.iter().map(|&l| l as u32).collect();
    let mut origin: Vec<u32> = (0..regions.len() as u32).collect();
    let mut moved_faces = 0;
    lap(&mut seconds.fit);
    if options.boundary {
        moved_faces += ctx.boundary_step(&noise, &mut regions, &mut face_label);
    }
    crate::cancel::check()?;
    lap(&mut seconds.boundary);
    let splits = if options.split {
        split_failing(&ctx, curvature, rings, &noise, &mut regions, &mut face_label, &mut origin)?
    } else {
        0
    };
    let dissolved = if options.split {
        split::dissolve::dissolve_explained(&ctx, &noise, &mut regions, &mut face_label)
    } else {
        0
    };
    lap(&mut seconds.split);
    if options.boundary && splits + dissolved > 0 {
        moved_faces += ctx.boundary_step(&noise, &mut regions, &mut face_label);
    }
    crate::cancel::check()?;
    lap(&mut seconds.boundary);
    let mut merges = 0;
    if options.merge {
        merges = merge::merge_regions(&ctx, &noise, &mut regions, &mut face_label, &mut origin)?;
    }
    lap(&mut seconds.merge);
    let mut refined =
        ctx.finish(&noise, &regions, &face_label, &origin, (splits, merges, moved_faces));
    refined.seconds = seconds;
    Ok(refined)
}

/// Fitted shape of every label `0..count` present in `labels` (negative: skipped), from the
/// primitive stage's detection.
fn fit_shapes(
    ctx: &Context<'_>,
    curvature: &Curvature,
    rings: usize,
    labels: &[i64],
    count: usize,
) -> Result<Vec<Option<Shape>>> {
    let view = CurvatureView::of(curvature, rings);
    let options = PrimitiveOptions {
        screen_points: ctx.options.fit_points,
        max_fit_points: ctx.options.fit_points,
        ..PrimitiveOptions::default()
    };
    let found = primitives::detect_shapes(ctx.mesh, ctx.topology, &view, labels, &options)?;
    let mut shapes = vec![None; count];
    for (label, shape) in found {
        if label >= 0 && (label as usize) < count {
            shapes[label as usize] = shape;
        }
    }
    Ok(shapes)
}

/// Split the regions that are not one primitive ([`split::split_region`], which keeps a region
/// whole when one primitive explains it without structured residuals); the parts of a split
/// get new labels (the first keeps the region's), are fitted and tested. Returns the number of
/// regions split.
fn split_failing(
    ctx: &Context<'_>,
    curvature: &Curvature,
    rings: usize,
    noise: &NoiseModel,
    regions: &mut Vec<FittedRegion>,
    face_label: &mut [u32],
    origin: &mut Vec<u32>,
) -> Result<usize> {
    let split_ctx = split::SplitContext {
        mesh: ctx.mesh,
        topology: ctx.topology,
        face_normals: ctx.face_normals,
        noise_sigma: noise.sigma,
        mean_edge: ctx.topology.mean_edge_length,
    };
    let parts: Vec<Vec<Vec<u32>>> = regions
        .par_iter()
        .map(|r| {
            // Passing regions too: a torus or a large cylinder passes over two primitives
            // within the noise; the split's own verdict (lack of fit) tells.
            if r.faces.is_empty() || crate::cancel::is_requested() {
                Vec::new() // after Ctrl-C: the check below returns Cancelled
            } else {
                let own = if r.movable() { r.shape.as_ref() } else { None };
                split::split_region_with(&split_ctx, &r.faces, own)
            }
        })
        .collect();
    crate::cancel::check()?;
    let mut detect_labels = vec![-1i64; face_label.len()];
    let mut split_count = 0;
    let mut new_regions: Vec<(u32, Vec<u32>)> = Vec::new();
    let mut next_label = regions.len() as u32;
    for (r, pieces) in parts.into_iter().enumerate() {
        if pieces.len() < 2 {
            continue;
        }
        split_count += 1;
        for (i, piece) in pieces.into_iter().enumerate() {
            let label = if i == 0 { r as u32 } else { next_label };
            if i > 0 {
                origin.push(origin[r]);
                next_label += 1;
            }
            for &f in &piece {
                face_label[f as usize] = label;
                detect_labels[f as usize] = label as i64;
            }
            new_regions.push((label, piece));
        }
    }
    if split_count == 0 {
        return Ok(0);
    }
    let count = next_label as usize;
    let shapes = fit_shapes(ctx, curvature, rings, &detect_labels, count)?;
    drop(detect_labels);
    regions.resize_with(count, FittedRegion::empty);
    let fitted: Vec<(u32, FittedRegion)> = new_regions
        .into_par_iter()
        .map(|(label, faces)| {
            let mut r = ctx.region(faces, shapes[label as usize]);
            ctx.test(&mut r, noise);
            (label, r)
        })
        .collect();
    for (label, r) in fitted {
        regions[label as usize] = r;
    }
    Ok(split_count)
}

/// Faces of each label, ascending.
pub fn group_faces_u32(labels: &[u32], count: usize) -> Vec<Vec<u32>> {
    group_faces_by(labels.iter().map(|&l| l as usize), count)
}

/// Faces of each label, ascending (counting sort).
pub fn group_faces(labels: &[i32], count: usize) -> Vec<Vec<u32>> {
    group_faces_by(labels.iter().map(|&l| l as usize), count)
}

/// Counting sort of the faces by label: each group allocated at its exact size (grown by
/// pushes, the groups held 1.4 times the faces at 1M triangles).
fn group_faces_by(labels: impl Iterator<Item = usize> + Clone, count: usize) -> Vec<Vec<u32>> {
    let mut sizes = vec![0usize; count];
    labels.clone().for_each(|l| sizes[l] += 1);
    let mut groups: Vec<Vec<u32>> = sizes.iter().map(|&n| Vec::with_capacity(n)).collect();
    for (f, l) in labels.enumerate() {
        groups[l].push(f as u32);
    }
    groups
}

impl Context<'_> {
    /// Sorted vertices of a set of faces: marked in a bitmap over the range of their ids and
    /// read out in order (no sort of three ids per face, and the list has its exact size).
    pub fn vertices_of(&self, faces: &[u32]) -> Vec<u32> {
        let mesh_faces = self.mesh.faces();
        let corners = || faces.iter().flat_map(|&f| mesh_faces[f as usize]);
        let Some(lowest) = corners().min() else { return Vec::new() };
        let highest = corners().max().unwrap_or(lowest);
        let mut marked = vec![0u64; (highest - lowest) as usize / 64 + 1];
        for v in corners() {
            let bit = (v - lowest) as usize;
            marked[bit / 64] |= 1 << (bit % 64);
        }
        let count = marked.iter().map(|word| word.count_ones() as usize).sum();
        let mut vertices = Vec::with_capacity(count);
        for (w, &word) in marked.iter().enumerate() {
            let mut rest = word;
            while rest != 0 {
                vertices.push(lowest + (w * 64) as u32 + rest.trailing_zeros());
                rest &= rest - 1;
            }
        }
        vertices
    }

    pub fn region(&self, faces: Vec<u32>, shape: Option<Shape>) -> FittedRegion {
        let vertices = self.vertices_of(&faces);
        self.region_with(faces, vertices, shape)
    }

    /// [`Context::region`] with the faces' sorted vertices already known.
    pub fn region_with(
        &self,
        faces: Vec<u32>,
        vertices: Vec<u32>,
        shape: Option<Shape>,
    ) -> FittedRegion {
        let residuals = match &shape {
            Some(s) => RegionResiduals::compute(s, &vertices, self.mesh.vertices(), self.topology),
            None => RegionResiduals::default(),
        };
        FittedRegion {
            faces,
            vertices,
            shape,
            residuals,
            ratio: f64::INFINITY,
            robust: f64::INFINITY,
        }
    }

    /// Set the region's full and robust test ratios.
    pub fn test(&self, r: &mut FittedRegion, noise: &NoiseModel) {
        (r.ratio, r.robust) = match &r.shape {
            Some(s) => (
                verify::fit_ratio(&r.residuals, s.kind(), noise),
                verify::robust_ratio(&r.residuals, noise),
            ),
            None => (f64::INFINITY, f64::INFINITY),
        };
    }

    /// ICM on the borders, fragments absorbed, changed regions refitted; returns faces moved.
    fn boundary_step(
        &self,
        noise: &NoiseModel,
        regions: &mut [FittedRegion],
        face_label: &mut [u32],
    ) -> usize {
        let moved = boundary::relabel(self, noise, regions, face_label);
        merge::absorb_fragments(self.topology, face_label);
        self.refit_changed(noise, regions, face_label);
        moved
    }

    /// Refit the regions whose faces changed (from their own primitive) and test them again.
    fn refit_changed(&self, noise: &NoiseModel, regions: &mut [FittedRegion], face_label: &[u32]) {
        let groups = group_faces_u32(face_label, regions.len());
        regions.par_iter_mut().zip(groups.into_par_iter()).for_each(|(r, faces)| {
            if faces == r.faces {
                return;
            }
            let vertices = self.vertices_of(&faces);
            let points = union::sample_points(self, &vertices, self.options.fit_points);
            let shape = r.shape.and_then(|s| union::fit_points(self, &[s], &points));
            *r = self.region_with(faces, vertices, shape);
            self.test(r, noise);
        });
    }

    /// Compact labels (in order of first face) and per-region kinds.
    fn finish(
        &self,
        noise: &NoiseModel,
        regions: &[FittedRegion],
        face_label: &[u32],
        origin: &[u32],
        (splits, merges, moved_faces): (usize, usize, usize),
    ) -> Refinement {
        let mut new_of = vec![u32::MAX; regions.len()];
        let mut labels = Vec::with_capacity(face_label.len());
        let (mut kinds, mut fit_ratios, mut origins) = (Vec::new(), Vec::new(), Vec::new());
        for &l in face_label {
            let l = l as usize;
            if new_of[l] == u32::MAX {
                new_of[l] = kinds.len() as u32;
                kinds.push(regions[l].kind());
                fit_ratios.push(regions[l].ratio);
                origins.push(origin[l]);
            }
            labels.push(new_of[l] as i32);
        }
        Refinement {
            labels,
            kinds,
            fit_ratios,
            origin: origins,
            noise: *noise,
            splits,
            merges,
            moved_faces,
            seconds: StageSeconds::default(),
        }
    }
}

/// Refine a finished segmentation in place (the hook of [`crate::segmentation::segment`]):
/// labels, region table, the tree's leaf regions and [`crate::segmentation::Segmentation::refinement`].
pub fn apply(
    mesh: &Mesh,
    topology: &Topology,
    curvature: &Curvature,
    options: &RefineOptions,
    result: &mut crate::segmentation::Segmentation,
) -> Result<()> {
    let mut refined =
        refine_labels(mesh, topology, curvature, result.rings, &result.labels, options)?;
    let old_regions = &result.regions;
    let values: Vec<f64> =
        refined.origin.iter().map(|&o| old_regions[o as usize].mean_value).collect();
    let cores: Vec<usize> =
        refined.origin.iter().map(|&o| old_regions[o as usize].core_face_count).collect();
    let nodes: Vec<Option<usize>> =
        refined.origin.iter().map(|&o| old_regions[o as usize].node).collect();
    // A leaf's region becomes the refined region of the leaf region's first face.
    let mut first_face = vec![usize::MAX; old_regions.len()];
    for (f, &l) in result.labels.iter().enumerate().rev() {
        first_face[l as usize] = f;
    }
    for node in &mut result.tree {
        if let Some(r) = node.region {
            // Leaves whose region the hand-back merged away keep their (stale) number.
            let f = first_face.get(r as usize).copied().unwrap_or(usize::MAX);
            if f != usize::MAX {
                node.region = Some(refined.labels[f] as u32);
            }
        }
    }
    result.labels = std::mem::take(&mut refined.labels);
    result.regions = crate::segmentation::relabelled_region_table(
        mesh,
        topology,
        &result.labels,
        &values,
        &cores,
        &nodes,
    );
    result.refinement = Some(refined);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A strip of `n` quads (2n triangles) over vertices `0..2n+2`, plus a degenerate face
    /// repeating a vertex and vertices 64 apart, so that a region spans several bitmap words.
    fn strip(n: u32) -> Mesh {
        let vertices = (0..2 * n + 2).map(|i| [(i / 2) as f64, (i % 2) as f64, 0.0]).collect();
        let mut faces: Vec<[u32; 3]> = (0..n)
            .flat_map(|q| [[2 * q, 2 * q + 2, 2 * q + 1], [2 * q + 1, 2 * q + 2, 2 * q + 3]])
            .collect();
        faces.push([5, 5, 70]);
        Mesh::new(vertices, faces).expect("valid mesh")
    }

    #[test]
    fn vertices_of_is_the_sorted_distinct_corner_list() {
        let mesh = strip(40);
        let topology = Topology::build(&mesh);
        let face_normals = crate::normals::face_normals(&mesh);
        let options = RefineOptions::default();
        let ctx = Context {
            mesh: &mesh,
            topology: &topology,
            face_normals: &face_normals,
            options: &options,
        };
        let sorted = |faces: &[u32]| {
            let mut v: Vec<u32> = faces.iter().flat_map(|&f| mesh.faces()[f as usize]).collect();
            v.sort_unstable();
            v.dedup();
            v
        };
        let cases: [Vec<u32>; 5] =
            [vec![], vec![3], vec![80], vec![79, 0, 80, 41], (0..81).rev().step_by(3).collect()];
        for faces in cases {
            assert_eq!(ctx.vertices_of(&faces), sorted(&faces), "faces {faces:?}");
        }
        assert_eq!(ctx.vertices_of(&[80]), vec![5, 70]);
    }

    #[test]
    fn faces_are_grouped_by_label_in_ascending_order() {
        let labels = [2, 0, 2, 2, 1, 0];
        let expected = vec![vec![1, 5], vec![4], vec![0, 2, 3], vec![]];
        assert_eq!(group_faces(&labels, 4), expected);
        assert_eq!(group_faces_u32(&labels.map(|l| l as u32), 4), expected);
    }
}
