//! The simulated cameras in real time: [`CameraDriver`]s that free-run at the camera rate
//! on the agent's clock, like a real Kinect. Both cameras of one rig share a
//! [`SimCameraWorld`]: the patient (breathing), and the arm's joint angles as the robot
//! loop last left them, so the arm occludes the cameras where it really is.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use teleecho_link::clock;
use teleecho_slave_core::perception::{CameraDriver, CameraError, CameraInfo, RgbdFrame};
use teleecho_slave_core::robot::driver::JOINTS;
use teleecho_slave_core::robot::kinematics::Arm;
use teleecho_slave_sim::SimPatient;
use teleecho_slave_sim::camera::{Scene, SimCamera};

/// What the simulated cameras see, shared by every camera of the rig and the robot loop.
pub struct SimCameraWorld {
    patient: Arc<SimPatient>,
    arm: Arm,
    bed_from_robot_base: nalgebra::Isometry3<f64>,
    joints_rad: Mutex<[f64; JOINTS]>,
    /// The scene of the latest frame index, built once for all cameras.
    scene: Mutex<Option<(u64, Arc<Scene>)>>,
    epoch: Instant,
    rate_hz: f64,
    /// Frames are captured on the wall clock (true) or back to back in virtual time.
    real_time: bool,
    /// Time spent rendering since [`take_render_s`](Self::take_render_s) was last called,
    /// nanoseconds, all cameras (for the benchmark's per-stage figures).
    render_ns: AtomicU64,
}

impl SimCameraWorld {
    /// A world around `patient` with the arm standing at `bed_from_robot_base`, at joint
    /// angles `joints_rad` until the robot loop reports others. Frame `n` is captured at
    /// `epoch + n / rate_hz`; with `real_time` false, frames come back to back (virtual
    /// time, for tests and benchmarks), frame `n` still stamped `n / rate_hz`.
    pub fn new(
        patient: Arc<SimPatient>,
        arm: Arm,
        bed_from_robot_base: nalgebra::Isometry3<f64>,
        joints_rad: [f64; JOINTS],
        epoch: Instant,
        rate_hz: f64,
        real_time: bool,
    ) -> Arc<SimCameraWorld> {
        Arc::new(SimCameraWorld {
            patient,
            arm,
            bed_from_robot_base,
            joints_rad: Mutex::new(joints_rad),
            scene: Mutex::new(None),
            epoch,
            rate_hz: rate_hz.max(1e-3),
            real_time,
            render_ns: AtomicU64::new(0),
        })
    }

    /// Records the arm's joint angles; called by the robot loop's driver. Never blocks: if
    /// a camera is reading them right now, this update is skipped (the next comes 1 ms later).
    pub fn set_joints(&self, joints_rad: &[f64; JOINTS]) {
        if let Ok(mut joints) = self.joints_rad.try_lock() {
            *joints = *joints_rad;
        }
    }

    /// Seconds the cameras spent building scenes and rendering since the last call.
    pub fn take_render_s(&self) -> f64 {
        self.render_ns.swap(0, Ordering::Relaxed) as f64 * 1e-9
    }

    fn scene_for(&self, index: u64, time_s: f64) -> Arc<Scene> {
        let mut cache = self.scene.lock().unwrap_or_else(|p| p.into_inner());
        if let Some((cached, scene)) = cache.as_ref()
            && *cached == index
        {
            return Arc::clone(scene);
        }
        let joints = *self.joints_rad.lock().unwrap_or_else(|p| p.into_inner());
        let mut scene = Scene::ambulance(&self.patient.surface_at(time_s), None);
        scene.add_arm(&self.arm, &self.bed_from_robot_base, &joints);
        let scene = Arc::new(scene);
        *cache = Some((index, Arc::clone(&scene)));
        scene
    }
}

/// One simulated camera of a rig.
pub struct SimCameraDriver {
    camera: SimCamera,
    world: Arc<SimCameraWorld>,
    next_index: u64,
}

