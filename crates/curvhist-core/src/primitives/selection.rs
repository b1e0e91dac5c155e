//! Step 4 of the primitive detection (paper Section 4.2; the paper stops at the curvature
//! type, this step checks it against fits): all five primitives are fitted, degenerate fits
//! discarded, and the simplest type whose clipped residual sum is not significantly above the
//! best fit's (F test, `model_f_critical`) is reported. Every type is nested in a more complex
//! one (a plane is a cylinder of infinite radius, a cylinder a cone of zero angle or a torus of
//! infinite major radius), so the F test is the classical nested-model comparison; a sphere
//! and a cylinder (or a cone) are not nested, and between those the information criterion
//! decides (`prefer_non_nested`). Two
//! tie-breaks between types that fit the vertices alike: the face centroids, and the latitude
//! span of a sphere zone against a cone band.

use super::region::{Context, FitSamples};
use super::{CurvatureStats, RegionPrimitive};
use crate::fitting::{
    fit_best, init_cone, init_cylinder, init_plane, init_sphere, init_torus, refine, Fit,
    FitOptions, PrimitiveType, Shape,
};
use crate::vec3::{dot, normalized, sub, Vec3};

/// A type, its fit and the sentence saying why it was chosen.
pub(super) type Choice = (PrimitiveType, Fit, String);

/// Fits whose robust residual is below this many mean edges are exact: their vertices lie on
/// the surface up to the rounding of the coordinates (a float32 STL export of a 200 mm part
/// rounds at about 1e-5 mm), and the F test would compare roundings. Every exact fit passes,
/// and the tie-breaks (face centroids, face normals) choose among them. Exact means every
/// vertex (the RMS), not half of them (the robust residual): a sphere through the vertices
/// of half a sparse torus zone is no exact fit of the zone (gmsh Rook, typed "other" then).
const EXACT_FIT: f64 = 1e-4;

/// A type, its fit and its F statistic against the best fit.
type Candidate = (PrimitiveType, Fit, f64);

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

/// The F test of the model selection: residual sums with the same Huber-like clip for every
/// model, 3 robust sigmas of the best fit (plus a hair so that noise-free fits compare too).
struct ModelTest<'a> {
    sample: &'a [Vec3],
    clip: f64,
    best_kind: PrimitiveType,
    best_rss: f64,
    /// Residual sums under this are rounding (1e-8 mean edges per point).
    rss_floor: f64,
    /// Degrees of freedom of the best fit's residuals.
    dof: f64,
}

impl<'a> ModelTest<'a> {
    fn new(best: &(PrimitiveType, Fit), sample: &'a [Vec3], mean_edge: f64) -> Self {
        let n = sample.len() as f64;
        let mut test = ModelTest {
            sample,
            clip: 3.0 * best.1.robust_scale + 1e-6 * mean_edge,
            best_kind: best.0,
            best_rss: 0.0,
            rss_floor: n * (1e-8 * mean_edge).powi(2),
            dof: (n - best.0.parameter_count() as f64).max(1.0),
        };
        // Residuals under 1e-8 edge lengths are rounding: exact fits of several types tie.
        test.best_rss = test.rss(&best.1.shape).max(test.rss_floor);
        test
    }

    fn rss(&self, shape: &Shape) -> f64 {
        let clip2 = self.clip * self.clip;
        let shape = shape.prepared();
        self.sample.iter().map(|&p| shape.distance(p).powi(2).min(clip2)).sum()
    }

    /// Decrease of the clipped residual sum from `shape` to the best fit, per extra parameter,
    /// over the best fit's residual variance.
    fn f_statistic(&self, kind: PrimitiveType, shape: &Shape) -> f64 {
        let extra =
            (self.best_kind.parameter_count() as f64 - kind.parameter_count() as f64).max(1.0);
        ((self.rss(shape) - self.best_rss).max(0.0) / extra) / (self.best_rss / self.dof)
    }
}

