//! Statistics for test and benchmark reports: the product's one quantile, and the pairs of
//! figures the benchmarks print.

pub use teleecho_geometry::stats::{nearest_rank, quantile, quantile_of_sorted};

/// Median and 99th percentile of `samples` ([`quantile`]'s nearest rank); NaN for none.
pub fn median_p99(samples: &[f64]) -> (f64, f64) {
    (
        quantile(samples, 0.5).unwrap_or(f64::NAN),
        quantile(samples, 0.99).unwrap_or(f64::NAN),
    )
}

/// Pearson correlation of the finite pairs of `a` and `b`.
pub fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let pairs: Vec<(f64, f64)> = a
        .iter()
        .zip(b)
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .map(|(x, y)| (*x, *y))
        .collect();
    let n = pairs.len().max(1) as f64;
    let (ma, mb) = (
        pairs.iter().map(|p| p.0).sum::<f64>() / n,
        pairs.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let cov: f64 = pairs.iter().map(|p| (p.0 - ma) * (p.1 - mb)).sum();
    let va: f64 = pairs.iter().map(|p| (p.0 - ma).powi(2)).sum();
    let vb: f64 = pairs.iter().map(|p| (p.1 - mb).powi(2)).sum();
    cov / (va * vb).sqrt().max(1e-30)
}
