//! What the network side knows of the robot: the loop's latest arm sample and the slave's
//! own view of the patient, so proposals and approvals are checked as the loop will check
//! them before it moves.

use std::sync::Arc;

use super::driver::ArmSample;
use super::limits::RobotLimits;
use super::surface::SurfaceView;
use teleecho_robot_model::Arm;

/// A snapshot of the robot side for plan checks outside the loop.
#[derive(Debug, Clone)]
pub struct RobotView {
    /// The arm's kinematics and tool.
    pub arm: Arm,
    /// The loop's limits.
    pub limits: RobotLimits,
    /// The latest measured arm state.
    pub sample: ArmSample,
    /// The slave's own view of the patient surface, if it has one.
    pub surface: Option<Arc<SurfaceView>>,
}
