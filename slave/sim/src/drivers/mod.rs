//! The simulated ambulance as the agent's [`Hardware`]: the arm and its F/T sensor as a
//! [`RobotDriver`](teleecho_slave_core::robot::RobotDriver), the two Kinects as
//! [`CameraDriver`]s with the markers at their measured positions, and the arm, probe and
//! mount as a [`RobotModel`]. The agent's program builds it with `--sim`; loopback and the
//! tests build it too. Time comes in as a [`Clock`], so the drivers read no clock of their
//! own choosing.

mod cameras;
mod robot;

use std::sync::Arc;
use std::time::Instant;

use nalgebra::Isometry3;
use teleecho_robot_model::{ProbeModel, RobotModel, iiwa};
use teleecho_slave_core::perception::CameraDriver;
use teleecho_slave_core::{CameraRig, Hardware};

pub use cameras::{SimCameraDriver, SimCameraWorld, sim_marker_specs};
pub use robot::RealTimeSim;

use crate::camera::{KinectModel, SimCamera, default_bed_from_cameras, rig::KINECT_RATE_HZ};
use crate::{SimPatient, World, WorldError, WorldOptions};

/// Where the simulated drivers read the time (the agent passes its one clock).
pub type Clock = fn() -> Instant;

/// How the simulated cameras run.
#[derive(Debug, Clone, PartialEq)]
pub struct SimCameraOptions {
    /// Seed of the cameras' noise (camera `i` uses `seed + i`).
    pub seed: u64,
    /// Camera poses in the bed frame (`bed_from_camera`), one per camera.
    pub bed_from_cameras: Vec<Isometry3<f64>>,
    /// Capture on the wall clock at the cameras' rate (the agent), or back to back in
    /// virtual time (tests, benchmarks).
    pub real_time: bool,
}

impl Default for SimCameraOptions {
    /// Two Kinects either side of the bed, noise seed 7, in real time.
    fn default() -> Self {
        SimCameraOptions {
            seed: 7,
            bed_from_cameras: default_bed_from_cameras().to_vec(),
            real_time: true,
        }
    }
}

/// The simulated ambulance: its hardware, and the patient it simulates (the ground truth
/// a loopback exam or a test holds the console's results against).
pub struct SimAmbulance {
    /// The drivers, for the agent.
    pub hardware: Hardware,
    /// The simulated patient.
    pub patient: Arc<SimPatient>,
    /// The world the simulated cameras share, if they run (for the render times the
    /// benchmarks report).
    pub camera_world: Option<Arc<SimCameraWorld>>,
}

impl SimAmbulance {
    /// Builds the world of `world` and its drivers; with `cameras`, the camera rig too.
    /// `epoch` is the agent's clock zero (frame `n` is captured at `epoch + n / 30 Hz`).
    pub fn build(
        world: &WorldOptions,
        cameras: Option<&SimCameraOptions>,
        clock: Clock,
        epoch: Instant,
    ) -> Result<SimAmbulance, WorldError> {
        let World {
            robot,
            view,
            patient,
        } = World::build(world)?;
        let bed_from_robot_base = robot.bed_from_robot_base();
        let arm = *robot.arm();
        let probe = ProbeModel {
            face_length_m: 2.0 * robot.config().probe_half_width_m,
            ..ProbeModel::linear(arm.flange_from_probe_tip)
        };
        let model = RobotModel::new(
            iiwa::MODEL_NAME,
            arm,
            probe,
            bed_from_robot_base,
            teleecho_robot_model::description::DEFAULT_FORCE_CAP_N,
        );
        let (rig, camera_world) = match cameras {
            Some(options) => {
                let (rig, world) = camera_rig(Arc::clone(&patient), &robot, options, clock, epoch);
                (Some(rig), Some(world))
            }
            None => (None, None),
        };
        Ok(SimAmbulance {
            hardware: Hardware {
                robot: Box::new(RealTimeSim::new(robot, clock, camera_world.clone())),
                model,
                patient_surface: Some(view),
                cameras: rig,
                epoch,
            },
            patient,
            camera_world,
        })
    }
}

/// The two Kinects watching `patient` with the arm as `robot` stands, and the world they
/// share with the arm's driver.
fn camera_rig(
    patient: Arc<SimPatient>,
    robot: &crate::SimRobot,
    options: &SimCameraOptions,
    clock: Clock,
    epoch: Instant,
) -> (CameraRig, Arc<SimCameraWorld>) {
    let bed_from_robot_base = robot.bed_from_robot_base();
    let world = SimCameraWorld::new(
        patient,
        *robot.arm(),
        bed_from_robot_base,
        robot.arm_sample().joint_positions_rad,
        epoch,
        clock,
        KINECT_RATE_HZ,
        options.real_time,
    );
    let cameras = options
        .bed_from_cameras
        .iter()
        .enumerate()
        .map(|(i, bed_from_camera)| {
            let camera = SimCamera::new(
                &format!("cam{i}"),
                *bed_from_camera,
                KinectModel::default(),
                options.seed.wrapping_add(i as u64),
            );
            Box::new(SimCameraDriver::new(camera, Arc::clone(&world))) as Box<dyn CameraDriver>
        })
        .collect();
    let rig = CameraRig {
        cameras,
        markers: sim_marker_specs(&bed_from_robot_base.inverse()),
        free_running: options.real_time,
    };
    (rig, world)
}
