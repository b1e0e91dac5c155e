//! Primitive type detection from curvature histograms (Section 4.2), adaptive tolerances
//! (eq. 7-9), robust fitting of the detected primitive and a noise estimate per region.
//!
//! Input: a mesh, its topology, per-vertex curvature and one label per face (any integers;
//! negative = unassigned). Every region (faces sharing a label) is processed independently and
//! in parallel:
//!
//! 1. **Interior vertices.** Curvature near a region's border mixes both sides (the estimator
//!    reaches `rings` rings), so the histograms use the region's vertices at graph distance
//!    at least `rings + 1` from any vertex touching another region or the mesh boundary; if
//!    fewer than [`MIN_INTERIOR`] (or 15% of the region) remain, the erosion is reduced ring by
//!    ring and the depth used is reported.
//! 2. **Histograms and tolerances.** KDE histograms of the normalized kmin, kmax and mean
//!    curvature (the paper's spec: h = 0.01), their means and standard deviations, and the
//!    tolerances of eq. 7 (plane zero), eq. 8 (sphere similarity interval) and eq. 9
//!    (cylinder zero).
//! 3. **Curvature type** (the paper's rule). To undo the min/max inversion of Section 4.2.3
//!    (on a concave cylinder the curved direction carries kmin, on a torus the constant
//!    curvature is kmin or kmax depending on the side), each vertex's two principal
//!    curvatures are re-paired by magnitude into `small` and `large` with their principal
//!    directions; the direction of `small` is the generator of cylinders and cones, and its
//!    coherence over the region (largest eigenvalue share of the directions' scatter) is
//!    reported. plane: both histogram peaks within the eq.-7 tolerance of zero; sphere: the
//!    kmin and kmax peaks closer than sigma_min + sigma_max (eq. 8 overlap), same sign;
//!    cylinder: `small` within the eq.-9 tolerance of zero and `large` constant (spread not
//!    above noise plus 5%); cone: `small` zero and `large` varying; torus: `large` constant and
//!    `small` non-zero (varying on a whole torus, constant on a fillet strip); otherwise other.
//! 4. **Fits and the next plausible type.** All five primitives are fitted (robust LM, see
//!    [`crate::fitting`]) on at most `max_fit_points` vertices. Degenerate fits (a cone of
//!    half-angle under 2 degrees, radii over 20 region sizes) are discarded. Every type is
//!    nested in a more complex one (a plane is a cylinder of infinite radius, a cylinder a cone
//!    of zero angle or a torus of infinite major radius), so the simplest type whose clipped
//!    residual sum is not significantly above the best fit's (F test, `model_f_critical`) is
//!    reported; `type_reason` says whether that confirms the curvature type or which next
//!    plausible type was taken and why.
//! 5. **Acceptance and noise.** RMS and the inlier share (|distance| <= distance tolerance) are
//!    computed on all the region's vertices. A region is *extracted* (accepted) when the inlier
//!    share reaches `min_inlier_share`; otherwise its type is `other` with the reason. The
//!    region's `noise_sigma` is the trimmed RMS (|r| <= 4 robust sigmas, truncation-corrected)
//!    of the residuals of its non-border vertices.
//!
//! Tolerances, two modes ([`ToleranceMode`]):
//! * `Adaptive` (the paper's curvature analysis): curvature tolerances from the region's own
//!   histograms (eq. 7-9); distance tolerance `inlier_sigmas` x the noise predicted from the
//!   region's curvature spread (calibrated on the synthetic set, [`curvature_noise_gain`]).
//! * `Fixed` (the paper's "mesh analysis" baseline): one curvature tolerance and one distance
//!   tolerance for the whole mesh, as multiples of the mean edge length.

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::fitting::{
    fit_best, init_cone, init_cylinder, init_plane, init_sphere, init_torus, median_abs,
    principal_axes, scatter, symmetric_eigen, Fit, FitOptions, PrimitiveType, Shape,
};
use crate::histogram::{kde, HistogramSpec};
use crate::mesh::vec3::{add, dot, normalized, scale};
use crate::mesh::Mesh;
use crate::topology::Topology;
use crate::Vec3;

/// Fewest interior vertices the histograms want before the erosion is reduced.
pub const MIN_INTERIOR: usize = 12;

/// Per-vertex curvature the detection reads (slices of [`crate::curvature::Curvature`]).
#[derive(Debug, Clone, Copy)]
pub struct CurvatureView<'a> {
    pub kmin: &'a [f64],
    pub kmax: &'a [f64],
    pub dmin: &'a [Vec3],
    pub dmax: &'a [Vec3],
    pub normals: &'a [Vec3],
    /// Rings of the estimator (sets the erosion and the noise calibration).
    pub rings: usize,
}

/// Where the tolerances come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ToleranceMode {
    /// Per region, from its curvature histograms (eq. 7-9): the paper's curvature analysis.
    Adaptive,
    /// One value for the mesh from its mean edge length: the paper's "mesh analysis" baseline.
    Fixed,
}

