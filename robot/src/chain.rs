//! A 7-joint serial arm as a Denavit–Hartenberg chain: the table, the limits, and one
//! configuration's joint frames (forward kinematics and the geometric Jacobian).

use nalgebra::{Matrix3, SMatrix, Vector3};

use crate::JOINTS;

/// The probe tip's geometric Jacobian in the robot base frame: rows 0..3 map joint rates
/// (rad/s) to the tip's linear velocity (m/s), rows 3..6 to its angular velocity (rad/s).
pub type ProbeTipJacobian = SMatrix<f64, 6, JOINTS>;

/// Below this a DH row's `sin alpha` or `cos alpha` computed from an angle counts as exactly
/// 0 (and one within it of ±1 as ±1), so a table given as angles (the wire form) keeps the
/// exact zero terms of one given as sines and cosines.
const TRIG_SNAP: f64 = 1e-12;

/// One row of a standard Denavit–Hartenberg table for a revolute joint,
/// `T_i = Rz(q_i) · Tz(d_i) · Tx(a_i) · Rx(alpha_i)`. `alpha` is kept as its cosine and sine
/// so the zero terms are exact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DhJoint {
    /// Offset along the previous z axis, metres.
    pub d_m: f64,
    /// Length along the new x axis, metres.
    pub a_m: f64,
    /// `sin alpha`, the twist about the new x axis.
    pub sin_alpha: f64,
    /// `cos alpha`.
    pub cos_alpha: f64,
}

impl DhJoint {
    /// A row with `a = 0` from `d` and `alpha`'s sine and cosine (exact table entries).
    pub const fn revolute(d_m: f64, sin_alpha: f64, cos_alpha: f64) -> DhJoint {
        DhJoint {
            d_m,
            a_m: 0.0,
            sin_alpha,
            cos_alpha,
        }
    }

    /// A row from `d`, `a` and the twist angle `alpha` (radians), as the wire carries it.
    pub fn from_angle(d_m: f64, a_m: f64, alpha_rad: f64) -> DhJoint {
        let snap = |v: f64| {
            if v.abs() < TRIG_SNAP {
                0.0
            } else if (v.abs() - 1.0).abs() < TRIG_SNAP {
                v.signum()
            } else {
                v
            }
        };
        let (sin, cos) = alpha_rad.sin_cos();
        DhJoint {
            d_m,
            a_m,
            sin_alpha: snap(sin),
            cos_alpha: snap(cos),
        }
    }

    /// The twist angle, radians.
    pub fn alpha_rad(&self) -> f64 {
        self.sin_alpha.atan2(self.cos_alpha)
    }
}

/// A 7-joint serial arm: its Denavit–Hartenberg table, joint limits and joint speeds.
/// Every joint's range is symmetric about 0 (`±joint_limits_rad[i]`), as on the iiwa.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmKinematics {
    /// The DH table, base (A1) to flange (A7).
    pub joints: [DhJoint; JOINTS],
    /// Joint position limits, radians: joint `i` moves within `±joint_limits_rad[i]`.
    pub joint_limits_rad: [f64; JOINTS],
    /// Maximum joint speeds, rad/s.
    pub max_joint_velocities_rad_per_s: [f64; JOINTS],
}

impl Default for ArmKinematics {
    /// The KUKA LBR iiwa 7 R800.
    fn default() -> Self {
        ArmKinematics::iiwa7()
    }
}

/// The joint frames of one configuration, in the robot base frame.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Chain {
    /// `axes[i]`: the axis of joint `i` (DH `z_{i}` of the frame before it), unit vector.
    pub(crate) axes: [Vector3<f64>; JOINTS],
    /// `origins[i]`: a point on the axis of joint `i`, metres.
    pub(crate) origins: [Vector3<f64>; JOINTS],
    /// Rotation of the flange frame.
    pub(crate) flange_rotation: Matrix3<f64>,
    /// Origin of the flange frame, metres.
    pub(crate) flange_position_m: Vector3<f64>,
}

impl Chain {
    /// Runs the DH chain of `kinematics` for `q`.
    pub(crate) fn new(kinematics: &ArmKinematics, q: &[f64; JOINTS]) -> Self {
        let mut rotation = Matrix3::identity();
        let mut position_m = Vector3::zeros();
        let mut axes = [Vector3::zeros(); JOINTS];
        let mut origins = [Vector3::zeros(); JOINTS];
        for (joint, (row, angle)) in kinematics.joints.iter().zip(q).enumerate() {
            let z: Vector3<f64> = rotation.column(2).into_owned();
            axes[joint] = z;
            origins[joint] = position_m;
            position_m += z * row.d_m;
            let (s, c) = angle.sin_cos();
            // Rz(q) · Rx(alpha).
            let local = Matrix3::new(
                c,
                -s * row.cos_alpha,
                s * row.sin_alpha,
                s,
                c * row.cos_alpha,
                -c * row.sin_alpha,
                0.0,
                row.sin_alpha,
                row.cos_alpha,
            );
            rotation *= local;
            if row.a_m != 0.0 {
                // Tx(a) along the new x axis (Rx(alpha) leaves x where Rz(q) put it).
                position_m += rotation.column(0) * row.a_m;
            }
        }
        Chain {
            axes,
            origins,
            flange_rotation: rotation,
            flange_position_m: position_m,
        }
    }

    /// The geometric Jacobian of the point `tip_m` (base frame) rigidly attached to the
    /// flange.
    pub(crate) fn jacobian(&self, tip_m: &Vector3<f64>) -> ProbeTipJacobian {
        let mut jacobian = ProbeTipJacobian::zeros();
        for (joint, (axis, origin)) in self.axes.iter().zip(&self.origins).enumerate() {
            let linear = axis.cross(&(tip_m - origin));
            jacobian.fixed_view_mut::<3, 1>(0, joint).copy_from(&linear);
            jacobian.fixed_view_mut::<3, 1>(3, joint).copy_from(axis);
        }
        jacobian
    }
}
