//! Simulated RGB-D cameras: two Kinect v1 watching the patient, rendered by rasterisation.
//!
//! A [`Scene`] holds the ambulance's contents as coloured triangles in the bed frame (the
//! bed, the floor, the patient's breathing surface, the three co-registration markers and
//! the arm); a [`SimCamera`] renders it with a z-buffer [`Raster`] and turns the true depth
//! into Kinect v1 readings with a [`KinectModel`] (noise, disparity quantisation, range,
//! dropouts, projector shadow), delivering the same [`RgbdFrame`] a real driver does.
//!
//! [`RgbdFrame`]: teleecho_slave_core::perception::RgbdFrame

pub mod arm_geometry;
pub mod kinect;
pub mod kinect_pass;
pub mod markers;
pub mod noise;
pub mod raster;
pub mod reference;
pub mod rig;
pub mod scene;

#[cfg(test)]
mod tests;

pub use arm_geometry::link_points_in_robot_base;
pub use kinect::{
    AxialNoise, ColourModel, DisparityQuantisation, EdgeDropout, GrazingDropout, KinectModel,
    ProjectorShadow,
};
pub use kinect_pass::KinectScratch;
pub use markers::{Marker, default_markers};
pub use raster::{NO_SURFACE, Raster};
pub use rig::{SimCamera, default_bed_from_cameras, default_rig, look_at};
pub use scene::{Bed, Rgb, Scene, ScenePart};

use crate::robot::SimRobot;
use teleecho_body::BodyMesh;

/// Height of the ambulance floor in the bed frame, metres (a stretcher's top stands about
/// 0.9 m above it).
pub const AMBULANCE_FLOOR_Z_M: f64 = -0.9;
/// Half the side of the simulated floor square, metres.
const FLOOR_HALF_EXTENT_M: f64 = 3.0;

impl Scene {
    /// The simulated ambulance as the cameras see it: the default bed, the floor, the
    /// patient's surface (e.g. [`crate::SimPatient::surface_at`]), the
    /// [`default_markers`] and, if given, the arm at its current joint angles where it
    /// stands.
    pub fn ambulance(surface_in_bed: &BodyMesh, robot: Option<&SimRobot>) -> Scene {
        let mut scene = Scene::ambulance_fixtures();
        scene.add_body(surface_in_bed);
        if let Some(robot) = robot {
            scene.add_arm(
                robot.arm(),
                &robot.bed_from_robot_base(),
                &robot.arm_sample().joint_positions_rad,
            );
        }
        scene
    }

    /// What [`Scene::ambulance`] holds before the patient and the arm: the floor, the
    /// default bed and the [`default_markers`]. The camera drivers build it once and add
    /// the breathing patient and the arm per frame.
    pub fn ambulance_fixtures() -> Scene {
        let mut scene = Scene::new();
        scene.add_floor(AMBULANCE_FLOOR_Z_M, FLOOR_HALF_EXTENT_M);
        scene.add_bed(&Bed::default());
        scene.add_markers(&default_markers());
        scene
    }
}
