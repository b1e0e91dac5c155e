//! Primitive type detection from curvature histograms (paper Section 4.2), adaptive tolerances
//! (eq. 7-9), robust fitting of the detected primitive and a noise estimate per region.
//!
//! Input: a mesh, its topology, per-vertex curvature and one label per face (any integers;
//! negative = unassigned). Every region (faces sharing a label) is processed independently and
//! in parallel (`region.rs` runs the steps), one file a step:
//!
//! 1. **Interior vertices** ([`interior`]). Curvature near a region's border mixes both sides
//!    (the estimator reaches `rings` rings), so the histograms use the region's vertices at
//!    graph distance at least `rings + 1` from any vertex touching another region or the mesh
//!    boundary; if fewer than [`MIN_INTERIOR`] (or 15% of the region) remain, the erosion is
//!    reduced ring by ring and the depth used is reported.
//! 2. **Histograms and tolerances** ([`statistics`], [`tolerances`]). KDE histograms of the
//!    normalized kmin, kmax and mean curvature (the paper's spec: h = 0.01), their means and
//!    standard deviations, and the tolerances of eq. 7 (plane zero), eq. 8 (sphere similarity
//!    interval) and eq. 9 (cylinder zero).
//! 3. **Curvature type** ([`curvature_rule`], the paper's rule). To undo the min/max inversion
//!    of Section 4.2.3 (on a concave cylinder the curved direction carries kmin, on a torus the
//!    constant curvature is kmin or kmax depending on the side), each vertex's two principal
//!    curvatures are re-paired by magnitude into `small` and `large` with their principal
//!    directions; the direction of `small` is the generator of cylinders and cones, and its
//!    coherence over the region (largest eigenvalue share of the directions' scatter) is
//!    reported. plane: both histogram peaks within the eq.-7 tolerance of zero; sphere: the
//!    kmin and kmax peaks closer than sigma_min + sigma_max (eq. 8 overlap), same sign;
//!    cylinder: `small` within the eq.-9 tolerance of zero and `large` constant (spread not
//!    above noise plus 5%); cone: `small` zero and `large` varying; torus: `large` constant and
//!    `small` non-zero (varying on a whole torus, constant on a fillet strip); otherwise other.
//! 4. **Fits and the next plausible type** ([`selection`]). All five primitives are fitted
//!    (robust LM, see [`crate::fitting`]) on at most `max_fit_points` vertices. Degenerate fits
//!    (a cone of half-angle under 2 degrees, radii over 20 region sizes) are discarded. Every
//!    type is nested in a more complex one (a plane is a cylinder of infinite radius, a
//!    cylinder a cone of zero angle or a torus of infinite major radius), so the simplest type
//!    whose clipped residual sum is not significantly above the best fit's (F test,
//!    `model_f_critical`) is reported; a passing type not nested with it (a cylinder against
//!    a sphere) is compared by the Bayesian information criterion instead, and the chosen
//!    type's non-nested rivals are refined with it on the full sample. A type whose clipped
//!    residual sum the mesh's measured vertex noise ([`vertex_noise`]) explains (chi-square
//!    within sqrt(`model_f_critical`) standard deviations) passes too: a better fit than the
//!    noise follows the noise or a neighbour (not where the best fit is exact: there the
//!    measure found tessellation, not noise). `type_reason` says
//!    whether that confirms the curvature type or which next plausible type was taken and why.
//! 5. **Acceptance and noise** ([`acceptance`]). RMS and the inlier share (|distance| <=
//!    distance tolerance) are computed on all the region's vertices. A region is *extracted*
//!    (accepted) when the inlier share reaches `min_inlier_share`; otherwise its type is `other`
//!    with the reason. The region's `noise_sigma` is the trimmed RMS (|r| <= 4 robust sigmas,
//!    truncation-corrected) of the residuals of its non-border vertices; the sign of the
//!    curvature of curved types comes from [`convexity`]. Beyond the paper, a curved fit whose
//!    residuals are structured (lag-one correlation along edges above 1/2) and whose sigma
//!    exceeds the mesh's vertex noise ([`vertex_noise`], local quadrics) by more than
//!    `max_misfit_ratio` in variance is rejected too: a free form is `other`.
//!
//! Tolerances, two modes ([`ToleranceMode`]):
//! * `Adaptive` (the paper's curvature analysis): curvature tolerances from the region's own
//!   histograms (eq. 7-9); distance tolerance `inlier_sigmas` x the noise predicted from the
//!   region's curvature spread (calibrated on the synthetic set, [`curvature_noise_gain`]).
//! * `Fixed` (the paper's "mesh analysis" baseline): one curvature tolerance and one distance
//!   tolerance for the whole mesh, as multiples of the mean edge length.
//!
//! Measured speed and accuracy of the options: `docs/performance.md` and `docs/primitives.md`.

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::fitting::{FitOptions, PrimitiveType, Shape};
use crate::histogram::HistogramSpec;
use crate::mesh::Mesh;
use crate::topology::Topology;
use crate::vec3::Vec3;