/// The test of a fit against the noise measured on the mesh (`vertex_noise`, not from any
/// fit): a type whose residuals the measured noise explains passes the model selection even
/// when a more complex fit is significantly better, for a fit better than the noise follows
/// the noise or the neighbours, not the surface (a torus bending into the planes beside a
/// chamfer two faces wide; the vertices of a plane of sliver triangles lying on the circle of
/// its hole, where noise along their normals leaves them on the cylinder). Under the noise
/// the clipped residual sum over sigma^2 is a chi-square with n - p degrees of freedom; it is
/// explained when within z standard deviations, sqrt(2 (n - p)), of its mean,
/// z = sqrt(`model_f_critical`) (the F test's critical value for one parameter is z^2: the
/// same significance). The clip at 3 sigmas keeps the sum's mean at 0.995 (n - p) sigma^2
/// and bounds what bleeding rows of a neighbour add.
struct NoiseTest<'a> {
    sample: &'a [Vec3],
    sigma: f64,
    z: f64,
}

impl<'a> NoiseTest<'a> {
    /// `sigma`: the measured noise, `None` when the test does not apply.
    fn new(sample: &'a [Vec3], sigma: Option<f64>, f_critical: f64) -> Self {
        NoiseTest { sample, sigma: sigma.unwrap_or(f64::NAN), z: f_critical.sqrt() }
    }

    fn explains(&self, kind: PrimitiveType, shape: &Shape) -> bool {
        if !(self.sigma > 0.0 && self.sigma.is_finite()) {
            return false;
        }
        let dof = self.sample.len() as f64 - kind.parameter_count() as f64;
        if dof < 1.0 {
            return false;
        }
        let clip2 = (3.0 * self.sigma).powi(2);
        let shape = shape.prepared();
        let rss: f64 = self.sample.iter().map(|&p| shape.distance(p).powi(2).min(clip2)).sum();
        rss / (self.sigma * self.sigma) <= 0.995 * dof + self.z * (2.0 * dof).sqrt()
    }
}

