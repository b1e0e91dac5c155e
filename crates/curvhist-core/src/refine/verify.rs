//! The noise test of fit-verified regions: the mesh's noise sigma, measured from the fitted
//! regions, and a chi-square test of a region's residuals against it.
//!
//! * **Residual decomposition.** A region's vertex residuals r_i (signed distances to its
//!   fitted primitive) hold noise, which is independent from vertex to vertex, and misfit (a
//!   region mixing two primitives, or a free form), which is smooth along the surface. The
//!   lag-one correlation of the residuals over the region's edges,
//!   `rho = mean_edges(r_i r_j) / mean(r^2)`, separates them: the noise part of the mean
//!   square is `(1 - rho) x mean(r^2)`. This is what makes the noise measurable on a mesh whose
//!   regions are all wrong (a free-form scan): the misfit does not inflate it.
//! * **Noise sigma.** The count-weighted median over fitted regions of
//!   `rms_i x sqrt(1 - max(rho_i, 0))` (robust to a few bad regions), floored by
//!   [`tessellation_floor`].
//! * **Fit test.** Under "the region is one primitive with noise sigma", `sum r_i^2 / sigma^2`
//!   is chi-square with `n - p` degrees of freedom (n vertices, p parameters of the primitive).
//!   Residuals are clipped at 4 sigma (outliers, vertices of the neighbour's crease). The
//!   region passes when the statistic is below the `1 - alpha` quantile (Wilson-Hilferty),
//!   alpha = [`crate::refine::RefineOptions::test_level`] (default 0.001), widened by the uncertainty of sigma itself: `(1 + delta)^2`, delta being the
//!   robust spread (1.4826 MAD) of log(sigma_i) over the regions, at least 0.05.

use crate::fitting::{PrimitiveType, Shape};
use crate::topology::Topology;
use crate::vec3::{cross, dot, norm, sub};

/// Residuals beyond this many sigmas count as this many (outliers, crease vertices).
pub const CLIP_SIGMAS: f64 = 4.0;
/// Face normals within the noise lie within this many standard deviations of one tilt
/// component of the primitive's normal (the split's tolerance, `refine/split/mod.rs`).
pub const TILT_SIGMAS: f64 = 3.5;
/// Share of a part's area whose face normals may newly lie beyond the tilt tolerance when
/// it joins a merge (the split's explained share is 1 minus this).
pub const TILTED_SHARE: f64 = 0.1;
/// Smallest relative uncertainty of sigma allowed for in the test.
pub const MIN_SIGMA_SPREAD: f64 = 0.05;

/// Residuals of one region's vertices to its fitted primitive.
#[derive(Debug, Clone, Default)]
pub struct RegionResiduals {
    pub residuals: Vec<f64>,
    /// Sum over the region's inner edges (both ends in the region) of r_i r_j, and their count.
    pub lag_product: f64,
    pub edges: usize,
}

impl RegionResiduals {
    /// Residuals of `vertices` (sorted ascending) under `shape`, with their edge correlation.
    pub fn compute(
        shape: &Shape,
        vertices: &[u32],
        points: &[crate::Vec3],
        topology: &Topology,
    ) -> Self {
        let prepared = shape.prepared();
        let residuals: Vec<f64> =
            vertices.iter().map(|&v| prepared.distance(points[v as usize])).collect();
        let mut lag_product = 0.0;
        let mut edges = 0;
        for (i, &v) in vertices.iter().enumerate() {
            for &u in topology.vertex_neighbors.row(v as usize) {
                if u > v {
                    if let Ok(j) = vertices.binary_search(&u) {
                        lag_product += residuals[i] * residuals[j];
                        edges += 1;
                    }
                }
            }
        }
        RegionResiduals { residuals, lag_product, edges }
    }

    pub fn mean_square(&self) -> f64 {
        let n = self.residuals.len().max(1) as f64;
        self.residuals.iter().map(|r| r * r).sum::<f64>() / n
    }