/// Options of [`detect`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrimitiveOptions {
    pub mode: ToleranceMode,
    /// Histograms of normalized curvature (default: the paper's 1001 bins on [-2, 2], h 0.01).
    pub histogram: HistogramSpec,
    /// Regions with fewer faces are `other` ("degenerate"). Default 1: a region of two
    /// triangles (four vertices) can still be a plane, as on sparse CAD exports; each type is
    /// only fitted to more vertices than it has parameters.
    pub min_faces: usize,
    /// Vertices used by the final fit of the chosen type (evenly strided subsample); RMS and
    /// inliers use all. Default 1000. Lower is faster; parameter errors grow as
    /// 1 / sqrt(points).
    pub max_fit_points: usize,
    /// Vertices used to screen all five types before the chosen one is refined. Default 300.
    /// Lower is faster but weakens the model selection (the F test) on large regions.
    pub screen_points: usize,
    /// Skip the types more complex than the curvature type once that one fits within 1.25x
    /// the curvature-predicted noise. Default false: 3x faster (0.46 s instead of 1.36 s on
    /// the 1M-face bench) but the type accuracy drops (synthetic 98.6 -> 97.1 %, real CAD
    /// meshes by up to 14 points) because a wrong curvature type then goes unchallenged.
    pub early_stop: bool,
    /// Inlier share needed to accept a fit ("extracted"). Default 0.8.
    pub min_inlier_share: f64,
    /// Model selection: a simpler type is kept unless the best fit lowers the clipped residual
    /// sum by an F statistic above this (per extra parameter, over the best fit's residual
    /// variance). Default 16 (type accuracy on the synthetic set: 6 -> 96.4%, 10 -> 98.8%, 16 and 25 -> 99.8%). Raising it prefers simpler types (a sphere for a narrow cone band
    /// under noise); lowering it lets structured noise pick needlessly complex types.
    pub model_f_critical: f64,
    /// Adaptive distance tolerance in predicted noise sigmas. Default 3.
    pub inlier_sigmas: f64,
    /// Floor of the adaptive distance tolerance, x mean edge. Default 0.02.
    pub distance_floor: f64,
    /// Cap of the adaptive distance tolerance, x mean edge. Default 0.5 (Gaussian noise of 0.3
    /// mean edge still puts 90% of the vertices within it). The curvature spread of
    /// a region holding several primitives (or a free form) is no noise, and would otherwise
    /// accept any fit.
    pub distance_cap: f64,
    /// Fixed mode: distance tolerance, x mean edge length. Default 0.2.
    pub fixed_distance_tolerance: f64,
    /// Fixed mode: curvature tolerance, normalized (x mean edge). Default 0.02 (2 h).
    pub fixed_curvature_tolerance: f64,
    pub fit: FitOptions,
}

impl Default for PrimitiveOptions {
    fn default() -> Self {
        PrimitiveOptions {
            mode: ToleranceMode::Adaptive,
            histogram: HistogramSpec::default(),
            min_faces: 1,
            max_fit_points: 1000,
            screen_points: 300,
            early_stop: false,
            min_inlier_share: 0.8,
            model_f_critical: 16.0,
            inlier_sigmas: 3.0,
            distance_floor: 0.02,
            distance_cap: 0.5,
            fixed_distance_tolerance: 0.2,
            fixed_curvature_tolerance: 0.02,
            fit: FitOptions::default(),
        }
    }
}

/// Ratio (robust std of normalized mean curvature) / (noise sigma / mean edge) of the
/// estimator at `rings`, measured on the planes of the synthetic set (Gaussian noise along the
/// normal, oracle regions, interior vertices; `bench/primitives_synthetic.py`).
pub fn curvature_noise_gain(rings: usize) -> f64 {
    match rings {
        0 | 1 => 0.40,
        2 => 0.165,
        3 => 0.080,
        4 => 0.048,
        r => 0.048 * (4.0 / r as f64).powi(2),
    }
}

/// Ratio of the noise spread of one principal curvature (the zero one of a cylinder) to that of
/// the mean curvature, measured alongside [`curvature_noise_gain`] (1.12-1.17 at rings 1-4).
pub const PRINCIPAL_NOISE_RATIO: f64 = 1.15;

/// Ratio for the constant (tube) curvature of a torus (measured 1.2 at rings 1-2).
pub const TUBE_NOISE_RATIO: f64 = 1.2;

/// Summary statistics of a region's curvature (normalized, x mean edge).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CurvatureStats {
    /// Interior vertices with finite curvature used.
    pub count: usize,
    /// Mean and std of the kmin, kmax and mean-curvature KDE histograms (stds include h).
    pub kmin_mean: f64,
    pub kmin_std: f64,
    pub kmax_mean: f64,
    pub kmax_std: f64,
    pub mean_mean: f64,
    pub mean_std: f64,
    /// Highest bin (mode) of the kmin and kmax histograms: where the values are, robust to the
    /// tails that border vertices add.
    pub kmin_mode: f64,
    pub kmax_mode: f64,
    /// Median and robust std (1.4826 MAD) of the curvatures re-paired by magnitude.
    pub small_median: f64,
    pub small_spread: f64,
    pub large_median: f64,
    pub large_spread: f64,
    /// Robust std of the mean curvature.
    pub mean_spread: f64,
    /// Coherence of the `small` principal directions: largest eigenvalue of their scatter over
    /// the count (1 = all parallel, as on a cylinder; 1/2 for directions spread in a plane).
    pub small_direction_coherence: f64,
}

/// Tolerances of a region. Curvatures normalized (x mean edge), distances in mesh units.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Tolerances {
    /// Eq. 7: (sigma_min + sigma_max) / 2 (fixed mode: the fixed curvature tolerance).
    pub plane_zero: f64,
    /// Eq. 8: [min(mu_min - s_min, mu_max - s_max), max(mu_min + s_min, mu_max + s_max)].
    pub sphere_interval: [f64; 2],
    /// Eq. 9: std of the histogram around zero (the `small` curvature: its robust spread
    /// combined with the kernel width h, i.e. the std of its KDE histogram).
    pub cylinder_zero: f64,
    /// Inlier distance.
    pub distance: f64,
    /// Noise predicted from the curvature spread (mesh units), behind the adaptive distance.
    pub curvature_noise_sigma: f64,
}

/// Eq. 7: the zero-curvature tolerance of a plane, (sigma_min + sigma_max) / 2.
pub fn plane_zero_tolerance(sigma_min: f64, sigma_max: f64) -> f64 {
    0.5 * (sigma_min + sigma_max)
}

/// Eq. 8: the curvature similarity interval of a sphere,
/// [min(mu_min - sigma_min, mu_max - sigma_max), max(mu_min + sigma_min, mu_max + sigma_max)].
pub fn sphere_interval(mu_min: f64, sigma_min: f64, mu_max: f64, sigma_max: f64) -> [f64; 2] {
    [(mu_min - sigma_min).min(mu_max - sigma_max), (mu_min + sigma_min).max(mu_max + sigma_max)]
}