impl SimCameraDriver {
    /// Drives `camera` in `world`.
    pub fn new(camera: SimCamera, world: Arc<SimCameraWorld>) -> SimCameraDriver {
        SimCameraDriver {
            camera,
            world,
            next_index: 0,
        }
    }
}

impl CameraDriver for SimCameraDriver {
    fn info(&self) -> CameraInfo {
        self.camera.info.clone()
    }

    /// Waits for the next frame boundary and renders it. A caller that fell behind gets
    /// the newest boundary, not a backlog, as a free-running camera would deliver.
    fn capture(&mut self) -> Result<RgbdFrame, CameraError> {
        let period_s = 1.0 / self.world.rate_hz;
        let index = if self.world.real_time {
            let now_s = (clock::now() - self.world.epoch).as_secs_f64();
            let newest = (now_s / period_s).floor() as u64;
            let index = self.next_index.max(newest);
            let time_s = index as f64 * period_s;
            if time_s > now_s {
                std::thread::sleep(Duration::from_secs_f64(time_s - now_s));
            }
            index
        } else {
            self.next_index
        };
        let time_s = index as f64 * period_s;
        self.next_index = index + 1;
        let start = clock::now();
        let scene = self.world.scene_for(index, time_s);
        let frame = self.camera.render(&scene, time_s);
        let spent_ns = u64::try_from((clock::now() - start).as_nanos()).unwrap_or(u64::MAX);
        self.world.render_ns.fetch_add(spent_ns, Ordering::Relaxed);
        Ok(frame)
    }
}

/// How the simulated ambulance's cloud stream is set up.
#[derive(Debug, Clone, PartialEq)]
pub struct CloudOptions {
    /// Voxel edge for downsampling, metres.
    pub voxel_m: f64,
    /// The order the downsampled points are sent in.
    pub order: teleecho_slave_core::perception::VoxelOrder,
    /// Draco settings (quantisation step, speeds, colour).
    pub codec: teleecho_cloud::DracoParams,
    /// The region of interest in the bed frame: centre, metres.
    pub roi_centre_in_bed_m: [f64; 3],
    /// The region of interest: half its size along the bed's axes, metres.
    pub roi_half_extent_m: [f64; 3],
    /// Seed of the cameras' noise.
    pub seed: u64,
    /// Camera poses in the bed frame (`bed_from_camera`), one per camera.
    pub bed_from_cameras: Vec<nalgebra::Isometry3<f64>>,
    /// Capture on the wall clock at the cameras' rate (the agent), or back to back in
    /// virtual time (tests, benchmarks).
    pub real_time: bool,
}

/// Default voxel edge: about one point in ten of the region survives on the default scene
/// (9.6 %, as seed 003 downsamples), which also keeps the stream under 5 Mbit/s at a 1 mm
/// quantisation step (measured: docs/benchmarks.md, "Point-cloud stream").
pub const DEFAULT_VOXEL_M: f64 = 0.010;

impl Default for CloudOptions {
    /// Two Kinects either side of the bed, the torso region of the bed, 10 mm voxels sent
    /// row by row, 1 mm Draco quantisation with the sequential coder, no colour.
    fn default() -> CloudOptions {
        CloudOptions {
            voxel_m: DEFAULT_VOXEL_M,
            order: Default::default(),
            codec: teleecho_cloud::DracoParams {
                colour: false,
                ..teleecho_cloud::DracoParams::default()
            },
            // From 15 mm above the bed top (the bed and the markers are not the patient) to
            // 0.415 m; across the bed's width; from the upper thighs (y = -0.35 m, so the
            // groin, the torso's lower edge, is in the cloud) to above the shoulders.
            roi_centre_in_bed_m: [0.0, 0.2, 0.215],
            roi_half_extent_m: [0.4, 0.55, 0.2],
            seed: 7,
            bed_from_cameras: teleecho_slave_sim::camera::default_bed_from_cameras().to_vec(),
            real_time: true,
        }
    }
}

