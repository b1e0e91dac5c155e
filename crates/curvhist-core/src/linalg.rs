//! Small dense linear algebra on top of nalgebra: 3x3 symmetric eigen-decompositions, scatter
//! matrices, principal axes of point sets, and the least-squares solve of normal equations.

use nalgebra::{DMatrix, DVector, Matrix3, SymmetricEigen};

use crate::vec3::{add, scale, sub, Vec3};

/// Mean of the points (the origin for none).
pub fn centroid(points: &[Vec3]) -> Vec3 {
    let mut c = [0.0; 3];
    for p in points {
        c = add(c, *p);
    }
    scale(c, 1.0 / points.len().max(1) as f64)
}

/// Eigen-decomposition of a symmetric 3x3 matrix: eigenvalues ascending with their vectors.
pub fn symmetric_eigen(m: [[f64; 3]; 3]) -> ([f64; 3], [Vec3; 3]) {
    let matrix = Matrix3::from_fn(|i, j| m[i][j]);
    let eigen = SymmetricEigen::new(matrix);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eigen.eigenvalues[a].total_cmp(&eigen.eigenvalues[b]));
    let values = order.map(|i| eigen.eigenvalues[i]);
    let vectors = order.map(|i| {
        let c = eigen.eigenvectors.column(i);
        [c[0], c[1], c[2]]
    });
    (values, vectors)
}

/// Scatter matrix sum v v^T (optionally centred on the mean).
pub fn scatter(vectors: impl Iterator<Item = Vec3>, centered: bool) -> [[f64; 3]; 3] {
    let mut m = [[0.0; 3]; 3];
    let mut sum = [0.0; 3];
    let mut count = 0.0;
    for v in vectors {
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] += v[i] * v[j];
            }
        }
        sum = add(sum, v);
        count += 1.0;
    }
    if centered && count > 0.0 {
        let mean = scale(sum, 1.0 / count);
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] -= count * mean[i] * mean[j];
            }
        }
    }
    m
}

/// Covariance eigen-decomposition of points: (centroid, ascending eigenvalues per point,
/// their eigenvectors).
pub fn principal_axes(points: &[Vec3]) -> (Vec3, [f64; 3], [Vec3; 3]) {
    let c = centroid(points);
    let m = scatter(points.iter().map(|&p| sub(p, c)), false);
    let (mut values, vectors) = symmetric_eigen(m);
    let n = points.len().max(1) as f64;
    values.iter_mut().for_each(|v| *v /= n);
    (c, values, vectors)
}

/// Least-squares solution of a small dense system given by its normal equations `a x = b`
/// (Cholesky, LU when `a` is not positive definite); `None` when singular or not finite.
pub fn solve_normal(a: &DMatrix<f64>, b: &DVector<f64>) -> Option<Vec<f64>> {
    let solution = a.clone().cholesky().map(|c| c.solve(b)).or_else(|| a.clone().lu().solve(b))?;
    solution.iter().all(|x| x.is_finite()).then(|| solution.iter().copied().collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn principal_axes_of_a_flat_rectangle() {
        // Corners of a 4 x 2 rectangle in the plane z = 1: variances 0, 1, 4; normal along z.
        let points = [[-2.0, -1.0, 1.0], [2.0, -1.0, 1.0], [2.0, 1.0, 1.0], [-2.0, 1.0, 1.0]];
        let (c, values, vectors) = principal_axes(&points);
        assert_eq!(c, [0.0, 0.0, 1.0]);
        assert!(values[0].abs() < 1e-12);
        assert!((values[1] - 1.0).abs() < 1e-12 && (values[2] - 4.0).abs() < 1e-12);
        assert!((vectors[0][2].abs() - 1.0).abs() < 1e-12);
        assert!((vectors[2][0].abs() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn centred_scatter_removes_the_mean() {
        let vectors = [[1.0, 2.0, 3.0], [1.0, 2.0, 3.0]];
        let m = scatter(vectors.iter().copied(), true);
        assert!(m.iter().flatten().all(|x| x.abs() < 1e-12));
        let raw = scatter(vectors.iter().copied(), false);
        assert_eq!(raw[0][1], 4.0);
    }

    #[test]
    fn solve_normal_solves_and_rejects_singular() {
        let a = DMatrix::from_row_slice(2, 2, &[4.0, 1.0, 1.0, 3.0]);
        let b = DVector::from_vec(vec![1.0, 2.0]);
        let x = solve_normal(&a, &b).unwrap();
        assert!((4.0 * x[0] + x[1] - 1.0).abs() < 1e-12 && (x[0] + 3.0 * x[1] - 2.0).abs() < 1e-12);
        let singular = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 1.0, 1.0]);
        assert_eq!(solve_normal(&singular, &b), None);
    }
}
