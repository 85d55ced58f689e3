//! [`AmbulanceDescription`]: what a console must know about an ambulance to plan for it,
//! sent by the ambulance in its [`crate::HelloAck`]. As ROS 2 robots publish their
//! description instead of every client compiling one in, the console plans with the arm,
//! probe and mount this names, never with a default; the ambulance still checks every plan
//! against its own copy.

use serde::{Deserialize, Serialize};

use crate::types::Pose;
use crate::validate::{self, Validate, ValidationError};

/// Joints every described arm has (seven revolute joints, as the KUKA LBR iiwa).
pub const DESCRIBED_JOINTS: usize = 7;

/// Longest link parameter accepted, metres: far beyond any arm that fits an ambulance.
pub const MAX_LINK_M: f64 = 2.0;

/// Largest probe face dimension accepted, metres.
pub const MAX_PROBE_FACE_M: f64 = 0.2;

/// The ambulance's arm, probe and mount.
///
/// Layout (postcard, in field order): `arm` ([`ArmDescription`]), `probe`
/// ([`ProbeDescription`]), `bed_from_robot_base` pose (3 + 4 f64), `joint_margin_rad` f64,
/// `force_cap_n` f64.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AmbulanceDescription {
    /// The arm's kinematic chain and limits.
    pub arm: ArmDescription,
    /// The probe on the arm's flange.
    pub probe: ProbeDescription,
    /// Where the arm's base stands in the bed frame (the mount's calibration); the
    /// console uses it for the bed-frame views and exports.
    pub bed_from_robot_base: Pose,
    /// Distance the ambulance keeps every joint from its limit, radians: a plan must keep
    /// it too, or the ambulance refuses it.
    pub joint_margin_rad: f64,
    /// The hard cap on the contact force the ambulance enforces, newtons.
    pub force_cap_n: f64,
}

/// A 7-joint serial arm by its standard Denavit–Hartenberg table,
/// `T_i = Rz(q_i) · Tz(d_i) · Tx(a_i) · Rx(alpha_i)`, and its joint limits.
///
/// Layout: `model` string, then 7 × [`JointDescription`] (no length prefix).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArmDescription {
    /// The arm's make and model, e.g. `KUKA LBR iiwa 7 R800`, for logs and the screen.
    pub model: String,
    /// The joints, base (A1) to flange (A7).
    pub joints: [JointDescription; DESCRIBED_JOINTS],
}

/// One revolute joint: its DH row and its limits.
///
/// Layout: `d_m`, `a_m`, `alpha_rad`, `limit_rad`, `max_speed_rad_per_s`, each f64.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct JointDescription {
    /// Offset along the previous z axis, metres.
    pub d_m: f64,
    /// Length along the new x axis, metres.
    pub a_m: f64,
    /// Twist about the new x axis, radians.
    pub alpha_rad: f64,
    /// The joint moves within `±limit_rad`.
    pub limit_rad: f64,
    /// Its fastest speed, rad/s.
    pub max_speed_rad_per_s: f64,
}

/// The probe the arm holds.
///
/// Layout: `model` string, `flange_from_probe_tip` pose, `face_length_m` f64,
/// `face_width_m` f64.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProbeDescription {
    /// The probe's name, e.g. `linear 40 mm`.
    pub model: String,
    /// The tool transform: the probe tip (the middle of its face, z into the patient, x
    /// along the transducer array) in the flange frame.
    pub flange_from_probe_tip: Pose,
    /// The face's length along the array (probe x), metres.
    pub face_length_m: f64,
    /// The face's width across the array (probe y), metres.
    pub face_width_m: f64,
}

impl Validate for AmbulanceDescription {
    fn validate(&self) -> Result<(), ValidationError> {
        self.arm.validate()?;
        self.probe.validate()?;
        validate::pose("ambulance.bed_from_robot_base", &self.bed_from_robot_base)?;
        let smallest_limit = self
            .arm
            .joints
            .iter()
            .map(|j| j.limit_rad)
            .fold(std::f64::consts::PI, f64::min);
        validate::in_range(
            "ambulance.joint_margin_rad",
            self.joint_margin_rad,
            0.0,
            smallest_limit,
        )?;
        validate::in_range("ambulance.force_cap_n", self.force_cap_n, 0.0, 1000.0)
    }
}

impl Validate for ArmDescription {
    fn validate(&self) -> Result<(), ValidationError> {
        validate::text("ambulance.arm.model", &self.model)?;
        for joint in &self.joints {
            validate::in_range(
                "ambulance.arm.joints.d_m",
                joint.d_m,
                -MAX_LINK_M,
                MAX_LINK_M,
            )?;
            validate::in_range(
                "ambulance.arm.joints.a_m",
                joint.a_m,
                -MAX_LINK_M,
                MAX_LINK_M,
            )?;
            let pi = std::f64::consts::PI;
            validate::in_range("ambulance.arm.joints.alpha_rad", joint.alpha_rad, -pi, pi)?;
            // A zero range is a locked joint; more than a turn either way means nothing.
            validate::in_range(
                "ambulance.arm.joints.limit_rad",
                joint.limit_rad,
                0.0,
                2.0 * pi,
            )?;
            validate::in_range(
                "ambulance.arm.joints.max_speed_rad_per_s",
                joint.max_speed_rad_per_s,
                0.0,
                100.0,
            )?;
        }
        Ok(())
    }
}