pub mod acceptance;
pub mod convexity;
pub mod curvature_rule;
pub mod interior;
mod region;
pub mod selection;
pub mod statistics;
pub mod tolerances;
pub mod vertex_noise;

pub use acceptance::{quality_coefficient, trimmed_sigma, ResidualStructure, MAX_MISFIT_RATIO};
pub use interior::MIN_INTERIOR;
pub use statistics::CurvatureStats;
pub use tolerances::{
    curvature_noise_gain, plane_zero_tolerance, sphere_interval, Tolerances, PRINCIPAL_NOISE_RATIO,
    TUBE_NOISE_RATIO,
};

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

impl<'a> CurvatureView<'a> {
    /// The view of a computed curvature at `rings` rings.
    pub fn of(curvature: &'a crate::curvature::Curvature, rings: usize) -> CurvatureView<'a> {
        CurvatureView {
            kmin: &curvature.kmin,
            kmax: &curvature.kmax,
            dmin: &curvature.dmin,
            dmax: &curvature.dmax,
            normals: &curvature.normals,
            rings,
        }
    }
}

/// Where the tolerances come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ToleranceMode {
    /// Per region, from its curvature histograms (eq. 7-9): the paper's curvature analysis.
    Adaptive,
    /// One value for the mesh from its mean edge length: the paper's "mesh analysis" baseline.
    Fixed,
}

impl ToleranceMode {
    /// The lower-case name (`adaptive`, `fixed`).
    pub fn name(self) -> &'static str {
        match self {
            ToleranceMode::Adaptive => "adaptive",
            ToleranceMode::Fixed => "fixed",
        }
    }
}

impl std::str::FromStr for ToleranceMode {
    type Err = Error;

    fn from_str(name: &str) -> Result<Self> {
        match name {
            "adaptive" => Ok(ToleranceMode::Adaptive),
            "fixed" => Ok(ToleranceMode::Fixed),
            other => Err(Error::InvalidParameter(format!(
                "unknown tolerance mode {other:?}: expected 'adaptive' or 'fixed'"
            ))),
        }
    }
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
    /// the curvature-predicted noise. Default false: about 3x faster but the type accuracy
    /// drops (figures in `docs/performance.md`) because a wrong curvature type then goes
    /// unchallenged.
    pub early_stop: bool,
    /// Inlier share needed to accept a fit ("extracted"). Default 0.8.
    pub min_inlier_share: f64,
    /// Model selection: a simpler type is kept unless the best fit lowers the clipped residual
    /// sum by an F statistic above this (per extra parameter, over the best fit's residual
    /// variance). Default 16 (type accuracy per value in `docs/primitives.md`). Raising it
    /// prefers simpler types (a sphere for a narrow cone band under noise); lowering it lets
    /// structured noise pick needlessly complex types.
    pub model_f_critical: f64,
    /// Largest ratio of a fit's residual variance to the mesh's vertex noise variance when its
    /// residuals are structured ([`acceptance::judge_misfit`]): above it the fit does not
    /// explain the region within the noise (a free form fitted by a primitive) and the region
    /// is `other`; planes are exempt (a warped plane is a plane out of flatness). Default 2,
    /// chosen by leave-one-part-out (`docs/primitives.md`).
    pub max_misfit_ratio: f64,
    /// On sparse regions (few interior vertices, as sparse CAD exports), let every exact fit
    /// (robust residual under 1e-4 mean edges) pass the model selection and break their ties by
    /// the face normals (`selection.rs`). Default true, also in the segmentation's first fits
    /// (`refine`): without it a sparse hole wall (one row of triangles) fits as a sphere, and
    /// the merge then joins it with its countersink as a torus.
    pub exact_fit_ties: bool,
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
            max_misfit_ratio: MAX_MISFIT_RATIO,
            exact_fit_ties: true,
            inlier_sigmas: 3.0,
            distance_floor: 0.02,
            distance_cap: 0.5,
            fixed_distance_tolerance: 0.2,
            fixed_curvature_tolerance: 0.02,
            fit: FitOptions::default(),
        }
    }
}