/// One region's primitive.
#[derive(Debug, Clone, PartialEq)]
pub struct RegionPrimitive {
    pub label: i64,
    /// Final type (`Other` when not accepted or degenerate).
    pub kind: PrimitiveType,
    /// The fitted shape of `fitted_kind` (kept even when not accepted, for inspection).
    pub shape: Option<Shape>,
    pub fitted_kind: PrimitiveType,
    /// The type the curvature histograms gave (step 3).
    pub curvature_kind: PrimitiveType,
    pub type_reason: String,
    /// RMS distance of all region vertices to the fitted shape (mesh units); NaN if none.
    pub rms: f64,
    pub inlier_share: f64,
    pub accepted: bool,
    /// Std of the vertex displacement along the normal (mesh units); NaN if unknown.
    pub noise_sigma: f64,
    /// Vertices behind `noise_sigma`.
    pub noise_count: usize,
    /// "fit" (residuals) or "curvature" (calibrated spread) or "none".
    pub noise_source: &'static str,
    pub tolerances: Tolerances,
    pub stats: CurvatureStats,
    /// Eq. 11 quality coefficient (normalized curvature std).
    pub quality: f64,
    /// Sign of the curvature of curved types: true for bosses and balls.
    pub convex: Option<bool>,
    pub face_count: usize,
    pub vertex_count: usize,
    /// Erosion depth (rings) the histograms used.
    pub erosion: usize,
    /// Robust residual scale of every type fitted, mesh units.
    pub candidates: Vec<(PrimitiveType, f64)>,
}

/// Primitives of all regions, in ascending label order.
///
/// Errors: [`Error::LengthMismatch`] when labels or curvature arrays do not match the mesh.
pub fn detect(
    mesh: &Mesh,
    topology: &Topology,
    curvature: &CurvatureView<'_>,
    labels: &[i64],
    options: &PrimitiveOptions,
) -> Result<Vec<RegionPrimitive>> {
    check(mesh, curvature, labels)?;
    let e = topology.mean_edge_length;
    if !(e > 0.0 && e.is_finite()) {
        return Err(Error::InvalidParameter("mesh has no edge of positive length".into()));
    }
    let regions = Regions::build(labels);
    let vertex_region = vertex_regions(mesh, topology, labels);
    let depth = border_depth(topology, &vertex_region, curvature.rings + 1);
    let context = Context {
        mesh,
        curvature,
        options,
        mean_edge: e,
        vertex_region: &vertex_region,
        depth: &depth,
    };
    (0..regions.labels.len())
        .into_par_iter()
        .map(|r| {
            crate::cancel::check()?;
            Ok(context.region(regions.labels[r], regions.faces(r)))
        })
        .collect()
}

fn check(mesh: &Mesh, c: &CurvatureView<'_>, labels: &[i64]) -> Result<()> {
    let n = mesh.vertex_count();
    let pairs = [
        ("kmin", c.kmin.len()),
        ("kmax", c.kmax.len()),
        ("dmin", c.dmin.len()),
        ("dmax", c.dmax.len()),
        ("normals", c.normals.len()),
    ];
    for (what, found) in pairs {
        if found != n {
            return Err(Error::LengthMismatch { what, expected: n, found });
        }
    }
    if labels.len() != mesh.face_count() {
        return Err(Error::LengthMismatch {
            what: "labels",
            expected: mesh.face_count(),
            found: labels.len(),
        });
    }
    if c.rings == 0 {
        return Err(Error::InvalidParameter("curvature rings must be at least 1".into()));
    }
    Ok(())
}

/// Faces grouped by label (counting sort over the dense label index).
struct Regions {
    labels: Vec<i64>,
    offsets: Vec<usize>,
    faces: Vec<u32>,
}

impl Regions {
    fn build(labels: &[i64]) -> Regions {
        let mut unique: Vec<i64> = labels.iter().copied().filter(|&l| l >= 0).collect();
        unique.par_sort_unstable();
        unique.dedup();
        let index: Vec<usize> =
            labels
                .par_iter()
                .map(|l| {
                    if *l >= 0 {
                        unique.binary_search(l).unwrap_or(usize::MAX)
                    } else {
                        usize::MAX
                    }
                })
                .collect();
        let mut offsets = vec![0usize; unique.len() + 1];
        for &i in index.iter().filter(|&&i| i != usize::MAX) {
            offsets[i + 1] += 1;
        }
        for i in 0..unique.len() {
            offsets[i + 1] += offsets[i];
        }
        let mut cursor = offsets.clone();
        let mut faces = vec![0u32; offsets[unique.len()]];
        for (f, &i) in index.iter().enumerate() {
            if i != usize::MAX {
                faces[cursor[i]] = f as u32;
                cursor[i] += 1;
            }
        }
        Regions { labels: unique, offsets, faces }
    }

    fn faces(&self, r: usize) -> &[u32] {
        &self.faces[self.offsets[r]..self.offsets[r + 1]]
    }
}

/// Label of each vertex when all its faces share it and it is not on the mesh boundary;
/// `BORDER` when it touches two labels or the boundary, `NONE` without labelled faces.
const BORDER: i64 = i64::MIN;
const NONE: i64 = i64::MIN + 1;

fn vertex_regions(mesh: &Mesh, topology: &Topology, labels: &[i64]) -> Vec<i64> {
    (0..mesh.vertex_count())
        .into_par_iter()
        .map(|v| {
            let faces = topology.vertex_faces.row(v);
            let Some(&first) = faces.first() else {
                return NONE;
            };
            let label = labels[first as usize];
            if topology.boundary_vertex[v]
                || faces.iter().any(|&f| labels[f as usize] != label)
                || label < 0
            {
                return if label < 0 && faces.iter().all(|&f| labels[f as usize] < 0) {
                    NONE
                } else {
                    BORDER
                };
            }
            label
        })
        .collect()
}

/// Graph distance of each vertex to the nearest `BORDER` vertex, capped at `cap`.
fn border_depth(topology: &Topology, vertex_region: &[i64], cap: usize) -> Vec<u8> {
    let cap = cap.min(250) as u8;
    let mut depth = vec![cap; vertex_region.len()];
    let mut frontier: Vec<u32> = Vec::new();
    for (v, &r) in vertex_region.iter().enumerate() {
        if r == BORDER {
            depth[v] = 0;
            frontier.push(v as u32);
        }
    }
    let mut level = 0u8;
    while !frontier.is_empty() && level + 1 < cap {
        level += 1;
        let mut next = Vec::new();
        for &v in &frontier {
            for &w in topology.vertex_neighbors.row(v as usize) {
                if depth[w as usize] > level {
                    depth[w as usize] = level;
                    next.push(w);
                }
            }
        }
        frontier = next;
    }
    depth
}

