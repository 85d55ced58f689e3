//! Robust rigid ICP of the model's camera-facing vertices to the cloud.
//!
//! Each iteration matches every front vertex (its normal, in the robot base frame, points
//! up towards the cameras) to its nearest cloud point within a distance gate, keeps the
//! pair only if the cloud's local plane there is roughly parallel to the model's surface
//! (bed edges, arm sides and the robot arm mostly fail this), weighs it with Tukey's
//! biweight of the residual, and solves one Gauss-Newton step: point-to-plane (default,
//! the linearised 6x6 system) or point-to-point (weighted Kabsch).

use nalgebra::{Isometry3, Matrix6, Point3, Translation3, UnitQuaternion, Vector3, Vector6};
use teleecho_geometry::fit_rigid_weighted;

use super::FitError;
use super::cloud::PreparedCloud;

/// The ICP error metric.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum IcpMetric {
    /// Distance along the cloud's local normal (converges in a few iterations on smooth
    /// surfaces; the default).
    #[default]
    PointToPlane,
    /// Euclidean distance to the nearest point (slower convergence, no normals needed for
    /// the step).
    PointToPoint,
}

/// How correspondences are chosen and weighted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IcpOptions {
    /// The metric minimised.
    pub metric: IcpMetric,
    /// A model vertex takes part when its normal's z component (robot base frame, up)
    /// is at least this: the surface the cameras above the bed can see. The default
    /// -0.3 (up to 17° below the horizontal) takes in the flanks: the ambulance's cameras,
    /// 45° above the bed on either side, see skin facing down to about 40° below it on
    /// their side, and only where the cloud has a point with an agreeing normal does a
    /// vertex pair, so the bed, the arms and the unseen back fall out. 0.3 (the front
    /// only) left the flank targets to the modes' extrapolation: FAST LUQ 8.8 mm, PLAPS
    /// 9.3 mm on the accuracy bench, against 6.9 and 7.8 mm with -0.3 (docs/benchmarks.md).
    pub min_up_normal: f64,
    /// Largest angle between the model normal and the cloud's local normal (unsigned),
    /// radians.
    pub max_normal_angle_rad: f64,
    /// Residuals (metres) up to this count as inliers in the fit quality.
    pub inlier_m: f64,
    /// Use every `stride`-th front vertex (1: all): trades accuracy for time.
    pub stride: usize,
    /// Largest rotation one iteration may apply, radians (a damping for wild first steps).
    pub max_step_rad: f64,
}

impl Default for IcpOptions {
    /// Point-to-plane over vertices facing at most 17° below the horizontal, normals
    /// within 45°, 10 mm inliers, every vertex, steps up to 0.2 rad.
    fn default() -> Self {
        IcpOptions {
            metric: IcpMetric::PointToPlane,
            min_up_normal: -0.3,
            max_normal_angle_rad: 45f64.to_radians(),
            inlier_m: 0.010,
            stride: 1,
            max_step_rad: 0.2,
        }
    }
}

/// The smallest Tukey scale the residual spread may set, metres (about three times the
/// sensor noise at the cameras' range).
const MIN_SCALE_M: f64 = 0.008;

/// One model vertex matched to the cloud.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Pair {
    /// The vertex, robot base frame.
    pub(crate) p: Point3<f64>,
    /// The matched cloud point (its neighbourhood's centroid).
    pub(crate) q: Point3<f64>,
    /// The cloud's local normal there.
    pub(crate) n: Vector3<f64>,
    /// Signed point-to-plane residual `(p − q)·n`, metres.
    pub(crate) r: f64,
}

/// Residual summary over a set of pairs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Residuals {
    /// Vertices that took part (front vertices).
    pub(crate) front: usize,
    /// Pairs found within the gate.
    pub(crate) pairs: usize,
    /// Pairs with `|r| <= inlier_m`.
    pub(crate) inliers: usize,
    /// RMS point-to-plane residual over the pairs, metres.
    pub(crate) rms_m: f64,
}

