//! The simulated ambulance's two Kinects rendering one patient into the streamed cloud, as
//! the agent's pipeline does (true camera poses, the agent's region of interest, 10 mm
//! voxels), without the agent: for fit tests and benchmarks that hold a fit against the
//! body's truth.

use nalgebra::{Isometry3, Vector3};
use teleecho_body::{BodyMesh, Breathing};
use teleecho_cloud::DracoParams;
use teleecho_slave_core::perception::{Cloud, CropBox, VoxelGrid, VoxelOrder, deproject_cropped};
use teleecho_slave_sim::camera::{KinectModel, Scene, SimCamera, default_bed_from_cameras};
use teleecho_slave_sim::{SimPatient, SimRobot, SimRobotConfig};

/// The stream's voxel size at the agent's default settings, metres.
const DEFAULT_VOXEL_M: f64 = 0.010;

/// The simulated ambulance's cameras rendering one world into streamed clouds.
pub struct Rig {
    /// The patient (ground truth).
    pub patient: SimPatient,
    /// The arm at home (an occluder in camera 1's view).
    pub robot: SimRobot,
    /// `robot_base_from_bed`.
    pub robot_base_from_bed: Isometry3<f64>,
    cameras: Vec<SimCamera>,
    crop: CropBox,
    voxels: VoxelGrid,
    merged: Cloud,
    out: Cloud,
    voxel_m: f64,
    precision_m: Option<f64>,
}

impl Rig {
    /// `body_in_bed` breathing as `breathing` on the bed, the arm at home, the default
    /// rig's two Kinects (noise seed `seed`).
    pub fn new(body_in_bed: BodyMesh, breathing: Breathing, seed: u64) -> Rig {
        let patient = SimPatient::new(body_in_bed, breathing).unwrap();
        let robot = SimRobot::new(SimRobotConfig::default());
        let robot_base_from_bed = robot.bed_from_robot_base().inverse();
        let cameras = default_bed_from_cameras()
            .iter()
            .enumerate()
            .map(|(i, pose)| {
                SimCamera::new(
                    &format!("cam{i}"),
                    *pose,
                    KinectModel::default(),
                    seed + i as u64,
                )
            })
            .collect();
        // The agent's region of interest (slave/agent sim_cameras.rs CloudOptions).
        let crop = CropBox {
            robot_base_from_box: robot_base_from_bed * Isometry3::translation(0.0, 0.2, 0.215),
            half_extent_m: Vector3::new(0.4, 0.55, 0.2),
        };
        Rig {
            patient,
            robot,
            robot_base_from_bed,
            cameras,
            crop,
            voxels: VoxelGrid::new(),
            merged: Cloud::default(),
            out: Cloud::default(),
            voxel_m: DEFAULT_VOXEL_M,
            precision_m: None,
        }
    }

    /// Streams at other settings: `voxel_m` voxels and, with `precision_m`, the positions
    /// as the console decodes them after the Draco codec quantised them to that precision
    /// (what the agent sends under a tighter uplink budget).
    pub fn with_stream_settings(mut self, voxel_m: f64, precision_m: Option<f64>) -> Rig {
        self.voxel_m = voxel_m;
        self.precision_m = precision_m;
        self
    }

    /// The cloud at `t_s` (robot base frame, metres): both cameras, cropped, 10 mm voxels
    /// (or the settings of [`Rig::with_stream_settings`]).
    pub fn cloud(&mut self, t_s: f64) -> Vec<[f32; 3]> {
        let mut scene = Scene::ambulance(&self.patient.surface_at(t_s), None);
        scene.add_arm(
            self.robot.arm(),
            &self.robot.bed_from_robot_base(),
            &self.robot.arm_sample().joint_positions_rad,
        );
        self.merged.clear();
        for camera in &mut self.cameras {
            let frame = camera.render(&scene, t_s);
            let robot_base_from_camera = self.robot_base_from_bed * camera.bed_from_camera;
            let k = KinectModel::default();
            deproject_cropped(
                &frame,
                &robot_base_from_camera,
                &self.crop,
                (k.min_depth_m, k.max_depth_m),
                &mut self.merged,
            )
            .unwrap();
        }
        self.voxels
            .downsample(
                &self.merged,
                self.voxel_m,
                VoxelOrder::default(),
                &mut self.out,
            )
            .unwrap();
        match self.precision_m {
            None => self.out.points_m.clone(),
            Some(precision_m) => {
                let params = DracoParams {
                    precision_m,
                    colour: false,
                    ..DracoParams::default()
                };
                let encoded = teleecho_cloud::encode(&self.out.points_m, None, &params).unwrap();
                teleecho_cloud::decode(&encoded.bytes).unwrap().points_m
            }
        }
    }

    /// The true skin at `t_s`, bed frame.
    pub fn surface_in_bed(&self, t_s: f64) -> BodyMesh {
        self.patient.surface_at(t_s)
    }
}