/// What the five-type screening needs.
#[derive(Clone, Copy)]
struct FitInputs<'a> {
    sample: &'a [Vec3],
    init_points: &'a [Vec3],
    init_normals: &'a [Vec3],
    /// Face centroids and normals, for starts on sparse regions.
    faces: Option<(&'a [Vec3], &'a [Vec3])>,
    small_axis: Option<Vec3>,
    stats: &'a CurvatureStats,
    /// Early stop: the curvature type and the predicted noise.
    stop: Option<(PrimitiveType, f64)>,
    size: f64,
}

struct Context<'a> {
    mesh: &'a Mesh,
    curvature: &'a CurvatureView<'a>,
    options: &'a PrimitiveOptions,
    mean_edge: f64,
    vertex_region: &'a [i64],
    depth: &'a [u8],
}

impl Context<'_> {
    fn region(&self, label: i64, faces: &[u32]) -> RegionPrimitive {
        let mesh_faces = self.mesh.faces();
        let mut vertices: Vec<u32> = faces.iter().flat_map(|&f| mesh_faces[f as usize]).collect();
        vertices.sort_unstable();
        vertices.dedup();
        let mut out = RegionPrimitive {
            label,
            kind: PrimitiveType::Other,
            shape: None,
            fitted_kind: PrimitiveType::Other,
            curvature_kind: PrimitiveType::Other,
            type_reason: String::new(),
            rms: f64::NAN,
            inlier_share: f64::NAN,
            accepted: false,
            noise_sigma: f64::NAN,
            noise_count: 0,
            noise_source: "none",
            tolerances: Tolerances::default(),
            stats: CurvatureStats::default(),
            quality: f64::NAN,
            convex: None,
            face_count: faces.len(),
            vertex_count: vertices.len(),
            erosion: 0,
            candidates: Vec::new(),
        };
        let points: Vec<Vec3> =
            vertices.iter().map(|&v| self.mesh.vertices()[v as usize]).collect();
        if faces.len() < self.options.min_faces || vertices.len() < 4 {
            out.type_reason = format!(
                "degenerate: {} faces, {} vertices (at least {} faces needed)",
                faces.len(),
                vertices.len(),
                self.options.min_faces
            );
            return out;
        }
        let (centroid, spread, _) = principal_axes(&points);
        let flat_enough = spread[2] > 0.0 && spread[1] > 1e-12 * spread[2];
        if !flat_enough {
            out.type_reason = "degenerate: collinear or coincident points".into();
            return out;
        }
        let size = 2.0 * (spread[0] + spread[1] + spread[2]).sqrt().max(self.mean_edge);
        let (interior, erosion) = self.interior(label, &vertices);
        out.erosion = erosion;
        let (stats, small_axis) = self.statistics(&interior);
        out.stats = stats;
        out.tolerances = self.tolerances(&stats, out.kind);
        let (curvature_kind, curvature_reason) = self.curvature_type(&stats, &out.tolerances);
        out.curvature_kind = curvature_kind;
        // Quality coefficient and the curvature-noise tolerance follow the curvature type.
        out.tolerances = self.tolerances(&stats, curvature_kind);

        // Fit on a strided subsample of all vertices; initial axes from interior normals.
        let normals = self.curvature.normals;
        let stride = vertices.len().div_ceil(self.options.max_fit_points.max(10));
        let sample: Vec<Vec3> = points.iter().step_by(stride).copied().collect();
        let screen_stride = vertices.len().div_ceil(self.options.screen_points.max(10));
        let screen: Vec<Vec3> = points.iter().step_by(screen_stride).copied().collect();
        let init_vertices: Vec<u32> = if interior.len() >= 10 {
            interior.clone()
        } else {
            vertices.iter().copied().filter(|&v| finite3(normals[v as usize])).collect()
        };
        let init_stride = init_vertices.len().div_ceil(self.options.max_fit_points.max(10)).max(1);
        let init_points: Vec<Vec3> = init_vertices
            .iter()
            .step_by(init_stride)
            .map(|&v| self.mesh.vertices()[v as usize])
            .collect();
        let init_normals: Vec<Vec3> =
            init_vertices.iter().step_by(init_stride).map(|&v| normals[v as usize]).collect();
        // Face centroids and normals: exact planes of the tessellation, reliable where the
        // region has (almost) no interior vertex, as on sparse CAD exports.
        let face_stride = faces.len().div_ceil(self.options.screen_points.max(10));
        let mut face_points = Vec::new();
        let mut face_normals = Vec::new();
        for &f in faces.iter().step_by(face_stride) {
            let [a, b, c] = mesh_faces[f as usize].map(|i| self.mesh.vertices()[i as usize]);
            let n = crate::mesh::vec3::cross(
                crate::mesh::vec3::sub(b, a),
                crate::mesh::vec3::sub(c, a),
            );
            if let Some(n) = normalized(n) {
                face_points.push(scale(add(add(a, b), c), 1.0 / 3.0));
                face_normals.push(n);
            }
        }
        let sparse = erosion <= 1 || interior.len() * 2 < vertices.len();
        let faces_for_init = sparse.then_some((&face_points[..], &face_normals[..]));
        // Screen all five types on a small subsample, then refine the chosen one on more.
        let fits = self.fit_all(&FitInputs {
            sample: &screen,
            init_points: &init_points,
            init_normals: &init_normals,
            faces: faces_for_init,
            small_axis,
            stats: &stats,
            stop: self
                .options
                .early_stop
                .then_some((curvature_kind, out.tolerances.curvature_noise_sigma))
                .filter(|(_, noise)| noise.is_finite() && *noise > 0.0),
            size,
        });
        out.candidates = fits.iter().map(|(k, f)| (*k, f.robust_scale)).collect();
        let mut chosen =
            self.select(&fits, &screen, &face_points, curvature_kind, stats.small_median, size);
        if sample.len() > screen.len() {
            // Refine the chosen type and the best-screened one on the larger sample and decide
            // between them again, with the power of the larger sample.
            let options = FitOptions { scale_floor: 1e-9 * size, ..self.options.fit };
            let best = fits
                .iter()
                .filter(|(_, f)| !degenerate(&f.shape, size))
                .min_by(|a, b| a.1.robust_scale.total_cmp(&b.1.robust_scale))
                .copied();
            if let Some((kind, fit, reason)) = chosen.take() {
                let mut finals = vec![(
                    kind,
                    crate::fitting::refine(fit.shape, &sample, size, &options).unwrap_or(fit),
                )];
                if let Some((best_kind, best_fit)) = best.filter(|(k, _)| *k != kind) {
                    let refined = crate::fitting::refine(best_fit.shape, &sample, size, &options)
                        .unwrap_or(best_fit);
                    finals.push((best_kind, refined));
                    finals.sort_by_key(|(k, _)| k.parameter_count());
                    chosen = self
                        .select(
                            &finals,
                            &sample,
                            &face_points,
                            curvature_kind,
                            stats.small_median,
                            size,
                        )
                        .map(|(k, f, r)| {
                            if k == kind {
                                (k, f, reason.clone())
                            } else {
                                (k, f, format!("{r} (on {} vertices)", sample.len()))
                            }
                        });
                } else {
                    chosen = Some((kind, finals[0].1, reason));
                }
            }
        }
        let Some((kind, fit, reason)) = chosen else {
            out.type_reason = format!("{curvature_reason}; no primitive could be fitted");
            out.noise_sigma = out.tolerances.curvature_noise_sigma;
            out.noise_source = "curvature";
            return out;
        };
        let shape = fit.shape.canonical(centroid, self.mean_normal(&vertices));
        out.shape = Some(shape);
        out.fitted_kind = kind;
        out.convex = convexity(&shape, &points, &vertices, normals);
        let distances: Vec<f64> = points.iter().map(|&p| shape.distance(p)).collect();
        out.rms = (distances.iter().map(|d| d * d).sum::<f64>() / distances.len() as f64).sqrt();
        let tol = out.tolerances.distance;
        out.inlier_share =
            distances.iter().filter(|d| d.abs() <= tol).count() as f64 / distances.len() as f64;
        let own: Vec<f64> = vertices
            .iter()
            .zip(&distances)
            .filter(|(&v, _)| self.vertex_region[v as usize] == label)
            .map(|(_, &d)| d)
            .collect();
        let residuals = if own.len() >= 10 { own } else { distances };
        out.noise_count = residuals.len();
        out.noise_sigma = trimmed_sigma(&residuals, kind.parameter_count());
        out.noise_source = "fit";
        out.accepted = out.inlier_share >= self.options.min_inlier_share;
        out.quality = quality_coefficient(kind, &stats);
        if out.accepted {
            out.kind = kind;
            out.type_reason = format!("{curvature_reason}; {reason}");
        } else {
            out.type_reason = format!(
                "{curvature_reason}; {reason}; rejected: only {:.0}% of the vertices within \
                 {:.3} of the {}",
                100.0 * out.inlier_share,
                tol,
                kind.name()
            );
        }
        out
    }

    fn mean_normal(&self, vertices: &[u32]) -> Vec3 {
        let mut n = [0.0; 3];
        for &v in vertices {
            let m = self.curvature.normals[v as usize];
            if finite3(m) {
                n = add(n, m);
            }
        }
        n
    }

    /// Region vertices far enough from the border, reducing the erosion when too few remain.
    fn interior(&self, label: i64, vertices: &[u32]) -> (Vec<u32>, usize) {
        let usable = |v: u32| {
            let v = v as usize;
            self.curvature.kmin[v].is_finite() && self.curvature.kmax[v].is_finite()
        };
        let wanted = MIN_INTERIOR.max(vertices.len() * 15 / 100);
        for erosion in (1..=self.curvature.rings + 1).rev() {
            let chosen: Vec<u32> = vertices
                .iter()
                .copied()
                .filter(|&v| {
                    self.vertex_region[v as usize] == label
                        && self.depth[v as usize] as usize >= erosion
                        && usable(v)
                })
                .collect();
            if chosen.len() >= wanted || (erosion == 1 && chosen.len() >= 3) {
                return (chosen, erosion);
            }
        }
        (vertices.iter().copied().filter(|&v| usable(v)).collect(), 0)
    }

    fn statistics(&self, interior: &[u32]) -> (CurvatureStats, Option<Vec3>) {
        let e = self.mean_edge;
        let c = self.curvature;
        let mut stats = CurvatureStats { count: interior.len(), ..Default::default() };
        if interior.is_empty() {
            let nan = f64::NAN;
            stats.kmin_mean = nan;
            stats.kmin_std = nan;
            stats.kmax_mean = nan;
            stats.kmax_std = nan;
            stats.mean_mean = nan;
            stats.mean_std = nan;
            stats.kmin_mode = nan;
            stats.kmax_mode = nan;
            stats.small_median = nan;
            stats.small_spread = nan;
            stats.large_median = nan;
            stats.large_spread = nan;
            stats.mean_spread = nan;
            return (stats, None);
        }
        let kmin: Vec<f64> = interior.iter().map(|&v| c.kmin[v as usize] * e).collect();
        let kmax: Vec<f64> = interior.iter().map(|&v| c.kmax[v as usize] * e).collect();
        let mean: Vec<f64> = kmin.iter().zip(&kmax).map(|(a, b)| 0.5 * (a + b)).collect();
        let moments = |values: &[f64]| match kde(values, &self.options.histogram) {
            Ok(h) => {
                let m = crate::analysis::moments(&h);
                let top = h
                    .density
                    .iter()
                    .enumerate()
                    .max_by(|a, b| a.1.total_cmp(b.1))
                    .map_or(f64::NAN, |(i, _)| h.centers[i]);
                (m.mean, m.std, top)
            }
            Err(_) => (f64::NAN, f64::NAN, f64::NAN),
        };
        (stats.kmin_mean, stats.kmin_std, stats.kmin_mode) = moments(&kmin);
        (stats.kmax_mean, stats.kmax_std, stats.kmax_mode) = moments(&kmax);
        (stats.mean_mean, stats.mean_std, _) = moments(&mean);
        let mut small = Vec::with_capacity(interior.len());
        let mut large = Vec::with_capacity(interior.len());
        let mut small_directions = Vec::with_capacity(interior.len());
        for (i, &v) in interior.iter().enumerate() {
            if kmin[i].abs() <= kmax[i].abs() {
                small.push(kmin[i]);
                large.push(kmax[i]);
                small_directions.push(c.dmin[v as usize]);
            } else {
                small.push(kmax[i]);
                large.push(kmin[i]);
                small_directions.push(c.dmax[v as usize]);
            }
        }
        (stats.small_median, stats.small_spread) = robust_location(&small);
        (stats.large_median, stats.large_spread) = robust_location(&large);
        stats.mean_spread = robust_location(&mean).1;
        let directions = small_directions.iter().copied().filter(|d| finite3(*d));
        let (values, vectors) = symmetric_eigen(scatter(directions, false));
        let total = values.iter().sum::<f64>();
        stats.small_direction_coherence = if total > 0.0 { values[2] / total } else { f64::NAN };
        (stats, normalized(vectors[2]))
    }

    fn tolerances(&self, s: &CurvatureStats, kind: PrimitiveType) -> Tolerances {
        let e = self.mean_edge;
        let gain = curvature_noise_gain(self.curvature.rings);
        // The curvature spread that is noise only, given the type: mean curvature for
        // planes, spheres and free forms, the zero curvature of cylinders and cones, the
        // constant one of tori (each scaled to the mean curvature's gain).
        let noise_spread = match kind {
            PrimitiveType::Cylinder | PrimitiveType::Cone => s.small_spread / PRINCIPAL_NOISE_RATIO,
            PrimitiveType::Torus => s.large_spread / TUBE_NOISE_RATIO,
            _ => s.mean_spread,
        };
        let curvature_noise_sigma = noise_spread / gain * e;
        match self.options.mode {
            ToleranceMode::Adaptive => Tolerances {
                plane_zero: plane_zero_tolerance(s.kmin_std, s.kmax_std),
                sphere_interval: sphere_interval(s.kmin_mean, s.kmin_std, s.kmax_mean, s.kmax_std),
                cylinder_zero: s.small_spread.hypot(self.options.histogram.bandwidth),
                distance: (self.options.inlier_sigmas * curvature_noise_sigma)
                    .max(self.options.distance_floor * e)
                    .min(self.options.distance_cap * e),
                curvature_noise_sigma,
            },
            ToleranceMode::Fixed => {
                let t = self.options.fixed_curvature_tolerance;
                let centre = 0.5 * (s.kmin_mean + s.kmax_mean);
                Tolerances {
                    plane_zero: t,
                    sphere_interval: [centre - t, centre + t],
                    cylinder_zero: t,
                    distance: self.options.fixed_distance_tolerance * e,
                    curvature_noise_sigma,
                }
            }
        }
    }

    /// The paper's curvature rule (module documentation, step 3).
    fn curvature_type(&self, s: &CurvatureStats, t: &Tolerances) -> (PrimitiveType, String) {
        if s.count == 0 || !s.kmin_mean.is_finite() {
            return (PrimitiveType::Other, "curvature: no interior vertex".into());
        }
        let zero_plane = t.plane_zero.max(self.options.histogram.bandwidth);
        if s.kmin_mode.abs() <= zero_plane && s.kmax_mode.abs() <= zero_plane {
            return (
                PrimitiveType::Plane,
                format!(
                    "curvature: plane (kmin, kmax peaks {:.3}, {:.3} within eq.7 {:.3})",
                    s.kmin_mode, s.kmax_mode, zero_plane
                ),
            );
        }
        let similar = match self.options.mode {
            ToleranceMode::Adaptive => (s.kmax_mode - s.kmin_mode).abs() <= s.kmin_std + s.kmax_std,
            ToleranceMode::Fixed => (s.kmax_mode - s.kmin_mode).abs() <= 2.0 * t.plane_zero,
        };
        if similar && s.kmin_mode.signum() == s.kmax_mode.signum() {
            return (
                PrimitiveType::Sphere,
                format!(
                    "curvature: sphere (kmin, kmax peaks {:.3}, {:.3} in eq.8 [{:.3}, {:.3}])",
                    s.kmin_mode, s.kmax_mode, t.sphere_interval[0], t.sphere_interval[1]
                ),
            );
        }
        let zero = t.cylinder_zero.max(self.options.histogram.bandwidth);
        // Spread of a curvature beyond the noise seen on the other one, relative to its size.
        let varies = |spread: f64, noise: f64, level: f64| {
            spread * spread > noise * noise + (0.05 * level).powi(2)
        };
        if s.small_median.abs() <= zero {
            let kind = if varies(s.large_spread, s.small_spread, s.large_median) {
                PrimitiveType::Cone
            } else {
                PrimitiveType::Cylinder
            };
            return (
                kind,
                format!(
                    "curvature: {} (small {:.3} within eq.9 {:.3}, large {:.3} +- {:.3})",
                    kind.name(),
                    s.small_median,
                    zero,
                    s.large_median,
                    s.large_spread
                ),
            );
        }
        // Torus: the tube curvature is constant; the other varies over a whole torus and is
        // (nearly) constant on a fillet strip, where both are then non-zero and different.
        if !varies(s.large_spread, s.small_spread.min(s.large_spread), s.large_median) {
            return (
                PrimitiveType::Torus,
                format!(
                    "curvature: torus (large {:.3} +- {:.3} constant, small {:.3} +- {:.3} \
                     non-zero)",
                    s.large_median, s.large_spread, s.small_median, s.small_spread
                ),
            );
        }
        (
            PrimitiveType::Other,
            format!(
                "curvature: no primitive signature (small {:.3} +- {:.3}, large {:.3} +- {:.3})",
                s.small_median, s.small_spread, s.large_median, s.large_spread
            ),
        )
    }

    fn fit_all(&self, input: &FitInputs<'_>) -> Vec<(PrimitiveType, Fit)> {
        let FitInputs { sample, init_points, init_normals, faces, small_axis, stats, stop, size } =
            *input;
        let options = FitOptions { scale_floor: 1e-9 * size, robust_rounds: 2, ..self.options.fit };
        let mut out = Vec::with_capacity(5);
        // Types are fitted simplest first; once the curvature type fits at the noise level the
        // curvature predicts, the more complex types (its supersets) cannot win the F test by
        // much and are skipped.
        let mut done = false;
        let mut push = |kind: PrimitiveType, starts: Vec<Shape>| {
            if done {
                return;
            }
            if let Some(fit) = fit_best(&starts, sample, size, &options) {
                if let Some((stop_kind, noise)) = stop {
                    done = kind == stop_kind && fit.robust_scale <= 1.25 * noise;
                }
                out.push((kind, fit));
            }
        };
        // Plane and sphere starts from all the sampled points (a narrow strip's interior can be
        // nearly collinear); the axis-based starts from interior normals.
        push(PrimitiveType::Plane, init_plane(sample).into_iter().collect());
        push(PrimitiveType::Sphere, init_sphere(sample).into_iter().collect());
        let mut cylinders = init_cylinder(init_points, init_normals, small_axis);
        let mut cones: Vec<Shape> = init_cone(init_points, init_normals).into_iter().collect();
        if let Some((centroids, normals)) = faces {
            cylinders.extend(init_cylinder(centroids, normals, None));
            cones.extend(init_cone(centroids, normals));
        }
        push(PrimitiveType::Cylinder, cylinders);
        push(PrimitiveType::Cone, cones);
        let tube = stats.large_median / self.mean_edge;
        push(
            PrimitiveType::Torus,
            init_torus(init_points, init_normals, tube).into_iter().collect(),
        );
        out
    }

    /// The type to report among the fits: the simplest whose robust residual sum is not
    /// significantly above the best fit's (F statistic at most `f_critical`), which is the
    /// curvature type whenever that one passes too and no simpler type does.
    fn select(
        &self,
        fits: &[(PrimitiveType, Fit)],
        sample: &[Vec3],
        face_points: &[Vec3],
        curvature_kind: PrimitiveType,
        small_curvature: f64,
        size: f64,
    ) -> Option<(PrimitiveType, Fit, String)> {
        let plausible: Vec<&(PrimitiveType, Fit)> =
            fits.iter().filter(|(_, f)| !degenerate(&f.shape, size)).collect();
        let best = plausible
            .iter()
            .min_by(|a, b| a.1.robust_scale.total_cmp(&b.1.robust_scale))
            .copied()?;
        // Residual sums with the same Huber-like clip for every model: 3 robust sigmas of the
        // best fit (plus a hair so that noise-free fits compare too).
        let clip = 3.0 * best.1.robust_scale + 1e-6 * self.mean_edge;
        let rss = |shape: &Shape| -> f64 {
            sample.iter().map(|&p| shape.distance(p).powi(2).min(clip * clip)).sum()
        };
        // Residuals under 1e-8 edge lengths are rounding: exact fits of several types tie.
        let n = sample.len() as f64;
        let best_rss = rss(&best.1.shape).max(n * (1e-8 * self.mean_edge).powi(2));
        let dof = (n - best.0.parameter_count() as f64).max(1.0);
        let f_statistic = |kind: PrimitiveType, shape: &Shape| -> f64 {
            let extra = (best.0.parameter_count() as f64 - kind.parameter_count() as f64).max(1.0);
            ((rss(shape) - best_rss).max(0.0) / extra) / (best_rss / dof)
        };
        let f_critical = self.options.model_f_critical;
        let passing: Vec<(PrimitiveType, Fit, f64)> = plausible
            .iter()
            .map(|(k, f)| (*k, *f, f_statistic(*k, &f.shape)))
            .filter(|(_, _, f)| *f <= f_critical)
            .collect();
        let (mut kind, mut fit, mut f) = *passing.first()?;
        // Types that fit the vertices alike can differ between them: two coaxial circles of
        // vertices (a sparse cylinder) lie exactly on a sphere too, but the triangles' centroids
        // do not. A more complex passing type whose centroids sit at under half the distance
        // (and the simpler's at least 1% of an edge away) wins.
        let centroid_rms = |shape: &Shape| -> f64 {
            let shape = shape.prepared();
            let sum: f64 = face_points.iter().map(|&p| shape.distance(p).powi(2)).sum();
            (sum / face_points.len().max(1) as f64).sqrt()
        };
        let mut chord = String::new();
        if passing.len() > 1 && !face_points.is_empty() {
            let first = centroid_rms(&fit.shape);
            if first > 0.01 * self.mean_edge {
                if let Some(better) =
                    passing[1..].iter().find(|(_, g, _)| centroid_rms(&g.shape) < 0.5 * first)
                {
                    chord = format!(
                        "{} and {} fit the vertices alike, face centroids {:.3e} vs {:.3e}: {}; ",
                        kind.name(),
                        better.0.name(),
                        first,
                        centroid_rms(&better.1.shape),
                        better.0.name()
                    );
                    (kind, fit, f) = *better;
                }
            }
        }
        // A narrow zone of a sphere and a narrow band of a cone fit equally well under noise.
        // The principal curvature along the band tells them apart when it can be measured (1/R
        // on a sphere, 0 on a cone); on a band a few edges wide it cannot, and the CAD prior
        // decides: a zone spanning under 40 degrees of latitude is a chamfer (cone).
        let mut band = chord;
        if let (Shape::Sphere { center, radius }, Some(cone)) =
            (fit.shape, passing.iter().find(|(k, _, _)| *k == PrimitiveType::Cone))
        {
            let sphere_curvature = self.mean_edge / radius;
            let latitude = match cone.1.shape {
                Shape::Cone { axis, .. } => latitude_span(sample, center, axis),
                _ => f64::NAN,
            };
            if small_curvature.abs() < 0.5 * sphere_curvature || latitude < 40.0 {
                band = format!(
                    "sphere and cone fit alike; smaller curvature {small_curvature:.3} vs \
                     sphere {sphere_curvature:.3}, zone spans {latitude:.0} deg of latitude: \
                     cone; "
                );
                (kind, fit, f) = *cone;
            }
        }
        if kind == curvature_kind {
            return Some((
                kind,
                fit,
                format!("{band}fit confirms (robust residual {:.3e})", fit.robust_scale),
            ));
        }
        let proposed = fits
            .iter()
            .find(|(k, _)| *k == curvature_kind)
            .map(|(k, pf)| {
                let f_proposed = f_statistic(*k, &pf.shape);
                if degenerate(&pf.shape, size) {
                    format!("the {} fit degenerates", curvature_kind.name())
                } else if f_proposed > f_critical {
                    format!(
                        "the {} fits worse (robust residual {:.3e}, F {:.1})",
                        curvature_kind.name(),
                        pf.robust_scale,
                        f_proposed
                    )
                } else {
                    format!("the {} fits no better than a simpler type", curvature_kind.name())
                }
            })
            .unwrap_or_else(|| format!("no {} could be fitted", curvature_kind.name()));
        Some((
            kind,
            fit,
            format!(
                "{band}{proposed}: next plausible type {} (robust residual {:.3e}, F {:.1} vs best {})",
                kind.name(),
                fit.robust_scale,
                f,
                best.0.name()
            ),
        ))
    }
}