/// Matches the front vertices of `shape_m` (model frame, normals `normals_m`) placed by
/// `robot_base_from_model` to the cloud within `gate_m`.
pub(crate) fn correspond(
    cloud: &mut PreparedCloud,
    shape_m: &[Point3<f64>],
    normals_m: &[Vector3<f64>],
    robot_base_from_model: &Isometry3<f64>,
    options: &IcpOptions,
    gate_m: f64,
    pairs: &mut Vec<Pair>,
) -> Residuals {
    pairs.clear();
    let cos_max = options.max_normal_angle_rad.cos();
    let mut front = 0;
    for (v, nm) in shape_m.iter().zip(normals_m).step_by(options.stride.max(1)) {
        let nv = robot_base_from_model.rotation * nm;
        if nv.z < options.min_up_normal {
            continue;
        }
        front += 1;
        let p = robot_base_from_model * v;
        let Some((j, _)) = cloud.nearest(&p, gate_m) else {
            continue;
        };
        let Some(plane) = cloud.plane(j) else {
            continue;
        };
        if nv.dot(&plane.normal).abs() < cos_max {
            continue;
        }
        let r = (p - plane.centroid).dot(&plane.normal);
        pairs.push(Pair {
            p,
            q: plane.centroid,
            n: plane.normal,
            r,
        });
    }
    summarise(pairs, front, options.inlier_m)
}

/// RMS and inlier count of `pairs`.
pub(crate) fn summarise(pairs: &[Pair], front: usize, inlier_m: f64) -> Residuals {
    let sum2: f64 = pairs.iter().map(|p| p.r * p.r).sum();
    Residuals {
        front,
        pairs: pairs.len(),
        inliers: pairs.iter().filter(|p| p.r.abs() <= inlier_m).count(),
        rms_m: if pairs.is_empty() {
            f64::INFINITY
        } else {
            (sum2 / pairs.len() as f64).sqrt()
        },
    }
}

/// Tukey's biweight of residual `r` with scale `c`.
pub(crate) fn tukey(r: f64, c: f64) -> f64 {
    let u = r / c;
    if u.abs() >= 1.0 {
        0.0
    } else {
        (1.0 - u * u).powi(2)
    }
}

/// One robust ICP step from `pairs`: the increment `robot_base_new_from_robot_base` to
/// apply on the left of the pose. `scale_m` is the largest Tukey scale (the gate).
pub(crate) fn step(
    pairs: &[Pair],
    metric: IcpMetric,
    scale_m: f64,
    max_step_rad: f64,
) -> Result<Isometry3<f64>, FitError> {
    let residual = |p: &Pair| match metric {
        IcpMetric::PointToPlane => p.r.abs(),
        IcpMetric::PointToPoint => (p.p - p.q).norm(),
    };
    // Tukey's scale from the residuals' spread (4.685 sigma, sigma = 1.4826 MAD), within
    // [MIN_SCALE_M, scale_m]: outliers far beyond the bulk stop pulling once it converges.
    let mut abs: Vec<f64> = pairs.iter().map(residual).collect();
    let scale_m = if abs.is_empty() {
        scale_m
    } else {
        let mid = abs.len() / 2;
        let (_, median, _) = abs.select_nth_unstable_by(mid, f64::total_cmp);
        (4.685 * 1.4826 * *median).clamp(MIN_SCALE_M.min(scale_m), scale_m)
    };
    let weights: Vec<f64> = pairs.iter().map(|p| tukey(residual(p), scale_m)).collect();
    let used = weights.iter().filter(|w| **w > 0.0).count();
    if used < 6 {
        return Err(FitError::TooFewCorrespondences {
            found: used,
            needed: 6,
        });
    }
    match metric {
        IcpMetric::PointToPoint => {
            let from: Vec<Point3<f64>> = pairs.iter().map(|p| p.p).collect();
            let to: Vec<Point3<f64>> = pairs.iter().map(|p| p.q).collect();
            let fit = fit_rigid_weighted(&from, &to, Some(&weights))?;
            Ok(limit_rotation(fit.to_from_from, max_step_rad))
        }
        IcpMetric::PointToPlane => plane_step(pairs, &weights, max_step_rad),
    }
}