/// [`sim_perception`] for the default simulated ambulance, in virtual time: frames come
/// back to back, rendered as fast as the machine goes. For tests and benchmarks.
pub fn virtual_perception(
    world: &teleecho_slave_sim::World,
    options: &CloudOptions,
) -> std::io::Result<crate::perception::Perception> {
    let options = CloudOptions {
        real_time: false,
        ..options.clone()
    };
    sim_perception(
        Arc::clone(&world.patient),
        *world.robot.arm(),
        world.robot.bed_from_robot_base(),
        world.robot.arm_sample().joint_positions_rad,
        &options,
        clock::now(),
    )
    .map(|(perception, _)| perception)
}

/// The simulated ambulance's markers as the pipeline knows them: each one's colour window
/// (around its paint's hue) and its position in the robot base frame, as touching it with
/// the probe tip would measure.
pub fn sim_marker_specs(
    robot_base_from_bed: &nalgebra::Isometry3<f64>,
) -> Vec<teleecho_slave_core::perception::MarkerSpec> {
    use teleecho_slave_core::perception::markers::hsv_from_rgb;
    use teleecho_slave_core::perception::{HsvWindow, MarkerSpec};
    teleecho_slave_sim::camera::default_markers()
        .iter()
        .map(|m| MarkerSpec {
            name: m.name.clone(),
            window: HsvWindow::around(hsv_from_rgb(m.rgb).0),
            centre_in_robot_base: robot_base_from_bed * m.centre_in_bed,
        })
        .collect()
}

impl CloudOptions {
    /// The region of interest as a crop box in the robot base frame.
    pub fn crop(
        &self,
        robot_base_from_bed: &nalgebra::Isometry3<f64>,
    ) -> teleecho_slave_core::perception::CropBox {
        let [cx, cy, cz] = self.roi_centre_in_bed_m;
        teleecho_slave_core::perception::CropBox {
            robot_base_from_box: robot_base_from_bed * nalgebra::Isometry3::translation(cx, cy, cz),
            half_extent_m: self.roi_half_extent_m.into(),
        }
    }
}

/// Builds the perception pipeline over the simulated rig: the cameras, the markers at their
/// positions in the robot base frame (as measured by touching each with the probe), and the
/// region of interest. Returns the shared world the robot loop keeps current. Fails only
/// if a camera thread cannot be started.
pub fn sim_perception(
    patient: Arc<SimPatient>,
    arm: Arm,
    bed_from_robot_base: nalgebra::Isometry3<f64>,
    joints_rad: [f64; JOINTS],
    options: &CloudOptions,
    epoch: Instant,
) -> std::io::Result<(crate::perception::Perception, Arc<SimCameraWorld>)> {
    use teleecho_slave_sim::camera::KinectModel;

    let world = SimCameraWorld::new(
        patient,
        arm,
        bed_from_robot_base,
        joints_rad,
        epoch,
        teleecho_slave_sim::camera::rig::KINECT_RATE_HZ,
        options.real_time,
    );
    let cameras: Vec<Box<dyn CameraDriver>> = options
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
            let driver: Box<dyn CameraDriver> =
                Box::new(SimCameraDriver::new(camera, Arc::clone(&world)));
            // In real time each camera free-runs on its own thread, as hardware does; in
            // virtual time frames are rendered on demand, deterministically.
            if options.real_time {
                crate::threaded_camera::ThreadedCamera::spawn(driver)
                    .map(|threaded| Box::new(threaded) as Box<dyn CameraDriver>)
            } else {
                Ok(driver)
            }
        })
        .collect::<std::io::Result<_>>()?;
    let robot_base_from_bed = bed_from_robot_base.inverse();
    let markers = sim_marker_specs(&robot_base_from_bed);
    let crop = options.crop(&robot_base_from_bed);
    let settings = crate::perception::PerceptionSettings {
        crop,
        voxel_m: options.voxel_m,
        order: options.order,
        codec: options.codec,
        markers,
        max_residual_m: teleecho_slave_core::perception::registration::DEFAULT_MAX_RESIDUAL_M,
    };
    Ok((
        crate::perception::Perception::new(cameras, settings, epoch),
        world,
    ))
}
