//! [`RobotModel`]: the ambulance's arm, probe and mount in the form both sides compute
//! with, and its wire form ([`AmbulanceDescription`], sent in the `HelloAck`). The
//! ambulance builds it from its drivers and describes itself with [`RobotModel::describe`];
//! the console plans with [`RobotModel::from_description`] of what it received.

use nalgebra::Isometry3;
use teleecho_geometry::{isometry_from_pose, pose_from_isometry};
use teleecho_protocol::{
    AmbulanceDescription, ArmDescription, JointDescription, ProbeDescription, Validate,
    ValidationError,
};

use crate::arm::Arm;
use crate::chain::{ArmKinematics, DhJoint};
use crate::probe::ProbeModel;

/// Why a received description cannot be planned with.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DescriptionError {
    /// A field holds a value no arm or probe has (not finite, out of range, too long).
    #[error("the ambulance's description is invalid: {0}")]
    Invalid(#[from] ValidationError),
}

/// The ambulance's arm (with its probe's tool transform and its joint margin), the probe,
/// the mount and the force cap.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotModel {
    /// The arm's make and model.
    pub arm_model: String,
    /// The arm as the planner and the robot loop compute with it.
    pub arm: Arm,
    /// The probe on the flange (its tool transform is also `arm.flange_from_probe_tip`).
    pub probe: ProbeModel,
    /// Where the arm's base stands in the bed frame.
    pub bed_from_robot_base: Isometry3<f64>,
    /// The contact-force cap the ambulance enforces, newtons.
    pub force_cap_n: f64,
}

/// The contact-force cap of [`RobotModel::default`], newtons (the ambulance's default
/// plan envelope).
pub const DEFAULT_FORCE_CAP_N: f64 = 15.0;

impl Default for RobotModel {
    /// The KUKA LBR iiwa 7 R800 with the default linear probe, its base at the bed frame's
    /// origin, the force capped at [`DEFAULT_FORCE_CAP_N`]. A stand-in until an agent
    /// describes its real mount.
    fn default() -> Self {
        RobotModel::new(
            crate::iiwa::MODEL_NAME,
            Arm::default(),
            ProbeModel::default(),
            Isometry3::identity(),
            DEFAULT_FORCE_CAP_N,
        )
    }
}

impl RobotModel {
    /// An ambulance with `arm` (its tool transform taken as `probe`'s), mounted at
    /// `bed_from_robot_base`, capping the force at `force_cap_n`.
    pub fn new(
        arm_model: impl Into<String>,
        arm: Arm,
        probe: ProbeModel,
        bed_from_robot_base: Isometry3<f64>,
        force_cap_n: f64,
    ) -> RobotModel {
        RobotModel {
            arm_model: arm_model.into(),
            arm: Arm {
                flange_from_probe_tip: probe.flange_from_probe_tip,
                ..arm
            },
            probe,
            bed_from_robot_base,
            force_cap_n,
        }
    }

    /// The wire form, for the `HelloAck`.
    pub fn describe(&self) -> AmbulanceDescription {
        let k = &self.arm.kinematics;
        AmbulanceDescription {
            arm: ArmDescription {
                model: self.arm_model.clone(),
                joints: std::array::from_fn(|i| JointDescription {
                    d_m: k.joints[i].d_m,
                    a_m: k.joints[i].a_m,
                    alpha_rad: k.joints[i].alpha_rad(),
                    limit_rad: k.joint_limits_rad[i],
                    max_speed_rad_per_s: k.max_joint_velocities_rad_per_s[i],
                }),
            },
            probe: ProbeDescription {
                model: self.probe.model.clone(),
                flange_from_probe_tip: pose_from_isometry(&self.probe.flange_from_probe_tip),
                face_length_m: self.probe.face_length_m,
                face_width_m: self.probe.face_width_m,
            },
            bed_from_robot_base: pose_from_isometry(&self.bed_from_robot_base),
            joint_margin_rad: self.arm.joint_margin_rad,
            force_cap_n: self.force_cap_n,
        }
    }

    /// The model a received description names, after checking every field.
    pub fn from_description(
        description: &AmbulanceDescription,
    ) -> Result<RobotModel, DescriptionError> {
        description.validate()?;
        let joints = &description.arm.joints;
        let kinematics = ArmKinematics {
            joints: std::array::from_fn(|i| {
                DhJoint::from_angle(joints[i].d_m, joints[i].a_m, joints[i].alpha_rad)
            }),
            joint_limits_rad: std::array::from_fn(|i| joints[i].limit_rad),
            max_joint_velocities_rad_per_s: std::array::from_fn(|i| joints[i].max_speed_rad_per_s),
        };
        let probe = &description.probe;
        let flange_from_probe_tip = isometry_from_pose(&probe.flange_from_probe_tip);
        Ok(RobotModel {
            arm_model: description.arm.model.clone(),
            arm: Arm {
                kinematics,
                flange_from_probe_tip,
                joint_margin_rad: description.joint_margin_rad,
            },
            probe: ProbeModel {
                model: probe.model.clone(),
                flange_from_probe_tip,
                face_length_m: probe.face_length_m,
                face_width_m: probe.face_width_m,
            },
            bed_from_robot_base: isometry_from_pose(&description.bed_from_robot_base),
            force_cap_n: description.force_cap_n,
        })
    }
}
