//! A simulated 7-DoF arm at rest at its home pose.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_3, FRAC_PI_6};

use teleecho_protocol::{PlanId, Pose, RobotMode, RobotState};

/// A 7-DoF arm (KUKA LBR iiwa 7 R800 layout) that holds its home configuration.
#[derive(Debug, Clone)]
pub struct SimArm {
    joint_positions_rad: [f64; 7],
    robot_base_from_probe_tip: Pose,
}

impl Default for SimArm {
    fn default() -> Self {
        SimArm::new()
    }
}

impl SimArm {
    /// The arm at home: elbow bent, probe 0.5 m in front of the base and 0.45 m up,
    /// pointing down (probe z axis along the robot's -z: a 180 degree turn about x).
    pub fn new() -> SimArm {
        SimArm {
            joint_positions_rad: [0.0, FRAC_PI_6, 0.0, -FRAC_PI_2, 0.0, FRAC_PI_3, 0.0],
            robot_base_from_probe_tip: Pose {
                translation_m: [0.5, 0.0, 0.45],
                rotation_xyzw: [1.0, 0.0, 0.0, 0.0],
            },
        }
    }

    /// The arm's state as a real driver reports it, stamped `measured_at_us` on the
    /// ambulance's link clock.
    pub fn state(
        &self,
        measured_at_us: u64,
        mode: RobotMode,
        active_plan: Option<PlanId>,
    ) -> RobotState {
        RobotState {
            measured_at_us,
            mode,
            robot_base_from_probe_tip: self.robot_base_from_probe_tip,
            joint_positions_rad: self.joint_positions_rad,
            joint_velocities_rad_per_s: [0.0; 7],
            active_plan,
        }
    }
}