    /// Lag-one correlation of the residuals along the region's edges (0 for white noise, near
    /// 1 for a smooth misfit); 0 when undefined.
    pub fn correlation(&self) -> f64 {
        let ms = self.mean_square();
        if self.edges == 0 || ms.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return 0.0;
        }
        (self.lag_product / self.edges as f64 / ms).clamp(-1.0, 1.0)
    }

    /// The noise part of the residuals: the smaller of `rms x sqrt(1 - max(rho, 0))` (a smooth
    /// misfit removed) and the robust scale 1.4826 x median |r| (a misfit confined to a few
    /// vertices removed, as a plane region holding the walls of shallow holes). Both are the
    /// noise sigma when the region is one primitive.
    pub fn white_sigma(&self) -> f64 {
        let decorrelated = (self.mean_square() * (1.0 - self.correlation().max(0.0))).sqrt();
        let robust = 1.4826 * crate::robust::median_abs(&mut self.residuals.clone());
        decorrelated.min(robust)
    }

    /// Sum of squared residuals clipped at `CLIP_SIGMAS x sigma`.
    pub fn clipped_sum(&self, sigma: f64) -> f64 {
        let cut = CLIP_SIGMAS * sigma;
        self.residuals.iter().map(|r| r.abs().min(cut).powi(2)).sum()
    }
}

/// The mesh's noise model: sigma (mesh units) and the relative uncertainty of sigma.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseModel {
    /// Vertex noise sigma used by the tests: `max(measured, floor)`.
    pub sigma: f64,
    /// The measured pooled sigma before the floor (NaN when no region could be measured).
    pub measured: f64,
    /// The tessellation floor ([`tessellation_floor`]).
    pub floor: f64,
    /// Robust spread of log(sigma_i) over the regions (at least [`MIN_SIGMA_SPREAD`]).
    pub spread: f64,
    /// Standard normal quantile of the tests' one-sided level alpha ([`normal_quantile`]).
    pub z: f64,
}

/// Floor of the noise sigma from the tessellation: the chord error `e x theta / 8` of an edge
/// of the mean length e whose faces turn by theta, theta being the median angle between
/// adjacent face normals over the curved edges (angle between 1e-6 rad and 20 degrees: planes
/// give exact zeros, creases are no chord), and at least `1e-3 e` (a mesh of planes only).
/// On a clean CAD mesh the vertices lie on the surfaces and the residuals are ~0; the floor
/// keeps the data term from dividing by ~0.
pub fn tessellation_floor(face_normals: &[crate::Vec3], topology: &Topology) -> f64 {
    use rayon::prelude::*;
    let e = topology.mean_edge_length;
    let limit = 20f64.to_radians();
    let mut angles: Vec<f64> = (0..face_normals.len())
        .into_par_iter()
        .flat_map_iter(|f| {
            topology.face_neighbors.row(f).iter().filter_map(move |&g| {
                if (g as usize) <= f {
                    return None;
                }
                let c = crate::vec3::dot(face_normals[f], face_normals[g as usize]);
                let a = c.clamp(-1.0, 1.0).acos();
                (a > 1e-6 && a < limit).then_some(a)
            })
        })
        .collect();
    // The middle order statistic (as `median`, without sorting all; no NaN passed the filter).
    let theta = if angles.is_empty() {
        0.0
    } else {
        let middle = angles.len() / 2;
        *angles.select_nth_unstable_by(middle, |a, b| a.total_cmp(b)).1
    };
    (e * theta / 8.0).max(1e-3 * e)
}

/// Median (values reordered); `None` when empty or NaN-only.
pub fn median(values: &mut [f64]) -> Option<f64> {
    let mut n = values.len();
    if n == 0 {
        return None;
    }
    values.sort_unstable_by(|a, b| a.total_cmp(b));
    while n > 0 && values[n - 1].is_nan() {
        n -= 1;
    }
    (n > 0).then(|| values[n / 2])
}

/// Weighted median of (value, weight) pairs; `None` when empty.
pub fn weighted_median(pairs: &mut [(f64, f64)]) -> Option<f64> {
    pairs.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
    let total: f64 = pairs.iter().map(|p| p.1).sum();
    let mut acc = 0.0;
    for &(v, w) in pairs.iter() {
        acc += w;
        if acc >= 0.5 * total {
            return Some(v);
        }
    }
    None
}

