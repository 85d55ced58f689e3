//! [`Arm`]: a 7-joint arm holding a probe. Forward kinematics of the flange and of the
//! probe tip, the probe tip's geometric Jacobian, and the joint limits with the margin the
//! planner and the robot loop keep from them. The inverse kinematics is in `ik.rs`.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

use crate::JOINTS;
use crate::chain::{ArmKinematics, Chain, ProbeTipJacobian};
use crate::probe::default_probe_tool;

/// Degrees to radians, usable in constants.
const DEG: f64 = std::f64::consts::PI / 180.0;

/// Default distance kept from every joint limit by [`Arm::iiwa7`] (5°), radians: the
/// solver never plans into this band, so the arm's own software limits and reflexes (which
/// sit just inside the mechanical range) are not hit by a planned motion.
pub const DEFAULT_JOINT_MARGIN_RAD: f64 = 5.0 * DEG;

/// Slack on the limit checks, radians: absorbs the rounding of `limit - margin` so a joint the
/// solver clamped exactly onto its soft limit counts as at that limit, not just outside it.
pub(crate) const LIMIT_SLACK_RAD: f64 = 1e-9;

/// An arm carrying a probe: its kinematics, the tool transform, and how far the solver
/// keeps from the joint limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arm {
    /// The arm's chain, joint limits and speeds.
    pub kinematics: ArmKinematics,
    /// The tool transform: the probe tip in the flange frame.
    pub flange_from_probe_tip: Isometry3<f64>,
    /// Distance the inverse kinematics keeps from every joint limit, and the band
    /// [`Arm::near_limit`] reports, radians. Non-finite or negative values count as 0.
    pub joint_margin_rad: f64,
}

impl Default for Arm {
    /// The iiwa 7 R800 with the default linear probe ([`default_probe_tool`]).
    fn default() -> Self {
        Arm::iiwa7(default_probe_tool())
    }
}

impl Arm {
    /// The KUKA LBR iiwa 7 R800 with the given tool transform and the default joint margin
    /// ([`DEFAULT_JOINT_MARGIN_RAD`]).
    pub fn iiwa7(flange_from_probe_tip: Isometry3<f64>) -> Self {
        Arm {
            kinematics: ArmKinematics::iiwa7(),
            flange_from_probe_tip,
            joint_margin_rad: DEFAULT_JOINT_MARGIN_RAD,
        }
    }

    /// This arm with another joint margin (the robot loop's limits carry their own).
    pub fn with_joint_margin(self, joint_margin_rad: f64) -> Arm {
        Arm {
            joint_margin_rad,
            ..self
        }
    }
    /// Forward kinematics: the flange pose in the robot base frame for joint angles `q`
    /// (radians). Non-finite angles give a non-finite pose.
    pub fn robot_base_from_flange(&self, q: &[f64; JOINTS]) -> Isometry3<f64> {
        let chain = Chain::new(&self.kinematics, q);
        isometry(&chain.flange_rotation, &chain.flange_position_m)
    }

    /// Forward kinematics: the probe tip pose in the robot base frame for joint angles `q`
    /// (radians), through the tool transform.
    pub fn robot_base_from_probe_tip(&self, q: &[f64; JOINTS]) -> Isometry3<f64> {
        self.robot_base_from_flange(q) * self.flange_from_probe_tip
    }

    /// The probe tip's geometric Jacobian at `q`, in the robot base frame: linear rows first
    /// (m/s per rad/s), then angular (rad/s per rad/s). Column `i` is joint `i`'s
    /// contribution: `z × (tip − o)` and `z` for its axis `z` through the point `o`.
    pub fn probe_tip_jacobian(&self, q: &[f64; JOINTS]) -> ProbeTipJacobian {
        let chain = Chain::new(&self.kinematics, q);
        let tip_m = chain.flange_position_m
            + chain.flange_rotation * self.flange_from_probe_tip.translation.vector;
        chain.jacobian(&tip_m)
    }

    /// The limit the solver keeps each joint within: the limit minus the margin
    /// (never below 0), radians.
    pub fn soft_limits_rad(&self) -> [f64; JOINTS] {
        let margin = self.margin_rad();
        self.kinematics
            .joint_limits_rad
            .map(|limit| (limit - margin).max(0.0))
    }

    /// `q` with every joint clamped into its soft limit ([`Arm::soft_limits_rad`]). NaN
    /// angles stay NaN.
    pub fn clamp_to_soft_limits(&self, q: &[f64; JOINTS]) -> [f64; JOINTS] {
        let soft = self.soft_limits_rad();
        let mut clamped = *q;
        for (angle, limit) in clamped.iter_mut().zip(soft) {
            *angle = angle.clamp(-limit, limit);
        }
        clamped
    }

    /// Whether every joint angle is finite and inside its limit
    /// ([`JOINT_LIMITS_RAD`]); the margin is not applied (see [`Arm::near_limit`]).
    pub fn within_limits(&self, q: &[f64; JOINTS]) -> bool {
        q.iter()
            .zip(self.kinematics.joint_limits_rad)
            .all(|(angle, limit)| angle.is_finite() && angle.abs() <= limit + LIMIT_SLACK_RAD)
    }

    /// The first joint (index 0 = A1) that is within [`Arm::joint_margin_rad`] of its
    /// limit, with its distance to that limit in radians (negative past the
    /// limit); `None` when every joint keeps its margin. A non-finite angle is reported with
    /// a distance of NaN. Joints the solver clamped onto their soft limit count as near.
    pub fn near_limit(&self, q: &[f64; JOINTS]) -> Option<(usize, f64)> {
        let margin = self.margin_rad();
        q.iter()
            .zip(self.kinematics.joint_limits_rad)
            .enumerate()
            .find_map(|(joint, (angle, limit))| {
                if !angle.is_finite() {
                    return Some((joint, f64::NAN));
                }
                let distance_rad = limit - angle.abs();
                (distance_rad <= margin + LIMIT_SLACK_RAD).then_some((joint, distance_rad))
            })
    }

    /// The margin with nonsense (NaN, negative) read as 0.
    pub(crate) fn margin_rad(&self) -> f64 {
        if self.joint_margin_rad.is_finite() {
            self.joint_margin_rad.max(0.0)
        } else {
            0.0
        }
    }
}

/// A pose from a rotation matrix and a translation; the quaternion is renormalised so
/// rounding in the chain does not accumulate.
pub(crate) fn isometry(rotation: &Matrix3<f64>, position_m: &Vector3<f64>) -> Isometry3<f64> {
    let quaternion =
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*rotation));
    Isometry3::from_parts(
        Translation3::from(*position_m),
        UnitQuaternion::new_normalize(quaternion.into_inner()),
    )
}