impl PrimitiveOptions {
    /// Errors: [`Error::InvalidParameter`] naming the first option out of its range.
    pub fn validate(&self) -> Result<()> {
        let invalid = |m: String| Err(Error::InvalidParameter(m));
        let positive = |x: f64| x > 0.0 && x.is_finite();
        if self.max_fit_points == 0 || self.screen_points == 0 {
            return invalid("max_fit_points and screen_points must be at least 1".into());
        }
        if !(0.0..=1.0).contains(&self.min_inlier_share) {
            return invalid(format!(
                "min_inlier_share must be in [0, 1], got {}",
                self.min_inlier_share
            ));
        }
        let positives = [
            ("model_f_critical", self.model_f_critical),
            ("max_misfit_ratio", self.max_misfit_ratio),
            ("inlier_sigmas", self.inlier_sigmas),
            ("distance_cap", self.distance_cap),
            ("fixed_distance_tolerance", self.fixed_distance_tolerance),
            ("fixed_curvature_tolerance", self.fixed_curvature_tolerance),
        ];
        if let Some((name, value)) = positives.iter().find(|(_, v)| !positive(*v)) {
            return invalid(format!("{name} must be a positive number, got {value}"));
        }
        if !(self.distance_floor >= 0.0 && self.distance_floor <= self.distance_cap) {
            return invalid(format!(
                "distance_floor must be in [0, distance_cap], got {}",
                self.distance_floor
            ));
        }
        // The histogram checks its own spec.
        crate::histogram::kde(&[], &self.histogram).map(|_| ())
    }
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
    /// Residual structure of the chosen fit on the region's own vertices
    /// ([`acceptance::ResidualStructure`]): the part that is noise and the part that is misfit.
    pub residual_structure: acceptance::ResidualStructure,
    /// `(noise_sigma / mesh_noise_sigma)^2`: the fit's residual variance over the mesh's vertex
    /// noise variance ([`acceptance::judge_misfit`]); NaN when not fitted.
    pub misfit_ratio: f64,
    /// The mesh's vertex noise sigma the misfit is compared with
    /// ([`vertex_noise::jet_noise_sigma`], floored), mesh units.
    pub mesh_noise_sigma: f64,
}

impl RegionPrimitive {
    /// A region of type `other` with nothing measured yet.
    fn unmeasured(label: i64, face_count: usize, vertex_count: usize) -> RegionPrimitive {
        RegionPrimitive {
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
            face_count,
            vertex_count,
            erosion: 0,
            candidates: Vec::new(),
            residual_structure: acceptance::ResidualStructure::default(),
            misfit_ratio: f64::NAN,
            mesh_noise_sigma: f64::NAN,
        }
    }
}

/// Primitives of all regions, in ascending label order.
///
/// Errors: [`Error::LengthMismatch`] when labels or curvature arrays do not match the mesh,
/// [`Error::InvalidParameter`] for `rings = 0` or invalid options, [`Error::NoEdgeLength`]
/// for a mesh whose edges all have zero length.
pub fn detect(
    mesh: &Mesh,
    topology: &Topology,
    curvature: &CurvatureView<'_>,
    labels: &[i64],
    options: &PrimitiveOptions,
) -> Result<Vec<RegionPrimitive>> {
    check(mesh, curvature, labels)?;
    let noise = vertex_noise::jet_noise_sigma(mesh, topology, curvature.normals);
    let regions = Inputs { mesh, topology, curvature, labels, options };
    let mut found =
        per_region(&regions, noise, |context, label, faces| context.region(label, faces))?;
    acceptance::judge_misfit(&mut found, noise, topology.mean_edge_length, options);
    Ok(found)
}