impl Context<'_> {
    /// Screen all five types on the small subsample (`out` holds the region's statistics,
    /// tolerances and curvature type so far).
    pub(super) fn screen(
        &self,
        samples: &FitSamples,
        small_axis: Option<Vec3>,
        out: &RegionPrimitive,
        size: f64,
    ) -> Vec<(PrimitiveType, Fit)> {
        self.fit_all(&FitInputs {
            sample: &samples.screen,
            init_points: &samples.init_points,
            init_normals: &samples.init_normals,
            faces: samples.sparse.then_some((&samples.face_points[..], &samples.face_normals[..])),
            small_axis,
            stats: &out.stats,
            stop: self
                .options
                .early_stop
                .then_some((out.curvature_kind, out.tolerances.curvature_noise_sigma))
                .filter(|(_, noise)| noise.is_finite() && *noise > 0.0),
            size,
        })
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

    /// Refine the chosen type and the best-screened one on the larger sample and decide
    /// between them again, with the power of the larger sample.
    pub(super) fn refine_choice(
        &self,
        chosen: Option<Choice>,
        fits: &[(PrimitiveType, Fit)],
        samples: &FitSamples,
        curvature_kind: PrimitiveType,
        stats: &CurvatureStats,
        size: f64,
    ) -> Option<Choice> {
        let sample = &samples.sample;
        if sample.len() <= samples.screen.len() {
            return chosen;
        }
        let (kind, fit, reason) = chosen?;
        let options = FitOptions { scale_floor: 1e-9 * size, ..self.options.fit };
        let best = fits
            .iter()
            .filter(|(_, f)| !degenerate(&f.shape, size))
            .min_by(|a, b| a.1.robust_scale.total_cmp(&b.1.robust_scale))
            .copied();
        let refined = |(k, f): (PrimitiveType, Fit)| {
            (k, refine(f.shape, sample, size, &options).unwrap_or(f))
        };
        let mut finals = vec![refined((kind, fit))];
        // The best-screened type and the rivals the chosen one is not nested with (the BIC of
        // `prefer_non_nested` gains power with the sample as the F test does).
        let rivals: Vec<(PrimitiveType, Fit)> = fits
            .iter()
            .filter(|(k, f)| {
                *k != kind
                    && !degenerate(&f.shape, size)
                    && (Some(*k) == best.map(|b| b.0) || !(nests(*k, kind) || nests(kind, *k)))
            })
            .copied()
            .collect();
        if rivals.is_empty() {
            return Some((kind, finals[0].1, reason));
        }
        finals.extend(rivals.into_iter().map(refined));
        finals.sort_by_key(|(k, _)| k.parameter_count());
        let normals = self.tie_normals(samples);
        let faces = (&samples.face_points[..], normals);
        self.select(&finals, sample, faces, curvature_kind, stats.small_median, size).map(
            |(k, f, r)| {
                if k == kind {
                    (k, f, reason.clone())
                } else {
                    (k, f, format!("{r} (on {} vertices)", sample.len()))
                }
            },
        )
    }

    /// The type to report among the fits: the simplest whose robust residual sum is not
    /// significantly above the best fit's (F statistic at most `f_critical`), which is the
    /// curvature type whenever that one passes too and no simpler type does. `faces`: the face
    /// centroids, and on sparse regions their normals (exact fits all pass there, and the
    /// normals break their ties).
    pub(super) fn select(
        &self,
        fits: &[(PrimitiveType, Fit)],
        sample: &[Vec3],
        faces: (&[Vec3], Option<&[Vec3]>),
        curvature_kind: PrimitiveType,
        small_curvature: f64,
        size: f64,
    ) -> Option<Choice> {
        let plausible: Vec<&(PrimitiveType, Fit)> =
            fits.iter().filter(|(_, f)| !degenerate(&f.shape, size)).collect();
        let best = plausible
            .iter()
            .min_by(|a, b| a.1.robust_scale.total_cmp(&b.1.robust_scale))
            .copied()?;
        let test = ModelTest::new(best, sample, self.mean_edge);
        let f_critical = self.options.model_f_critical;
        // Sparse regions only (face normals given): there the vertices are exact, few, and
        // all on the region's border.
        let exact = if faces.1.is_some() { EXACT_FIT * self.mean_edge } else { 0.0 };
        // Where the best fit is exact the region has no noise, and what the mesh's noise
        // measure found there is tessellation (sparse or coarse CAD exports).
        let measured = best.1.robust_scale > EXACT_FIT * self.mean_edge;
        let noise = NoiseTest::new(sample, measured.then_some(self.vertex_noise), f_critical);
        let passing: Vec<Candidate> = plausible
            .iter()
            .map(|(k, f)| (*k, *f, test.f_statistic(*k, &f.shape)))
            .filter(|(k, fit, f)| {
                *f <= f_critical || fit.rms <= exact || noise.explains(*k, &fit.shape)
            })
            .collect();
        let (first, non_nested) = prefer_non_nested(*passing.first()?, &passing, &test);
        let (candidate, chord) = self.prefer_by_centroids(first, &passing, faces.0);
        let chord = format!("{non_nested}{chord}");
        let (candidate, chord) = prefer_by_face_normals(candidate, chord, &passing, faces);
        let ((kind, fit, f), band) =
            self.prefer_cone_for_band(candidate, chord, &passing, sample, small_curvature);
        let band = if f > f_critical && fit.rms > exact {
            format!("{band}{} within the measured noise {:.3e}; ", kind.name(), noise.sigma)
        } else {
            band
        };
        if kind == curvature_kind {
            return Some((
                kind,
                fit,
                format!("{band}fit confirms (robust residual {:.3e})", fit.robust_scale),
            ));
        }
        let proposed = self.why_not(fits, curvature_kind, &test, size);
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

    /// The face normals of a sparse region when `exact_fit_ties` is on, else `None`.
    pub(super) fn tie_normals<'s>(&self, samples: &'s FitSamples) -> Option<&'s [Vec3]> {
        (samples.sparse && self.options.exact_fit_ties).then_some(&samples.face_normals[..])
    }

    /// Types that fit the vertices alike can differ between them: two coaxial circles of
    /// vertices (a sparse cylinder) lie exactly on a sphere too, but the triangles' centroids
    /// do not. A more complex passing type whose centroids sit at under half the distance
    /// (and the simpler's at least 1% of an edge away) wins; the string says so.
    fn prefer_by_centroids(
        &self,
        first: Candidate,
        passing: &[Candidate],
        face_points: &[Vec3],
    ) -> (Candidate, String) {
        let centroid_rms = |shape: &Shape| -> f64 {
            let shape = shape.prepared();
            let sum: f64 = face_points.iter().map(|&p| shape.distance(p).powi(2)).sum();
            (sum / face_points.len().max(1) as f64).sqrt()
        };
        if passing.len() > 1 && !face_points.is_empty() {
            let first_rms = centroid_rms(&first.1.shape);
            if first_rms > 0.01 * self.mean_edge {
                if let Some(better) =
                    passing[1..].iter().find(|(_, g, _)| centroid_rms(&g.shape) < 0.5 * first_rms)
                {
                    let why = format!(
                        "{} and {} fit the vertices alike, face centroids {:.3e} vs {:.3e}: {}; ",
                        first.0.name(),
                        better.0.name(),
                        first_rms,
                        centroid_rms(&better.1.shape),
                        better.0.name()
                    );
                    return (*better, why);
                }
            }
        }
        (first, String::new())
    }

    /// A narrow zone of a sphere and a narrow band of a cone fit equally well under noise.
    /// The principal curvature along the band tells them apart when it can be measured (1/R
    /// on a sphere, 0 on a cone); on a band a few edges wide it cannot, and the CAD prior
    /// decides: a zone spanning under 40 degrees of latitude is a chamfer (cone). The string
    /// then says so instead of `why`.
    fn prefer_cone_for_band(
        &self,
        candidate: Candidate,
        why: String,
        passing: &[Candidate],
        sample: &[Vec3],
        small_curvature: f64,
    ) -> (Candidate, String) {
        if let (Shape::Sphere { center, radius }, Some(cone)) =
            (candidate.1.shape, passing.iter().find(|(k, _, _)| *k == PrimitiveType::Cone))
        {
            let sphere_curvature = self.mean_edge / radius;
            let latitude = match cone.1.shape {
                Shape::Cone { axis, .. } => latitude_span(sample, center, axis),
                _ => f64::NAN,
            };
            if small_curvature.abs() < 0.5 * sphere_curvature || latitude < 40.0 {
                let why = format!(
                    "sphere and cone fit alike; smaller curvature {small_curvature:.3} vs \
                     sphere {sphere_curvature:.3}, zone spans {latitude:.0} deg of latitude: \
                     cone; "
                );
                return (*cone, why);
            }
        }
        (candidate, why)
    }

    /// Why the curvature type was not taken.
    fn why_not(
        &self,
        fits: &[(PrimitiveType, Fit)],
        curvature_kind: PrimitiveType,
        test: &ModelTest<'_>,
        size: f64,
    ) -> String {
        let name = curvature_kind.name();
        let Some((k, pf)) = fits.iter().find(|(k, _)| *k == curvature_kind) else {
            return format!("no {name} could be fitted");
        };
        let f_proposed = test.f_statistic(*k, &pf.shape);
        if degenerate(&pf.shape, size) {
            format!("the {name} fit degenerates")
        } else if f_proposed > self.options.model_f_critical {
            format!(
                "the {name} fits worse (robust residual {:.3e}, F {:.1})",
                pf.robust_scale, f_proposed
            )
        } else {
            format!("the {name} fits no better than a simpler type")
        }
    }
}

