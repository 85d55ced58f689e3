//! The simulated arm in real time: a [`RobotDriver`] that integrates the wall-clock time
//! since the previous command, so the simulated arm keeps pace with the clock even when
//! the loop runs late (as a real arm would, moving on its last command meanwhile).

use std::sync::Arc;
use std::time::Instant;

use teleecho_slave_core::robot::{CartesianCommand, DriverError, RobotDriver, RobotReading};

use super::Clock;
use super::cameras::SimCameraWorld;
use crate::SimRobot;

/// See the module docs.
pub struct RealTimeSim {
    robot: SimRobot,
    clock: Clock,
    last_command: Option<Instant>,
    /// The simulated cameras' world, told where the arm is after every command.
    cameras: Option<Arc<SimCameraWorld>>,
}

impl RealTimeSim {
    /// Wraps `robot`, reading time from `clock`; after every command the arm's joints go
    /// to `cameras` (so the arm occludes the cameras where it is).
    pub fn new(robot: SimRobot, clock: Clock, cameras: Option<Arc<SimCameraWorld>>) -> Self {
        RealTimeSim {
            robot,
            clock,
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
        let now = (self.clock)();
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
