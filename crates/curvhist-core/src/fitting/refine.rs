//! Robust refinement of a shape: Levenberg-Marquardt on the orthogonal distances inside an
//! iteratively reweighted loop with Huber weights (threshold 1.345 robust standard deviations),
//! the Jacobian by forward differences in the shape's local parameterisation.

use nalgebra::{DMatrix, DVector};

use super::{with_distance_type, Shape, SurfaceDistance};
use crate::linalg::solve_normal;
use crate::robust::median_abs;
use crate::vec3::Vec3;

/// Options of [`refine`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitOptions {
    /// Reweighting rounds (Huber weights recomputed from the residuals each round). Default 3.
    pub robust_rounds: usize,
    /// Levenberg-Marquardt iterations per round (stops earlier once the weighted cost falls by
    /// less than 1e-7 relative). Default 20.
    pub max_iterations: usize,
    /// Huber threshold in robust standard deviations (1.4826 MAD). Default 1.345.
    pub huber: f64,
    /// Floor of the robust scale, mesh units (keeps noise-free fits from dividing by zero).
    pub scale_floor: f64,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions { robust_rounds: 3, max_iterations: 20, huber: 1.345, scale_floor: 1e-9 }
    }
}

/// The result of a robust fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fit {
    pub shape: Shape,
    /// Robust residual scale: 1.4826 x median |residual| over the fitted points.
    pub robust_scale: f64,
    /// RMS of the residuals over the fitted points.
    pub rms: f64,
}

fn residuals(shape: &Shape, points: &[Vec3], out: &mut Vec<f64>) {
    out.clear();
    with_distance_type!(shape, D => {
        let shape = prepared::<D>(shape);
        out.extend(points.iter().map(|&p| shape.distance(p)));
    })
}

fn weighted_cost(shape: &Shape, points: &[Vec3], weights: &[f64]) -> f64 {
    with_distance_type!(shape, D => {
        let shape = prepared::<D>(shape);
        points.iter().zip(weights).map(|(&p, &w)| w * shape.distance(p).powi(2)).sum()
    })
}

/// The distance of `shape`, whose type `D` is known to match.
#[inline]
fn prepared<D: SurfaceDistance>(shape: &Shape) -> D {
    D::of(shape).expect("the distance type matches the shape's type")
}

/// Robust refinement of `start` on `points` (region size `size` sets the difference steps).
pub fn refine(start: Shape, points: &[Vec3], size: f64, options: &FitOptions) -> Option<Fit> {
    let n = points.len();
    let p = start.local_dimension();
    if n <= p || !start.is_valid() {
        return None;
    }
    let mut shape = start;
    let mut r = Vec::with_capacity(n);
    let mut weights = vec![1.0; n];
    for _round in 0..options.robust_rounds.max(1) {
        residuals(&shape, points, &mut r);
        let sigma = (1.4826 * median_abs(&mut r.clone())).max(options.scale_floor);
        let threshold = options.huber * sigma;
        for (w, &ri) in weights.iter_mut().zip(&r) {
            let a = ri.abs();
            *w = if a <= threshold { 1.0 } else { threshold / a };
        }
        shape = levenberg_marquardt(shape, points, &weights, size, options.max_iterations);
    }
    residuals(&shape, points, &mut r);
    let rms = (r.iter().map(|x| x * x).sum::<f64>() / n as f64).sqrt();
    let robust_scale = 1.4826 * median_abs(&mut r);
    (shape.is_valid() && rms.is_finite()).then_some(Fit { shape, robust_scale, rms })
}

fn levenberg_marquardt(
    start: Shape,
    points: &[Vec3],
    weights: &[f64],
    size: f64,
    max_iterations: usize,
) -> Shape {
    let mut state =
        Damped { shape: start, cost: weighted_cost(&start, points, weights), lambda: 1e-3 };
    // The normal equations only change with the shape: after a step that found no lower cost
    // they are reused, not recomputed.
    let mut equations = None;
    for _ in 0..max_iterations {
        let (jtj, jtr) =
            equations.get_or_insert_with(|| normal_equations(&state.shape, points, weights, size));
        let before = state.shape;
        let improved = state.step(jtj, jtr, points, weights);
        if state.shape != before {
            equations = None;
        }
        // Converged (no meaningful decrease) or damped to a standstill.
        if state.cost <= 0.0 || (!improved && state.lambda > 1e6) {
            break;
        }
        if !improved && state.lambda <= 1e6 && cost_converged(state.lambda) {
            break;
        }
    }
    state.shape
}

