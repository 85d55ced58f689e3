//! The robot and the probe as both sides of TeleEcho must agree on them: the ambulance's
//! robot loop moves the arm with these kinematics and checks every plan with them, and the
//! console plans with the same description, which the ambulance sends in its `HelloAck`
//! ([`teleecho_protocol::AmbulanceDescription`]) instead of each side compiling in its own.
//!
//! - [`ArmKinematics`]: a 7-joint serial arm by its Denavit–Hartenberg table, joint limits
//!   and joint speeds; [`iiwa`] holds the KUKA LBR iiwa 7 R800's data-sheet numbers.
//! - [`Arm`]: the kinematics with the probe's tool transform and the margin kept from the
//!   joint limits: forward kinematics, the probe tip's Jacobian, and an inverse kinematics
//!   that keeps every joint inside its limits ([`Arm::solve_probe_tip`]).
//! - [`probe`]: the probe the arm holds (tool transform, face).
//! - [`description`]: the wire form and its checks.
//!
//! Pure `nalgebra` in `f64`, no allocation in the kinematics, no I/O and no clock: the
//! 1 kHz robot loop and the simulator call it every tick. Frames and names follow
//! docs/frames.md; lengths are metres and angles radians.

mod arm;
mod chain;
pub mod description;
pub mod iiwa;
mod ik;
pub mod probe;

#[cfg(test)]
mod tests;

pub use arm::{Arm, DEFAULT_JOINT_MARGIN_RAD};
pub use chain::{ArmKinematics, DhJoint, ProbeTipJacobian};
pub use description::{DescriptionError, RobotModel};
pub use ik::{
    IK_MAX_ITERATIONS, IK_POSITION_TOLERANCE_M, IK_ROTATION_TOLERANCE_RAD, IkError, IkSolution,
};
pub use probe::{ProbeModel, default_probe_tool};

/// Joints of the arms TeleEcho drives (the KUKA LBR iiwa family: seven revolute joints).
pub const JOINTS: usize = 7;
