//! Robust statistics shared by the fits and the primitive detection: medians and the median
//! absolute deviation (x 1.4826, the standard deviation of Gaussian data).

/// Median of |values| (values are consumed: overwritten by their magnitudes, reordered).
pub fn median_abs(values: &mut [f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    values.iter_mut().for_each(|v| *v = v.abs());
    let mid = values.len() / 2;
    let (_, m, _) = values.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
    *m
}

/// Median and 1.4826 MAD of the finite values (NaN, NaN without any).
pub fn median_and_spread(values: &[f64]) -> (f64, f64) {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mid = v.len() / 2;
    let median = *v.select_nth_unstable_by(mid, |a, b| a.total_cmp(b)).1;
    v.iter_mut().for_each(|x| *x -= median);
    (median, 1.4826 * median_abs(&mut v))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_and_spread_of_a_small_sample() {
        // Median 3; deviations 2, 1, 0, 1, 97 -> MAD 1.
        let (median, spread) = median_and_spread(&[1.0, 2.0, 3.0, 4.0, 100.0, f64::NAN]);
        assert_eq!(median, 3.0);
        assert!((spread - 1.4826).abs() < 1e-12);
        assert!(median_and_spread(&[f64::NAN]).0.is_nan());
        assert_eq!(median_abs(&mut [-5.0, 1.0, -2.0]), 2.0);
    }
}