/// Pooled noise of the regions, floored; `z` is the tests' normal quantile.
///
/// Each fitted region with more vertices than parameters + 10 measures the noise
/// ([`RegionResiduals::white_sigma`]); a region mixing primitives measures more, never less
/// (its misfit adds to the noise). The pooled sigma is the count-weighted median of the
/// measurements, the efficient choice while most vertices lie in one-primitive regions. It
/// breaks down when a few mixed proposal regions hold most vertices (`pulley` at 0.05 edge:
/// two mixed regions of 12600 vertices out of 24500 give 0.201, true 0.049, and a cylinder
/// and a torus then pass as one region). The breakdown shows as the count-weighted median
/// lying among the upward outliers of the regions' log sigmas: more than `z` robust spreads
/// (1.4826 MAD, at least [`MIN_SIGMA_SPREAD`]) above their median, each region one vote.
/// Then the outliers are dropped and the count-weighted median of the rest is taken.
pub fn noise_model(
    regions: &[(PrimitiveType, &RegionResiduals)],
    floor: f64,
    z: f64,
) -> NoiseModel {
    let mut measurements: Vec<(f64, f64)> = regions
        .iter()
        .filter(|(kind, r)| {
            *kind != PrimitiveType::Other && r.residuals.len() >= kind.parameter_count() + 10
        })
        .map(|(_, r)| (r.white_sigma(), r.residuals.len() as f64))
        .collect();
    let (centre, spread) = log_centre_and_spread(&measurements, floor);
    let is_outlier = |sigma: f64| sigma.max(floor).ln() - centre > z * spread;
    if weighted_median(&mut measurements).is_some_and(is_outlier) {
        measurements.retain(|&(sigma, _)| !is_outlier(sigma));
    }
    let measured = weighted_median(&mut measurements).unwrap_or(f64::NAN);
    let sigma = if measured.is_finite() { measured.max(floor) } else { floor };
    let (_, spread) = log_centre_and_spread(&measurements, floor);
    NoiseModel { sigma, measured, floor, spread, z }
}

/// Median of the floored log sigmas (each region one vote) and their robust spread
/// 1.4826 MAD, at least [`MIN_SIGMA_SPREAD`]; (NaN, the minimum) when empty.
fn log_centre_and_spread(measurements: &[(f64, f64)], floor: f64) -> (f64, f64) {
    let mut logs: Vec<f64> = measurements.iter().map(|m| m.0.max(floor).ln()).collect();
    let Some(centre) = median(&mut logs) else {
        return (f64::NAN, MIN_SIGMA_SPREAD);
    };
    let mut deviations: Vec<f64> = logs.iter().map(|l| (l - centre).abs()).collect();
    let spread = 1.4826 * median(&mut deviations).unwrap_or(0.0);
    (centre, spread.max(MIN_SIGMA_SPREAD))
}

/// Upper standard normal quantile z with P(Z > z) = `alpha` (0 < alpha <= 0.5), by the rational
/// approximation 26.2.23 of Abramowitz and Stegun (absolute error under 4.5e-4).
pub fn normal_quantile(alpha: f64) -> f64 {
    let t = (-2.0 * alpha.clamp(1e-300, 0.5).ln()).sqrt();
    let numerator = 2.515517 + t * (0.802853 + t * 0.010328);
    let denominator = 1.0 + t * (1.432788 + t * (0.189269 + t * 0.001308));
    t - numerator / denominator
}

/// Chi-square quantile at level `1 - alpha` (standard normal quantile `z`), Wilson-Hilferty.
pub fn chi_square_quantile(dof: f64, z: f64) -> f64 {
    let a = 2.0 / (9.0 * dof);
    dof * (1.0 - a + z * a.sqrt()).powi(3)
}

/// The fit test's statistic over its critical value (pass when <= 1): clipped sum of squares
/// over sigma^2, against the chi-square quantile of n - p degrees of freedom widened by the
/// uncertainty of sigma. Infinite when there are no more vertices than parameters.
pub fn fit_ratio(r: &RegionResiduals, kind: PrimitiveType, noise: &NoiseModel) -> f64 {
    let dof = r.residuals.len() as f64 - kind.parameter_count() as f64;
    if dof < 1.0 {
        // Too few vertices to test: any primitive through them fits.
        return if r.residuals.is_empty() { f64::INFINITY } else { 0.0 };
    }
    let statistic = r.clipped_sum(noise.sigma) / (noise.sigma * noise.sigma);
    let critical = chi_square_quantile(dof, noise.z) * (1.0 + noise.spread).powi(2);
    statistic / critical
}

