//! Weighted least-squares rigid alignment of corresponding points (Kabsch; Umeyama 1991
//! without scale, with the reflection correction).

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use thiserror::Error;

/// Why no rigid transform could be fitted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum RigidFitError {
    /// Fewer than three pairs with positive weight, or the slices differ in length.
    #[error("a rigid fit needs at least 3 weighted point pairs ({0} given)")]
    TooFewPairs(usize),
    /// A weight is negative or not finite, or a point is not finite.
    #[error("a point or weight is not finite (or a weight is negative)")]
    NonFinite,
    /// The decomposition failed (degenerate input).
    #[error("the point sets are degenerate")]
    Degenerate,
}

/// A fitted rigid transform and how well the source points constrain it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidFit {
    /// `to_from_from`: maps `from` points onto `to` points.
    pub to_from_from: Isometry3<f64>,
    /// Weighted RMS spread of the source points along their three principal axes,
    /// largest first, metres. A small second value means the points lie along a line and
    /// the rotation about it rests on noise.
    pub spread_m: [f64; 3],
}

/// The rigid transform minimising `Σ w_i |T from_i − to_i|²`.
pub fn fit_rigid_weighted(
    from: &[Point3<f64>],
    to: &[Point3<f64>],
    weights: Option<&[f64]>,
) -> Result<RigidFit, RigidFitError> {
    if from.len() != to.len() || weights.is_some_and(|w| w.len() != from.len()) {
        return Err(RigidFitError::TooFewPairs(from.len().min(to.len())));
    }
    let weight = |i: usize| weights.map_or(1.0, |w| w[i]);
    let mut total = 0.0;
    let mut used = 0;
    let mut from_sum = Vector3::zeros();
    let mut to_sum = Vector3::zeros();
    for (i, (f, t)) in from.iter().zip(to).enumerate() {
        let w = weight(i);
        let finite = f
            .coords
            .iter()
            .chain(t.coords.iter())
            .all(|c| c.is_finite());
        if !finite || !w.is_finite() || w < 0.0 {
            return Err(RigidFitError::NonFinite);
        }
        if w > 0.0 {
            used += 1;
            total += w;
            from_sum += w * f.coords;
            to_sum += w * t.coords;
        }
    }
    if used < 3 {
        return Err(RigidFitError::TooFewPairs(used));
    }
    let from_mean = from_sum / total;
    let to_mean = to_sum / total;
    let mut covariance = Matrix3::zeros();
    let mut from_scatter = Matrix3::zeros();
    for (i, (f, t)) in from.iter().zip(to).enumerate() {
        let w = weight(i);
        let df = f.coords - from_mean;
        covariance += w * (t.coords - to_mean) * df.transpose();
        from_scatter += w * df * df.transpose();
    }
    let svd = covariance.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Err(RigidFitError::Degenerate);
    };
    let d = (u * v_t).determinant().signum();
    let correction = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d));
    let rotation = Rotation3::from_matrix_unchecked(u * correction * v_t);
    let translation = to_mean - rotation * from_mean;
    let mut spread = from_scatter
        .symmetric_eigenvalues()
        .map(|v| (v.max(0.0) / total).sqrt());
    spread
        .as_mut_slice()
        .sort_by(|a, b| b.partial_cmp(a).unwrap_or(std::cmp::Ordering::Equal));
    Ok(RigidFit {
        to_from_from: Isometry3::from_parts(
            Translation3::from(translation),
            UnitQuaternion::from_rotation_matrix(&rotation),
        ),
        spread_m: [spread[0], spread[1], spread[2]],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_known_transform_and_ignores_zero_weights() {
        let truth = Isometry3::new(Vector3::new(0.1, -0.2, 0.3), Vector3::new(0.2, -0.4, 0.9));
        let from: Vec<Point3<f64>> = (0..20)
            .map(|i| {
                let t = f64::from(i);
                Point3::new((t * 0.7).sin(), (t * 1.3).cos(), 0.05 * t)
            })
            .collect();
        let mut to: Vec<Point3<f64>> = from.iter().map(|p| truth * p).collect();
        to[3] = Point3::new(9.0, 9.0, 9.0);
        let mut weights = vec![1.0; from.len()];
        weights[3] = 0.0;
        let fit = fit_rigid_weighted(&from, &to, Some(&weights)).unwrap();
        let err = (fit.to_from_from.to_homogeneous() - truth.to_homogeneous())
            .abs()
            .max();
        assert!(err < 1e-9, "{err}");
        assert!(fit.spread_m[0] >= fit.spread_m[1] && fit.spread_m[1] >= fit.spread_m[2]);
    }

    #[test]
    fn refuses_too_few_or_non_finite() {
        let p = [Point3::origin(), Point3::new(1.0, 0.0, 0.0)];
        assert_eq!(
            fit_rigid_weighted(&p, &p, None),
            Err(RigidFitError::TooFewPairs(2))
        );
        let q = [
            Point3::origin(),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(f64::NAN, 0.0, 0.0),
        ];
        assert_eq!(
            fit_rigid_weighted(&q, &q, None),
            Err(RigidFitError::NonFinite)
        );
    }

    #[test]
    fn points_on_a_line_report_no_second_spread() {
        let from: Vec<Point3<f64>> = (0..5)
            .map(|i| Point3::new(f64::from(i), 0.0, 0.0))
            .collect();
        let fit = fit_rigid_weighted(&from, &from, None).unwrap();
        assert!(fit.spread_m[1] < 1e-9);
    }
}
