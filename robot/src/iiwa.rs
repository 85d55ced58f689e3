//! The KUKA LBR iiwa 7 R800: the arm the ambulance carries by default.
//!
//! Standard Denavit–Hartenberg parameters, `T_i = Rz(q_i) · Tz(d_i) · Tx(a_i) · Rx(alpha_i)`,
//! with every `a_i = 0` and `z0` pointing up out of the robot's base:
//!
//! | joint | `d_i` (m)          | `alpha_i` |
//! |-------|--------------------|-----------|
//! | A1    | `d_bs` = 0.340     | −π/2      |
//! | A2    | 0                  | +π/2      |
//! | A3    | `d_se` = 0.400     | +π/2      |
//! | A4    | 0                  | −π/2      |
//! | A5    | `d_ew` = 0.400     | −π/2      |
//! | A6    | 0                  | +π/2      |
//! | A7    | `d_wf` = 0.126     | 0         |
//!
//! The `alpha` signs are the ones that reproduce the robot's own joint directions (at the zero
//! pose A1, A3, A5 and A7 turn about the base's +z, A2 and A6 about +y and A4 about −y), so
//! the angles here are the angles the robot controller reports. At `q = 0` the arm stands
//! straight up, the flange at `(0, 0, 1.266)` with its axes aligned with the base's.

use crate::JOINTS;
use crate::chain::{ArmKinematics, DhJoint};

/// Degrees to radians, usable in constants.
const DEG: f64 = std::f64::consts::PI / 180.0;

/// Base to shoulder (A1 foot to the A2 axis), metres.
///
/// Source: KUKA LBR iiwa 7 R800 data sheet (dimensions drawing).
pub const D_BS_M: f64 = 0.340;
/// Shoulder (A2 axis) to elbow (A4 axis), metres.
///
/// Source: KUKA LBR iiwa 7 R800 data sheet (dimensions drawing).
pub const D_SE_M: f64 = 0.400;
/// Elbow (A4 axis) to wrist (A6 axis), metres.
///
/// Source: KUKA LBR iiwa 7 R800 data sheet (dimensions drawing).
pub const D_EW_M: f64 = 0.400;
/// Wrist (A6 axis) to the media flange face, metres.
///
/// Source: KUKA LBR iiwa 7 R800 data sheet (dimensions drawing).
pub const D_WF_M: f64 = 0.126;

/// Joint position limits, radians: joint `i` may move within `±JOINT_LIMITS_RAD[i]`
/// (±170°, ±120°, ±170°, ±120°, ±170°, ±120°, ±175°, A1 to A7).
///
/// Source: KUKA LBR iiwa 7 R800 data sheet / specification, "range of motion". The ranges
/// are symmetric, so the middle of every range is 0.
pub const JOINT_LIMITS_RAD: [f64; JOINTS] = [
    170.0 * DEG,
    120.0 * DEG,
    170.0 * DEG,
    120.0 * DEG,
    170.0 * DEG,
    120.0 * DEG,
    175.0 * DEG,
];

/// Maximum joint speeds, rad/s (98, 98, 100, 130, 140, 180, 180 °/s, A1 to A7).
///
/// Source: KUKA LBR iiwa 7 R800 data sheet / specification, "speed with rated payload".
pub const MAX_JOINT_VELOCITIES_RAD_PER_S: [f64; JOINTS] = [
    98.0 * DEG,
    98.0 * DEG,
    100.0 * DEG,
    130.0 * DEG,
    140.0 * DEG,
    180.0 * DEG,
    180.0 * DEG,
];

/// The name the description gives this arm.
pub const MODEL_NAME: &str = "KUKA LBR iiwa 7 R800";

/// The iiwa 7 R800's Denavit–Hartenberg table (see the module docs).
const DH: [DhJoint; JOINTS] = [
    DhJoint::revolute(D_BS_M, -1.0, 0.0), // A1: alpha = -pi/2
    DhJoint::revolute(0.0, 1.0, 0.0),     // A2: alpha = +pi/2
    DhJoint::revolute(D_SE_M, 1.0, 0.0),  // A3: alpha = +pi/2
    DhJoint::revolute(0.0, -1.0, 0.0),    // A4: alpha = -pi/2
    DhJoint::revolute(D_EW_M, -1.0, 0.0), // A5: alpha = -pi/2
    DhJoint::revolute(0.0, 1.0, 0.0),     // A6: alpha = +pi/2
    DhJoint::revolute(D_WF_M, 0.0, 1.0),  // A7: alpha = 0
];

impl ArmKinematics {
    /// The KUKA LBR iiwa 7 R800 (see the module docs).
    pub const fn iiwa7() -> ArmKinematics {
        ArmKinematics {
            joints: DH,
            joint_limits_rad: JOINT_LIMITS_RAD,
            max_joint_velocities_rad_per_s: MAX_JOINT_VELOCITIES_RAD_PER_S,
        }
    }
}