/// Whether `complex` contains `simple` as a special or limiting case: a plane is every curved
/// type of infinite radius, a sphere a torus of zero major radius, a cylinder a cone of zero
/// angle or a torus of infinite major radius, a cone a torus of infinite minor radius. A
/// sphere and a cylinder (or a cone) contain neither the other.
fn nests(complex: PrimitiveType, simple: PrimitiveType) -> bool {
    use PrimitiveType::*;
    match simple {
        Plane => complex != Plane,
        Sphere => complex == Torus,
        Cylinder => matches!(complex, Cone | Torus),
        Cone => complex == Torus,
        Torus | Other => false,
    }
}

/// The F test orders nested types only; a passing type that does not contain the simplest
/// passing one (a cylinder against a sphere: a short wide band of a cylinder is a sphere zone
/// within the noise) is no more complex in that sense, and the two are compared by the
/// Bayesian information criterion of their clipped residual sums (Schwarz 1978; Gaussian
/// residuals of unknown variance): `n ln(RSS_a / RSS_b) > (p_b - p_a) ln n` takes `b`.
fn prefer_non_nested(
    first: Candidate,
    passing: &[Candidate],
    test: &ModelTest<'_>,
) -> (Candidate, String) {
    let n = test.sample.len() as f64;
    let bic = |c: &Candidate| {
        let rss = test.rss(&c.1.shape).max(test.rss_floor);
        n * rss.ln() + c.0.parameter_count() as f64 * n.ln()
    };
    let first_bic = bic(&first);
    let better = passing
        .iter()
        .filter(|c| c.0 != first.0 && !nests(c.0, first.0) && !nests(first.0, c.0))
        .map(|c| (c, bic(c)))
        .filter(|(_, b)| *b < first_bic)
        .min_by(|a, b| a.1.total_cmp(&b.1));
    match better {
        Some((better, b)) => {
            let why = format!(
                "{} and {} are not nested, BIC {:.1} vs {:.1}: {}; ",
                first.0.name(),
                better.0.name(),
                first_bic,
                b,
                better.0.name()
            );
            (*better, why)
        }
        None => (first, String::new()),
    }
}