/// Span (degrees, 2%-98% quantiles) of the angle between `axis` and the directions from
/// `center` to the points: the latitude band a sphere zone covers.
fn latitude_span(points: &[Vec3], center: Vec3, axis: Vec3) -> f64 {
    let mut angles: Vec<f64> = points
        .iter()
        .filter_map(|&p| normalized(crate::mesh::vec3::sub(p, center)))
        .map(|d| dot(d, axis).clamp(-1.0, 1.0).acos().to_degrees())
        .collect();
    if angles.len() < 3 {
        return f64::NAN;
    }
    angles.sort_by(|a, b| a.total_cmp(b));
    let at = |q: f64| angles[((angles.len() - 1) as f64 * q).round() as usize];
    at(0.98) - at(0.02)
}

fn finite3(v: Vec3) -> bool {
    v.iter().all(|c| c.is_finite())
}

/// A fit that is really a simpler surface or flew off.
fn degenerate(shape: &Shape, size: f64) -> bool {
    let far = 20.0 * size;
    match *shape {
        Shape::Plane { .. } => false,
        Shape::Sphere { radius, .. } => radius > far,
        Shape::Cylinder { radius, .. } => radius > far,
        Shape::Cone { half_angle, .. } => {
            let deg = half_angle.to_degrees();
            !(2.0..=88.0).contains(&deg)
        }
        Shape::Torus { major_radius, minor_radius, .. } => {
            major_radius > far || minor_radius > far || major_radius < 0.05 * minor_radius
        }
    }
}

