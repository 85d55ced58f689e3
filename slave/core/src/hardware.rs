//! [`Hardware`]: the ambulance's devices as the agent runs them, behind the traits a real
//! driver implements. The agent's program builds it at one place (its `main.rs`): from
//! real drivers, or from the simulator's with `--sim`. The agent itself never knows which.

use std::time::Instant;

use teleecho_robot_model::RobotModel;

use crate::perception::{CameraDriver, MarkerSpec};
use crate::robot::RobotDriver;
use crate::robot::surface::SurfaceView;

/// Everything the agent drives, and what is known about where it stands.
pub struct Hardware {
    /// The arm's controller with its force/torque sensor.
    pub robot: Box<dyn RobotDriver + Send>,
    /// The arm, its probe and its mount on the bed, as installed: the robot loop moves
    /// with these kinematics and the consoles receive them in `HelloAck`.
    pub model: RobotModel,
    /// The patient's surface as the ambulance knows it (robot base frame), which the
    /// robot loop keeps its clearance from in free motion and checks plans against.
    /// `None`: no surface known, and only the plans' own clearances and the limits hold.
    pub patient_surface: Option<SurfaceView>,
    /// The cameras that watch the patient, if any.
    pub cameras: Option<CameraRig>,
    /// The instant the drivers' timestamps count from (a frame's `capture_time_s` is
    /// seconds since it); the agent's clock starts there too.
    pub epoch: Instant,
}

/// The RGB-D cameras and what their co-registration with the robot needs.
pub struct CameraRig {
    /// One driver per camera.
    pub cameras: Vec<Box<dyn CameraDriver>>,
    /// The co-registration markers, with their positions in the robot base frame (as
    /// touching each with the probe tip measures them).
    pub markers: Vec<MarkerSpec>,
    /// Whether each camera delivers frames on its own clock, as hardware does (the agent
    /// then reads each on its own thread and always takes the newest frame); `false` for
    /// drivers that render on demand (the simulator in virtual time, in tests).
    pub free_running: bool,
}

impl std::fmt::Debug for Hardware {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Hardware")
            .field("model", &self.model)
            .field("patient_surface", &self.patient_surface.is_some())
            .field("cameras", &self.cameras.as_ref().map(|r| r.cameras.len()))
            .finish_non_exhaustive()
    }
}