/// The fit test of a region's vertices under a primitive fitted to a larger set (a merge's
/// union): as [`fit_ratio`] with all n residuals as degrees of freedom, so that a small
/// region cannot hide inside a large union (its few clipped residuals would vanish in the
/// union's sum).
pub fn part_ratio(r: &RegionResiduals, noise: &NoiseModel) -> f64 {
    let dof = r.residuals.len() as f64;
    if dof < 1.0 {
        return f64::INFINITY;
    }
    let statistic = r.clipped_sum(noise.sigma) / (noise.sigma * noise.sigma);
    statistic / (chi_square_quantile(dof, noise.z) * (1.0 + noise.spread).powi(2))
}

/// The share of the area of `faces` whose face normals lie beyond the tilt tolerance of the
/// primitive's normal at the face centroid, over [`TILTED_SHARE`]. The tolerance is
/// [`TILT_SIGMAS`] standard deviations of one tilt component of a face normal whose corners
/// move by sigma along the normal (`sqrt(2) sigma / e` on a triangle of side e), between 8
/// and 80 degrees. The vertex tests weigh vertices alike; a plane of long sliver triangles
/// has all its vertices on its rim, which a neighbouring cylinder passes through, so only its
/// faces' area and normals tell it from the cylinder.
pub fn tilted_area_ratio(
    ctx: &crate::refine::Context<'_>,
    shape: &Shape,
    faces: &[u32],
    noise: &NoiseModel,
) -> f64 {
    let e = ctx.topology.mean_edge_length;
    let tolerance =
        (TILT_SIGMAS * 2f64.sqrt() * noise.sigma / e).clamp(8f64.to_radians(), 80f64.to_radians());
    let cos_tolerance = tolerance.cos();
    let prepared = shape.prepared();
    let (vertices, mesh_faces) = (ctx.mesh.vertices(), ctx.mesh.faces());
    let (mut total, mut tilted) = (0.0, 0.0);
    for &f in faces {
        let [p, q, r] = mesh_faces[f as usize].map(|v| vertices[v as usize]);
        let area = 0.5 * norm(cross(sub(q, p), sub(r, p)));
        let n = ctx.face_normals[f as usize];
        if !(area.is_finite() && n.iter().all(|x| x.is_finite())) {
            continue;
        }
        let centroid = [0, 1, 2].map(|k| (p[k] + q[k] + r[k]) / 3.0);
        total += area;
        let step = 1e-3 * e;
        if super::boundary::shape_normal(&prepared, centroid, step)
            .is_some_and(|m| dot(m, n).abs() < cos_tolerance)
        {
            tilted += area;
        }
    }
    if total > 0.0 {
        tilted / total / TILTED_SHARE
    } else {
        0.0
    }
}

/// The robust form of the fit test (pass when <= 1): the residuals' robust scale
/// (1.4826 x median |r|) over sigma, against its sampling bound `(1 + z x 1.17 / sqrt(n))`
/// (1.17 / sqrt(n): the relative standard error of the MAD scale of Gaussian data) widened by
/// the uncertainty of sigma. A region that fails the full test but passes this one is a
/// primitive with a few rows of a neighbour's faces (bleed): the boundary step may fix it.
pub fn robust_ratio(r: &RegionResiduals, noise: &NoiseModel) -> f64 {
    let n = r.residuals.len();
    if n == 0 {
        return f64::INFINITY;
    }
    let scale = 1.4826 * crate::robust::median_abs(&mut r.residuals.clone());
    let bound = (1.0 + noise.z * 1.17 / (n as f64).sqrt()) * (1.0 + noise.spread);
    scale / (noise.sigma * bound)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_hilferty_matches_tabulated_quantiles() {
        // chi-square 0.999 quantiles: 10 dof 29.59, 100 dof 149.45.
        assert!((chi_square_quantile(10.0, 3.09) - 29.59).abs() < 0.5);
        assert!((chi_square_quantile(100.0, 3.09) - 149.45).abs() < 1.0);
    }

    #[test]
    fn normal_quantile_matches_tabulated_values() {
        for (alpha, z) in [(0.5, 0.0), (0.05, 1.6449), (0.01, 2.3263), (0.001, 3.0902)] {
            assert!(
                (normal_quantile(alpha) - z).abs() < 5e-4,
                "{alpha}: {}",
                normal_quantile(alpha)
            );
        }
    }

    #[test]
    fn weighted_median_follows_the_weights() {
        let mut pairs = vec![(1.0, 1.0), (5.0, 10.0), (9.0, 1.0)];
        assert_eq!(weighted_median(&mut pairs), Some(5.0));
    }
}