fn plane_step(
    pairs: &[Pair],
    weights: &[f64],
    max_step_rad: f64,
) -> Result<Isometry3<f64>, FitError> {
    let total: f64 = weights.iter().sum();
    let centre = pairs
        .iter()
        .zip(weights)
        .map(|(p, w)| p.p.coords * *w)
        .sum::<Vector3<f64>>()
        / total;
    let mut h = Matrix6::<f64>::zeros();
    let mut g = Vector6::<f64>::zeros();
    for (p, &w) in pairs.iter().zip(weights) {
        if w <= 0.0 {
            continue;
        }
        let arm = (p.p.coords - centre).cross(&p.n);
        let j = Vector6::new(arm.x, arm.y, arm.z, p.n.x, p.n.y, p.n.z);
        h += (w * j) * j.transpose();
        g += (w * p.r) * j;
    }
    // A whisker of damping keeps a flat patch's free directions at zero.
    let damping = 1e-9 * h.trace().max(1e-12);
    for k in 0..6 {
        h[(k, k)] += damping;
    }
    let x = h
        .cholesky()
        .ok_or(FitError::Degenerate("point-to-plane normal equations"))?
        .solve(&(-g));
    if !x.iter().all(|v| v.is_finite()) {
        return Err(FitError::Degenerate("point-to-plane step not finite"));
    }
    let rotation = UnitQuaternion::from_scaled_axis(Vector3::new(x[0], x[1], x[2]));
    let t = Vector3::new(x[3], x[4], x[5]);
    // p' = R (p − c) + c + t
    let delta = Translation3::from(centre + t) * rotation * Translation3::from(-centre);
    Ok(limit_rotation(delta, max_step_rad))
}

/// Scales an increment's rotation down to at most `max_rad` (keeping its fixed point).
fn limit_rotation(delta: Isometry3<f64>, max_rad: f64) -> Isometry3<f64> {
    let angle = delta.rotation.angle();
    if angle <= max_rad || angle == 0.0 {
        return delta;
    }
    let s = max_rad / angle;
    let rotation = UnitQuaternion::identity().slerp(&delta.rotation, s);
    Isometry3::from_parts((delta.translation.vector * s).into(), rotation)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tukey_weights() {
        assert_eq!(tukey(0.0, 1.0), 1.0);
        assert_eq!(tukey(1.0, 1.0), 0.0);
        assert!(tukey(0.5, 1.0) > 0.5 && tukey(0.5, 1.0) < 0.6);
    }

    #[test]
    fn plane_step_recovers_a_small_offset_on_a_curved_surface() {
        // An asymmetric bump (no rotation or slide leaves it invariant); the model is the
        // bump shifted by a few millimetres.
        let shift = Vector3::new(0.003, -0.002, 0.004);
        let mut pairs = Vec::new();
        for i in 0..20 {
            for j in 0..20 {
                let (a, b) = (f64::from(i) * 0.05 - 0.5, f64::from(j) * 0.05 - 0.5);
                let z = a * a + 0.3 * b * b + 0.5 * a * a * a;
                let n = Vector3::new(-(2.0 * a + 1.5 * a * a), -0.6 * b, 1.0).normalize();
                let q = Point3::new(a, b, z);
                let p = q + shift;
                pairs.push(Pair {
                    p,
                    q,

                    n,
                    r: (p - q).dot(&n),
                });
            }
        }
        // Gauss-Newton on the linearised metric: a couple of steps.
        for _ in 0..3 {
            let delta = step(&pairs, IcpMetric::PointToPlane, 1.0, 0.2).unwrap();
            for pair in &mut pairs {
                pair.p = delta * pair.p;
                pair.r = (pair.p - pair.q).dot(&pair.n);
            }
        }
        assert!(
            (pairs[77].p - pairs[77].q).norm() < 1e-5,
            "{}",
            (pairs[77].p - pairs[77].q).norm()
        );
        for pair in &mut pairs {
            pair.p += shift;
        }
        let delta = step(&pairs, IcpMetric::PointToPoint, 1.0, 0.2).unwrap();
        assert!((delta * pairs[5].p - pairs[5].q).norm() < 1e-9);
        assert!(matches!(
            step(&pairs[..3], IcpMetric::PointToPlane, 1.0, 0.2),
            Err(FitError::TooFewCorrespondences { found: 3, .. })
        ));
    }
}