/// (Sparse regions only.) Face normals within this RMS angle of a shape's normals are no evidence against it (the
/// tilt of faces a few degrees off is tessellation and rounding).
const NORMAL_EVIDENCE_DEGREES: f64 = 5.0;

/// Types that fit the vertices alike can differ in their normals: the wall of a hole made of
/// one row of long triangles has its vertices on two circles, on a sphere as exactly as on
/// the cylinder, but its face normals are perpendicular to the cylinder's axis and tilted
/// against the sphere's radii. A more complex passing type whose face normals agree with
/// the faces' at under a quarter of the mean squared sine of the simpler (whose RMS angle is
/// at least [`NORMAL_EVIDENCE_DEGREES`]) wins; under noise both carry the noise's tilt and
/// the quarter is not reached. The string says so.
fn prefer_by_face_normals(
    candidate: Candidate,
    why: String,
    passing: &[Candidate],
    (points, normals): (&[Vec3], Option<&[Vec3]>),
) -> (Candidate, String) {
    let Some(normals) = normals else {
        return (candidate, why);
    };
    if passing.len() < 2 || points.is_empty() {
        return (candidate, why);
    }
    let first = normal_misfit(&candidate.1.shape, points, normals);
    if first.is_nan() || first <= NORMAL_EVIDENCE_DEGREES.to_radians().sin().powi(2) {
        return (candidate, why);
    }
    let complexity = candidate.0.parameter_count();
    let better = passing
        .iter()
        .filter(|(k, _, _)| k.parameter_count() > complexity)
        .map(|c| (c, normal_misfit(&c.1.shape, points, normals)))
        .filter(|(_, m)| *m < 0.25 * first)
        .min_by(|a, b| a.1.total_cmp(&b.1));
    match better {
        Some((better, misfit)) => {
            let why = format!(
                "{why}{} and {} fit the vertices alike, face normals off by {:.1} vs {:.1} deg \
                 RMS: {}; ",
                candidate.0.name(),
                better.0.name(),
                first.sqrt().asin().to_degrees(),
                misfit.sqrt().asin().to_degrees(),
                better.0.name()
            );
            (*better, why)
        }
        None => (candidate, why),
    }
}