/// Median and 1.4826 MAD of the finite values.
fn robust_location(values: &[f64]) -> (f64, f64) {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mid = v.len() / 2;
    let median = *v.select_nth_unstable_by(mid, |a, b| a.total_cmp(b)).1;
    v.iter_mut().for_each(|x| *x -= median);
    (median, 1.4826 * median_abs(&mut v))
}

/// Std of residuals: RMS of those within 4 robust sigmas of zero, corrected for the truncation
/// (x 1 / sqrt(0.99893)) and the fitted parameters (x sqrt(n / (n - p))).
pub fn trimmed_sigma(residuals: &[f64], parameters: usize) -> f64 {
    let n = residuals.len();
    if n <= parameters + 1 {
        return f64::NAN;
    }
    let robust = 1.4826 * median_abs(&mut residuals.to_vec());
    let cut = 4.0 * robust;
    let kept: Vec<f64> = residuals.iter().copied().filter(|r| r.abs() <= cut).collect();
    if kept.len() <= parameters {
        return robust;
    }
    let rms = (kept.iter().map(|r| r * r).sum::<f64>() / kept.len() as f64).sqrt();
    rms / 0.99893f64.sqrt() * (kept.len() as f64 / (kept.len() - parameters) as f64).sqrt()
}

/// Eq. 11 (paper): plane and sphere sigma_mean, cylinder max(sigma_min, sigma_max); extended
/// to cones (the zero curvature's std, eq. 9 style), tori (the constant curvature's std) and
/// other (sigma_mean). Normalized curvature units.
pub fn quality_coefficient(kind: PrimitiveType, s: &CurvatureStats) -> f64 {
    match kind {
        PrimitiveType::Plane | PrimitiveType::Sphere | PrimitiveType::Other => s.mean_std,
        PrimitiveType::Cylinder => s.kmin_std.max(s.kmax_std),
        PrimitiveType::Cone => s.small_spread,
        PrimitiveType::Torus => s.large_spread,
    }
}