/// Most local parameters of a shape (the torus's 7).
const MAX_PARAMETERS: usize = 7;

/// The weighted Gauss-Newton normal equations J^T W J and J^T W r at `shape`, the Jacobian by
/// forward differences in the shape's local parameters. The sums are accumulated in stack
/// arrays (the per-point loop is the fits' hot spot) in the same order as a dense matrix would.
fn normal_equations(
    shape: &Shape,
    points: &[Vec3],
    weights: &[f64],
    size: f64,
) -> (DMatrix<f64>, DVector<f64>) {
    let p = shape.local_dimension();
    let steps = shape.steps(size);
    let (jtj, jtr) =
        with_distance_type!(shape, D => accumulate::<D>(shape, &steps, points, weights));
    let jtj = DMatrix::from_fn(p, p, |i, j| if i <= j { jtj[i][j] } else { jtj[j][i] });
    (jtj, DVector::from_fn(p, |i, _| jtr[i]))
}

/// Upper triangle of J^T W J and J^T W r, the Jacobian's columns by forward differences of
/// `steps` in the local parameters.
fn accumulate<D: SurfaceDistance>(
    shape: &Shape,
    steps: &[f64],
    points: &[Vec3],
    weights: &[f64],
) -> ([[f64; MAX_PARAMETERS]; MAX_PARAMETERS], [f64; MAX_PARAMETERS]) {
    // The parameter count as a constant: the loops below unroll.
    let p = D::PARAMETERS;
    let mut step = [1.0; MAX_PARAMETERS];
    step[..p].copy_from_slice(steps);
    let zero = [0.0; MAX_PARAMETERS];
    let base: D = prepared(&shape.perturbed(&zero[..p]));
    let mut moved = [base; MAX_PARAMETERS];
    for (j, m) in moved.iter_mut().enumerate().take(p) {
        let mut d = zero;
        d[j] = step[j];
        *m = prepared(&shape.perturbed(&d[..p]));
    }
    let mut jtj = [[0.0; MAX_PARAMETERS]; MAX_PARAMETERS];
    let mut jtr = [0.0; MAX_PARAMETERS];
    let mut row = [0.0; MAX_PARAMETERS];
    for (&point, &w) in points.iter().zip(weights) {
        let r0 = base.distance(point);
        for j in 0..p {
            row[j] = (moved[j].distance(point) - r0) / step[j];
        }
        for i in 0..p {
            jtr[i] += w * row[i] * r0;
            for j in i..p {
                jtj[i][j] += w * row[i] * row[j];
            }
        }
    }
    (jtj, jtr)
}

/// The Levenberg-Marquardt iterate: shape, its weighted cost and the damping.
struct Damped {
    shape: Shape,
    cost: f64,
    lambda: f64,
}

impl Damped {
    /// One damped step: tries increasing damping until the cost falls; true when it fell by
    /// more than 1e-7 relative.
    fn step(&mut self, jtj: &DMatrix<f64>, jtr: &DVector<f64>, points: &[Vec3], w: &[f64]) -> bool {
        let p = jtj.nrows();
        // A few damping increases per iteration: at the optimum no step helps, and trying
        // ever larger damping would only repeat the residual evaluation.
        for _trial in 0..6 {
            let mut a = jtj.clone();
            for i in 0..p {
                a[(i, i)] += self.lambda * jtj[(i, i)].max(1e-12);
            }
            let Some(delta) = solve_normal(&a, &(-jtr)) else {
                self.lambda *= 10.0;
                continue;
            };
            let candidate = self.shape.perturbed(&delta);
            let candidate_cost = weighted_cost(&candidate, points, w);
            if candidate.is_valid() && candidate_cost < self.cost {
                let relative = (self.cost - candidate_cost) / self.cost.max(f64::MIN_POSITIVE);
                self.shape = candidate;
                self.cost = candidate_cost;
                self.lambda = (self.lambda / 3.0).max(1e-12);
                return relative > 1e-7;
            }
            self.lambda *= 4.0;
        }
        false
    }
}

/// With moderate damping a step that does not lower the cost means the optimum is reached.
fn cost_converged(lambda: f64) -> bool {
    lambda < 1e-2
}

/// Best of several starts of one type, by the robust scale of the refined fit.
pub fn fit_best(starts: &[Shape], points: &[Vec3], size: f64, options: &FitOptions) -> Option<Fit> {
    starts
        .iter()
        .filter_map(|&s| refine(s, points, size, options))
        .min_by(|a, b| a.robust_scale.total_cmp(&b.robust_scale))
}