/// Mean squared sine of the angle between the face normals and the shape's normal (the
/// gradient of its signed distance, central differences) at the face centroids.
fn normal_misfit(shape: &Shape, points: &[Vec3], normals: &[Vec3]) -> f64 {
    let prepared = shape.prepared();
    let sum: f64 = points
        .iter()
        .zip(normals)
        .map(|(&p, &n)| {
            let step = 1e-6 * (1.0 + crate::vec3::norm(p));
            let gradient: Vec3 = std::array::from_fn(|i| {
                let (mut a, mut b) = (p, p);
                a[i] += step;
                b[i] -= step;
                (prepared.distance(a) - prepared.distance(b)) / (2.0 * step)
            });
            match normalized(gradient) {
                Some(g) => 1.0 - dot(g, n).powi(2).min(1.0),
                None => 1.0,
            }
        })
        .sum();
    sum / points.len() as f64
}

/// Span (degrees, 2%-98% quantiles) of the angle between `axis` and the directions from
/// `center` to the points: the latitude band a sphere zone covers.
fn latitude_span(points: &[Vec3], center: Vec3, axis: Vec3) -> f64 {
    let mut angles: Vec<f64> = points
        .iter()
        .filter_map(|&p| normalized(sub(p, center)))
        .map(|d| dot(d, axis).clamp(-1.0, 1.0).acos().to_degrees())
        .collect();
    if angles.len() < 3 {
        return f64::NAN;
    }
    angles.sort_by(|a, b| a.total_cmp(b));
    let at = |q: f64| angles[((angles.len() - 1) as f64 * q).round() as usize];
    at(0.98) - at(0.02)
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

#[cfg(test)]
mod tests {
    use super::*;

    /// `n` points of the plane z = 0 with Gaussian noise of `sigma` along z (an LCG and
    /// Box-Muller, so that the draws are the same on every platform).
    fn noisy_plane(n: usize, sigma: f64, seed: u64) -> Vec<Vec3> {
        let mut state = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let mut uniform = move || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        (0..n)
            .map(|i| {
                let gauss =
                    (-2.0 * uniform().ln()).sqrt() * (std::f64::consts::TAU * uniform()).cos();
                [(i % 20) as f64, (i / 20) as f64, sigma * gauss]
            })
            .collect()
    }

    fn plane_at(offset: f64) -> Shape {
        Shape::Plane { normal: [0.0, 0.0, 1.0], offset }
    }

    #[test]
    fn the_measured_noise_explains_the_true_plane_but_not_one_a_sigma_off() {
        let (sigma, z) = (0.1, 4.0);
        for seed in 1..=8 {
            let sample = noisy_plane(300, sigma, seed);
            let test = NoiseTest::new(&sample, Some(sigma), z * z);
            assert!(test.explains(PrimitiveType::Plane, &plane_at(0.0)), "seed {seed}");
            // Off by one sigma the expected sum doubles: far beyond 4 standard deviations.
            assert!(!test.explains(PrimitiveType::Plane, &plane_at(sigma)), "seed {seed}");
            // Noise measured at half its true size does not explain the true plane either.
            let halved = NoiseTest::new(&sample, Some(0.5 * sigma), z * z);
            assert!(!halved.explains(PrimitiveType::Plane, &plane_at(0.0)), "seed {seed}");
        }
    }

    #[test]
    fn without_a_measured_noise_nothing_is_explained() {
        let sample = noisy_plane(300, 0.1, 1);
        for sigma in [None, Some(0.0), Some(f64::NAN)] {
            let test = NoiseTest::new(&sample, sigma, 16.0);
            assert!(!test.explains(PrimitiveType::Plane, &plane_at(0.0)));
        }
    }
}
