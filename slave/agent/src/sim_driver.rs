//! The simulator in real time: a [`RobotDriver`] that integrates the wall-clock time since
//! the previous command, so the simulated arm keeps pace with the clock even when the loop
//! runs late (as a real arm would, moving on its last command meanwhile).

use std::sync::Arc;
use std::time::Instant;

use crate::sim_cameras::SimCameraWorld;

use teleecho_link::clock;
use teleecho_slave_core::robot::{CartesianCommand, DriverError, RobotDriver, RobotReading};
use teleecho_slave_sim::SimRobot;

/// See the module docs.
pub(crate) struct RealTimeSim {
    robot: SimRobot,
    last_command: Option<Instant>,
    /// The simulated cameras' world, told where the arm is after every command.
    cameras: Option<Arc<SimCameraWorld>>,
}

impl RealTimeSim {
    /// Wraps `robot`.
    pub(crate) fn new(robot: SimRobot, cameras: Option<Arc<SimCameraWorld>>) -> RealTimeSim {
        RealTimeSim {
            robot,
            last_command: None,
            cameras,
        }
    }
}

impl RobotDriver for RealTimeSim {
    fn read(&mut self) -> Result<RobotReading, DriverError> {
        self.robot.read()
    }

    fn command(&mut self, command: &CartesianCommand) -> Result<(), DriverError> {
        let now = clock::now();
        let elapsed_s = self
            .last_command
            .map_or(0.0, |last| (now - last).as_secs_f64());
        self.last_command = Some(now);
        let result = self.robot.command_for(command, elapsed_s);
        if let Some(cameras) = &self.cameras {
            cameras.set_joints(&self.robot.arm_sample().joint_positions_rad);
        }
        result
    }
}