/// Convex (boss, ball) when the surface curves away from the outward normals.
fn convexity(shape: &Shape, points: &[Vec3], vertices: &[u32], normals: &[Vec3]) -> Option<bool> {
    let outward = |p: Vec3, n: Vec3, towards_centre: Vec3| {
        dot(n, scale(towards_centre, -1.0)) > 0.0 && finite3(p)
    };
    let mut votes = 0i64;
    for (p, &v) in points.iter().zip(vertices) {
        let n = normals[v as usize];
        if !finite3(n) {
            continue;
        }
        let centre_direction = match *shape {
            Shape::Plane { .. } => return None,
            Shape::Sphere { center, .. } => crate::mesh::vec3::sub(center, *p),
            Shape::Cylinder { axis, point, .. } => {
                let w = crate::mesh::vec3::sub(point, *p);
                crate::mesh::vec3::sub(w, scale(axis, dot(w, axis)))
            }
            Shape::Cone { apex, axis, .. } => {
                let w = crate::mesh::vec3::sub(apex, *p);
                crate::mesh::vec3::sub(w, scale(axis, dot(w, axis)))
            }
            Shape::Torus { center, axis, major_radius, .. } => {
                let w = crate::mesh::vec3::sub(*p, center);
                let radial = crate::mesh::vec3::sub(w, scale(axis, dot(w, axis)));
                let tube = add(center, scale(normalized(radial).unwrap_or([0.0; 3]), major_radius));
                crate::mesh::vec3::sub(tube, *p)
            }
        };
        votes += if outward(*p, n, centre_direction) { 1 } else { -1 };
    }
    Some(votes > 0)
}
