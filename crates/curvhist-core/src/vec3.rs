//! Small 3D vector helpers used across the core: points and vectors are `[f64; 3]`.

/// A point or vector in 3D.
pub type Vec3 = [f64; 3];

#[inline]
pub fn sub(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline]
pub fn add(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[inline]
pub fn scale(a: Vec3, s: f64) -> Vec3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

#[inline]
pub fn dot(a: Vec3, b: Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline]
pub fn cross(a: Vec3, b: Vec3) -> Vec3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

#[inline]
pub fn norm(a: Vec3) -> f64 {
    dot(a, a).sqrt()
}

/// Length of the diagonal of the axis-aligned bounding box of `points` (0 when empty).
pub fn bounding_box_diagonal(points: &[Vec3]) -> f64 {
    if points.is_empty() {
        return 0.0;
    }
    let mut low = [f64::INFINITY; 3];
    let mut high = [f64::NEG_INFINITY; 3];
    for point in points {
        for axis in 0..3 {
            low[axis] = low[axis].min(point[axis]);
            high[axis] = high[axis].max(point[axis]);
        }
    }
    norm(sub(high, low))
}

/// Unit vector, or `None` for a (near) zero vector.
#[inline]
pub fn normalized(a: Vec3) -> Option<Vec3> {
    let n = norm(a);
    if n > 0.0 && n.is_finite() {
        Some(scale(a, 1.0 / n))
    } else {
        None
    }
}

/// True when every coordinate is finite.
#[inline]
pub fn is_finite(a: Vec3) -> bool {
    a.iter().all(|c| c.is_finite())
}

/// Orthonormal (e1, e2) perpendicular to the unit vector `n`.
pub fn tangent_basis(n: Vec3) -> (Vec3, Vec3) {
    let smallest = if n[0].abs() <= n[1].abs() && n[0].abs() <= n[2].abs() {
        0
    } else if n[1].abs() <= n[2].abs() {
        1
    } else {
        2
    };
    let mut axis = [0.0; 3];
    axis[smallest] = 1.0;
    let e1 = normalized(cross(axis, n)).unwrap_or([1.0, 0.0, 0.0]);
    (e1, cross(n, e1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tangent_basis_is_orthonormal_and_right_handed() {
        for n in [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.6, 0.0, 0.8], [0.48, 0.6, 0.64]] {
            let (e1, e2) = tangent_basis(n);
            assert!((norm(e1) - 1.0).abs() < 1e-12 && (norm(e2) - 1.0).abs() < 1e-12);
            assert!(dot(e1, n).abs() < 1e-12 && dot(e2, n).abs() < 1e-12);
            assert!(dot(e1, e2).abs() < 1e-12);
            // e1 x e2 = n
            assert!(norm(sub(cross(e1, e2), n)) < 1e-12);
        }
    }

    #[test]
    fn normalized_rejects_zero_and_non_finite() {
        assert_eq!(normalized([0.0; 3]), None);
        assert_eq!(normalized([f64::INFINITY, 0.0, 0.0]), None);
        let unit = normalized([0.0, 3.0, 4.0]).unwrap();
        assert!(norm(sub(unit, [0.0, 0.6, 0.8])) < 1e-15);
    }
}