/// The fitted shape of every region, `(label, shape)` in ascending label order: the `shape`
/// of [`detect`] bit for bit, without what only the report needs (curvature histograms,
/// tolerances, curvature type, acceptance, noise), except where the model selection's test
/// against the mesh's measured noise (which this path does not measure, to stay fast in the
/// segmentation's loop) passed a simpler type in [`detect`]. For callers that use the fit alone, as the
/// fit-verified segmentation does. Errors as [`detect`].
pub fn detect_shapes(
    mesh: &Mesh,
    topology: &Topology,
    curvature: &CurvatureView<'_>,
    labels: &[i64],
    options: &PrimitiveOptions,
) -> Result<Vec<(i64, Option<Shape>)>> {
    let regions = Inputs { mesh, topology, curvature, labels, options };
    per_region(&regions, f64::NAN, |context, label, faces| {
        (label, context.region_shape(label, faces))
    })
}

/// What [`per_region`] reads.
#[derive(Clone, Copy)]
struct Inputs<'a> {
    mesh: &'a Mesh,
    topology: &'a Topology,
    curvature: &'a CurvatureView<'a>,
    labels: &'a [i64],
    options: &'a PrimitiveOptions,
}

/// Checks the input, builds the shared context and runs `work` on every region in parallel
/// (results in ascending label order whatever the thread count).
/// `vertex_noise`: the mesh's vertex noise sigma for the model selection (NaN: none).
fn per_region<T: Send>(
    inputs: &Inputs<'_>,
    vertex_noise: f64,
    work: impl Fn(&region::Context<'_>, i64, &[u32]) -> T + Sync,
) -> Result<Vec<T>> {
    let Inputs { mesh, topology, curvature, labels, options } = *inputs;
    check(mesh, curvature, labels)?;
    options.validate()?;
    let e = topology.mean_edge_length;
    if !(e > 0.0 && e.is_finite()) {
        return Err(Error::NoEdgeLength);
    }
    let regions = interior::Regions::build(labels);
    let vertex_region = interior::vertex_regions(mesh, topology, labels);
    let depth = interior::border_depth(topology, &vertex_region, curvature.rings + 1);
    let context = region::Context {
        mesh,
        topology,
        curvature,
        options,
        mean_edge: e,
        vertex_noise,
        vertex_region: &vertex_region,
        depth: &depth,
    };
    let found = (0..regions.labels.len())
        .into_par_iter()
        .map(|r| {
            crate::cancel::check()?;
            Ok(work(&context, regions.labels[r], regions.faces(r)))
        })
        .collect::<Result<Vec<_>>>()?;
    crate::cancel::check()?; // a region cut short by Ctrl-C is never returned
    Ok(found)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn options_are_validated_with_the_option_named() {
        assert_eq!(PrimitiveOptions::default().validate(), Ok(()));
        let cases = [
            (PrimitiveOptions { min_inlier_share: 1.5, ..Default::default() }, "min_inlier_share"),
            (PrimitiveOptions { model_f_critical: 0.0, ..Default::default() }, "model_f_critical"),
            (PrimitiveOptions { distance_floor: 0.9, ..Default::default() }, "distance_floor"),
            (PrimitiveOptions { screen_points: 0, ..Default::default() }, "screen_points"),
        ];
        for (options, name) in cases {
            match options.validate() {
                Err(Error::InvalidParameter(message)) => {
                    assert!(message.contains(name), "{message}")
                }
                other => panic!("{name}: {other:?}"),
            }
        }
        assert_eq!("fixed".parse::<ToleranceMode>(), Ok(ToleranceMode::Fixed));
        assert!("loose".parse::<ToleranceMode>().is_err());
    }
}
