//! How good a fit is, and whether to trust it.

use super::icp::Residuals;

/// Thresholds of a trustworthy fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QualityLimits {
    /// Fewest front vertices with an inlier correspondence, as a share of the front.
    pub min_inlier_share: f64,
    /// Largest RMS point-to-plane residual, metres.
    pub max_rms_m: f64,
    /// Most shape parameters allowed at the ±limit clamp.
    pub max_clamped: usize,
    /// Largest pose change between two tracked frames, metres (at the model origin)...
    pub max_jump_m: f64,
    /// ...and radians.
    pub max_jump_rad: f64,
}

impl Default for QualityLimits {
    /// Half the front matched, 6 mm RMS, no parameter at the clamp, 50 mm / 0.2 rad jumps
    /// between frames (a patient does not move that far in 33 ms).
    fn default() -> Self {
        QualityLimits {
            min_inlier_share: 0.5,
            max_rms_m: 0.006,
            max_clamped: 0,
            max_jump_m: 0.05,
            max_jump_rad: 0.2,
        }
    }
}

/// Why a fit is not to be trusted (the first reason found, in this order).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Untrustworthy {
    /// The pose jumped further between frames than a patient moves, or a value became
    /// non-finite: the tracker re-acquires on the next frame.
    Diverged {
        /// Translation of the jump, metres.
        jump_m: f64,
        /// Rotation of the jump, radians.
        jump_rad: f64,
    },
    /// Too little of the model's front found the cloud (occlusion, wrong pose, no
    /// patient).
    TooFewInliers {
        /// The inlier share measured.
        share: f64,
        /// The least share allowed.
        needed: f64,
    },
    /// The residual is larger than the sensor noise explains.
    RmsTooHigh {
        /// The RMS measured, metres.
        rms_m: f64,
        /// The largest allowed, metres.
        max_m: f64,
    },
    /// Shape parameters sit at the clamp: the body is outside what the model spans, or
    /// the fit pushes against its limits.
    ParamsAtClamp {
        /// How many.
        count: usize,
    },
}

impl std::fmt::Display for Untrustworthy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Untrustworthy::Diverged { jump_m, jump_rad } => write!(
                f,
                "diverged: the pose jumped {:.1} mm / {:.1} deg in one frame",
                jump_m * 1e3,
                jump_rad.to_degrees()
            ),
            Untrustworthy::TooFewInliers { share, needed } => write!(
                f,
                "too few inliers: {:.0} % of the front (need {:.0} %)",
                share * 100.0,
                needed * 100.0
            ),
            Untrustworthy::RmsTooHigh { rms_m, max_m } => {
                write!(
                    f,
                    "RMS residual {:.1} mm above {:.1} mm",
                    rms_m * 1e3,
                    max_m * 1e3
                )
            }
            Untrustworthy::ParamsAtClamp { count } => {
                write!(f, "{count} shape parameter(s) at the clamp")
            }
        }
    }
}

/// The quality of one fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitQuality {
    /// RMS point-to-plane residual of the front's correspondences, metres.
    pub rms_m: f64,
    /// RMS of the local offsets over the vertices that have one, metres: how far the
    /// statistical shape alone stays from the skin (0 with offsets off).
    pub offset_rms_m: f64,
    /// Share of the front vertices with a correspondence within the inlier distance.
    pub inlier_share: f64,
    /// Front vertices (facing the cameras) in the final pose.
    pub front_vertices: usize,
    /// Correspondences found within the gate.
    pub correspondences: usize,
    /// Largest `|l_i| / sqrt(b_i)` of the shape parameters.
    pub max_param_sd: f64,
    /// Shape parameters at the clamp.
    pub clamped: usize,
    /// ICP plus shape iterations run for this result.
    pub iterations: usize,
    /// Valid cloud points used.
    pub cloud_points: usize,
    /// Cloud points rejected (NaN, infinite, absurd).
    pub rejected_points: usize,
    /// Whether the fit may be used for targets and plans.
    pub trustworthy: bool,
    /// Why not, when not.
    pub reason: Option<Untrustworthy>,
}

/// The verdict on a fit from its residuals, clamp count and (when tracking) pose jump.
pub(crate) fn verdict(
    residuals: &Residuals,
    clamped: usize,
    jump: Option<(f64, f64)>,
    limits: &QualityLimits,
) -> Option<Untrustworthy> {
    let share = inlier_share(residuals);
    if let Some((jump_m, jump_rad)) = jump
        && (jump_m.is_nan()
            || jump_rad.is_nan()
            || jump_m > limits.max_jump_m
            || jump_rad > limits.max_jump_rad)
    {
        return Some(Untrustworthy::Diverged { jump_m, jump_rad });
    }
    if share.is_nan() || share < limits.min_inlier_share {
        return Some(Untrustworthy::TooFewInliers {
            share,
            needed: limits.min_inlier_share,
        });
    }
    if residuals.rms_m.is_nan() || residuals.rms_m > limits.max_rms_m {
        return Some(Untrustworthy::RmsTooHigh {
            rms_m: residuals.rms_m,
            max_m: limits.max_rms_m,
        });
    }
    if clamped > limits.max_clamped {
        return Some(Untrustworthy::ParamsAtClamp { count: clamped });
    }
    None
}

/// Inliers over front vertices (0 for an empty front).
pub(crate) fn inlier_share(residuals: &Residuals) -> f64 {
    if residuals.front == 0 {
        0.0
    } else {
        residuals.inliers as f64 / residuals.front as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn residuals(inliers: usize, rms_m: f64) -> Residuals {
        Residuals {
            front: 100,
            pairs: 100,
            inliers,
            rms_m,
        }
    }

    #[test]
    fn each_reason_in_order() {
        let l = QualityLimits::default();
        assert_eq!(
            verdict(&residuals(90, 0.002), 0, Some((0.001, 0.01)), &l),
            None
        );
        assert!(matches!(
            verdict(&residuals(90, 0.002), 0, Some((0.2, 0.0)), &l),
            Some(Untrustworthy::Diverged { .. })
        ));
        assert!(matches!(
            verdict(&residuals(90, 0.002), 0, Some((f64::NAN, 0.0)), &l),
            Some(Untrustworthy::Diverged { .. })
        ));
        assert!(matches!(
            verdict(&residuals(30, 0.002), 0, None, &l),
            Some(Untrustworthy::TooFewInliers { .. })
        ));
        assert!(matches!(
            verdict(&residuals(90, 0.02), 0, None, &l),
            Some(Untrustworthy::RmsTooHigh { .. })
        ));
        assert_eq!(
            verdict(&residuals(90, 0.002), 2, None, &l),
            Some(Untrustworthy::ParamsAtClamp { count: 2 })
        );
        assert!(
            Untrustworthy::ParamsAtClamp { count: 2 }
                .to_string()
                .contains("clamp")
        );
    }
}
