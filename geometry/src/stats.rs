//! Order statistics both sides report with (stream latencies, loop timings, exam forces,
//! benchmark figures), so a p99 means the same everywhere: the nearest rank, index
//! `round((n − 1) · q)` into the sorted values.

/// The index of the `q` quantile (`q` clamped to 0..=1) in `len` sorted values, nearest
/// rank; `None` for no values or a NaN `q`.
pub fn nearest_rank(len: usize, q: f64) -> Option<usize> {
    if len == 0 || q.is_nan() {
        return None;
    }
    let index = ((len - 1) as f64 * q.clamp(0.0, 1.0)).round() as usize;
    Some(index.min(len - 1))
}

/// The `q` quantile (0..=1) of `values`, nearest rank ([`nearest_rank`]) over a sorted
/// copy; NaNs sort above every number. `None` for no values.
pub fn quantile(values: &[f64], q: f64) -> Option<f64> {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    quantile_of_sorted(&sorted, q)
}

/// [`quantile`] of values already sorted ascending (no copy).
pub fn quantile_of_sorted<T: Copy>(sorted: &[T], q: f64) -> Option<T> {
    sorted.get(nearest_rank(sorted.len(), q)?).copied()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_of_small_samples() {
        let values = [5.0, 1.0, 4.0, 2.0, 3.0];
        assert_eq!(quantile(&values, 0.0), Some(1.0));
        assert_eq!(quantile(&values, 0.5), Some(3.0));
        assert_eq!(quantile(&values, 1.0), Some(5.0));
        // (n − 1) · q = 3.96 rounds to the last value.
        assert_eq!(quantile(&values, 0.99), Some(5.0));
        // Four values: the median is the upper middle one (1.5 rounds to 2).
        assert_eq!(quantile(&[1.0, 2.0, 3.0, 4.0], 0.5), Some(3.0));
        assert_eq!(quantile(&[], 0.5), None);
        assert_eq!(quantile(&[7.0], f64::NAN), None);
        assert_eq!(quantile(&[1.0, 2.0], 7.0), Some(2.0), "q is clamped");
        assert_eq!(quantile_of_sorted(&[10u64, 20, 30], 0.5), Some(20));
    }

    #[test]
    fn nan_sorts_last() {
        let values = [f64::NAN, 1.0, 2.0];
        assert_eq!(quantile(&values, 0.0), Some(1.0));
        assert!(quantile(&values, 1.0).is_some_and(f64::is_nan));
    }
}