impl Validate for ProbeDescription {
    fn validate(&self) -> Result<(), ValidationError> {
        validate::text("ambulance.probe.model", &self.model)?;
        validate::pose(
            "ambulance.probe.flange_from_probe_tip",
            &self.flange_from_probe_tip,
        )?;
        validate::finite(
            "ambulance.probe.flange_from_probe_tip",
            &self.flange_from_probe_tip.translation_m,
        )?;
        if self
            .flange_from_probe_tip
            .translation_m
            .iter()
            .any(|c| c.abs() > MAX_LINK_M)
        {
            return Err(ValidationError {
                field: "ambulance.probe.flange_from_probe_tip",
                problem: validate::Problem::OutOfRange {
                    value: self
                        .flange_from_probe_tip
                        .translation_m
                        .iter()
                        .fold(0.0, |m: f64, c| m.max(c.abs())),
                    min: -MAX_LINK_M,
                    max: MAX_LINK_M,
                },
            });
        }
        validate::in_range(
            "ambulance.probe.face_length_m",
            self.face_length_m,
            1e-3,
            MAX_PROBE_FACE_M,
        )?;
        validate::in_range(
            "ambulance.probe.face_width_m",
            self.face_width_m,
            1e-3,
            MAX_PROBE_FACE_M,
        )
    }
}

/// Random descriptions for fuzzing and round-trip tests: mostly valid (every number drawn
/// inside its range, as a real ambulance sends), one in sixteen with one raw random number
/// in place of a drawn one, so both the codec and the checks are exercised.
#[cfg(feature = "arbitrary")]
mod arbitrary_impl {
    use arbitrary::{Arbitrary, Result, Unstructured};

    use super::*;

    /// A number in `lo..=hi`, or one in 512 times any `f64`.
    fn number(u: &mut Unstructured<'_>, lo: f64, hi: f64) -> Result<f64> {
        if u.ratio(1, 512)? {
            return f64::arbitrary(u);
        }
        let unit = f64::from(u16::arbitrary(u)?) / f64::from(u16::MAX);
        Ok(lo + (hi - lo) * unit)
    }

    /// A pose with a unit quaternion and a translation within a metre (rarely raw).
    fn pose(u: &mut Unstructured<'_>) -> Result<Pose> {
        if u.ratio(1, 256)? {
            return Pose::arbitrary(u);
        }
        let mut q = [0.0; 4];
        for c in &mut q {
            *c = number(u, -1.0, 1.0)?;
        }
        let norm = q.iter().map(|c| c * c).sum::<f64>().sqrt();
        let rotation_xyzw = if norm.is_finite() && norm > 1e-3 {
            q.map(|c| c / norm)
        } else {
            [0.0, 0.0, 0.0, 1.0]
        };
        Ok(Pose {
            translation_m: [
                number(u, -1.0, 1.0)?,
                number(u, -1.0, 1.0)?,
                number(u, -1.0, 1.0)?,
            ],
            rotation_xyzw,
        })
    }

    impl<'a> Arbitrary<'a> for JointDescription {
        fn arbitrary(u: &mut Unstructured<'a>) -> Result<Self> {
            let pi = std::f64::consts::PI;
            Ok(JointDescription {
                d_m: number(u, -1.0, 1.0)?,
                a_m: number(u, -1.0, 1.0)?,
                alpha_rad: number(u, -pi, pi)?,
                limit_rad: number(u, 0.1, pi)?,
                max_speed_rad_per_s: number(u, 0.1, 5.0)?,
            })
        }
    }

    impl<'a> Arbitrary<'a> for ArmDescription {
        fn arbitrary(u: &mut Unstructured<'a>) -> Result<Self> {
            Ok(ArmDescription {
                model: String::arbitrary(u)?,
                joints: <[JointDescription; DESCRIBED_JOINTS]>::arbitrary(u)?,
            })
        }
    }

    impl<'a> Arbitrary<'a> for ProbeDescription {
        fn arbitrary(u: &mut Unstructured<'a>) -> Result<Self> {
            Ok(ProbeDescription {
                model: String::arbitrary(u)?,
                flange_from_probe_tip: pose(u)?,
                face_length_m: number(u, 0.005, 0.1)?,
                face_width_m: number(u, 0.005, 0.05)?,
            })
        }
    }

    impl<'a> Arbitrary<'a> for AmbulanceDescription {
        fn arbitrary(u: &mut Unstructured<'a>) -> Result<Self> {
            Ok(AmbulanceDescription {
                arm: ArmDescription::arbitrary(u)?,
                probe: ProbeDescription::arbitrary(u)?,
                bed_from_robot_base: pose(u)?,
                joint_margin_rad: number(u, 0.0, 0.1)?,
                force_cap_n: number(u, 1.0, 20.0)?,
            })
        }
    }
}
