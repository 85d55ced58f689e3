//! The simulated cameras as [`CameraDriver`]s: in real time they free-run at the camera
//! rate on the agent's clock, like a real Kinect; in virtual time they render frame after
//! frame on demand. Both cameras of one rig share a [`SimCameraWorld`]: the patient
//! (breathing), and the arm's joint angles as the robot loop last left them, so the arm
//! occludes the cameras where it really is.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use teleecho_robot_model::{Arm, JOINTS};
use teleecho_slave_core::perception::markers::hsv_from_rgb;
use teleecho_slave_core::perception::{
    CameraDriver, CameraError, CameraInfo, HsvWindow, MarkerSpec, RgbdFrame,
};

use super::Clock;
use crate::SimPatient;
use crate::camera::{Scene, SimCamera, default_markers};

/// What the simulated cameras see, shared by every camera of the rig and the robot loop.
pub struct SimCameraWorld {
    patient: Arc<SimPatient>,
    arm: Arm,
    bed_from_robot_base: nalgebra::Isometry3<f64>,
    joints_rad: Mutex<[f64; JOINTS]>,
    /// The scene of the latest frame index, built once for all cameras.
    scene: Mutex<Option<(u64, Arc<Scene>)>>,
    /// The patient at rest on the bed with the ambulance's fixtures, built once.
    template: BreathingScene,
    epoch: Instant,
    clock: Clock,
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
    /// time, for tests and benchmarks), frame `n` still stamped `n / rate_hz`. Time is read
    /// from `clock`.
    #[allow(clippy::too_many_arguments, reason = "each is one fact about the rig")]
    pub fn new(
        patient: Arc<SimPatient>,
        arm: Arm,
        bed_from_robot_base: nalgebra::Isometry3<f64>,
        joints_rad: [f64; JOINTS],
        epoch: Instant,
        clock: Clock,
        rate_hz: f64,
        real_time: bool,
    ) -> Arc<SimCameraWorld> {
        Arc::new(SimCameraWorld {
            template: BreathingScene::new(&patient),
            patient,
            arm,
            bed_from_robot_base,
            joints_rad: Mutex::new(joints_rad),
            scene: Mutex::new(None),
            epoch,
            clock,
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
        let mut scene = self.template.at(&self.patient, time_s);
        scene.add_arm(&self.arm, &self.bed_from_robot_base, &joints);
        let scene = Arc::new(scene);
        *cache = Some((index, Arc::clone(&scene)));
        scene
    }
}

/// The ambulance's scene with the patient at rest, and how far each of the patient's
/// vertices rises at full inhalation: per frame, the scene is this one with the body's
/// vertices raised by the breathing phase times their peak, the same vertices
/// [`SimPatient::surface_at`] gives (its displacement is the phase times a fixed spatial
/// profile), without rebuilding the body mesh and the fixtures.
struct BreathingScene {
    scene: Scene,
    /// The body's first vertex in `scene`.
    body_first: usize,
    /// Each body vertex's rise at full inhalation (`+z`), metres; empty if it does not
    /// breathe.
    peak_dz_m: Vec<f64>,
}

impl BreathingScene {
    fn new(patient: &SimPatient) -> BreathingScene {
        let mut scene = Scene::ambulance_fixtures();
        let body_first = scene.vertices_in_bed().len();
        scene.add_body(patient.mesh());
        let peak_dz_m = match patient.landmarks() {
            Some(landmarks) => patient
                .mesh()
                .vertices_m
                .iter()
                .map(|v| patient.breathing().peak_displacement_m(landmarks, v).z)
                .collect(),
            None => Vec::new(),
        };
        BreathingScene {
            scene,
            body_first,
            peak_dz_m,
        }
    }

    /// The scene at `time_s`, without the arm.
    fn at(&self, patient: &SimPatient, time_s: f64) -> Scene {
        let mut scene = self.scene.clone();
        let phase = patient.breathing().phase(time_s);
        if phase != 0.0 {
            let body = scene.vertices_in_bed_mut().iter_mut().skip(self.body_first);
            for (v, &peak) in body.zip(&self.peak_dz_m) {
                v.z += phase * peak;
            }
        }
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
            let now_s = ((self.world.clock)() - self.world.epoch).as_secs_f64();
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
        let start = (self.world.clock)();
        let scene = self.world.scene_for(index, time_s);
        let frame = self.camera.render(&scene, time_s);
        let spent_ns = u64::try_from(((self.world.clock)() - start).as_nanos()).unwrap_or(u64::MAX);
        self.world.render_ns.fetch_add(spent_ns, Ordering::Relaxed);
        Ok(frame)
    }
}

/// The simulated ambulance's markers as the pipeline knows them: each one's colour window
/// (around its paint's hue) and its position in the robot base frame, as touching it with
/// the probe tip would measure.
pub fn sim_marker_specs(robot_base_from_bed: &nalgebra::Isometry3<f64>) -> Vec<MarkerSpec> {
    default_markers()
        .iter()
        .map(|m| MarkerSpec {
            name: m.name.clone(),
            window: HsvWindow::around(hsv_from_rgb(m.rgb).0),
            centre_in_robot_base: robot_base_from_bed * m.centre_in_bed,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{World, WorldOptions};

    #[test]
    fn the_breathing_scene_is_the_ambulance_with_the_patient_of_that_time() {
        let world = World::build(&WorldOptions::default()).expect("default world");
        let template = BreathingScene::new(&world.patient);
        assert!(!template.peak_dz_m.is_empty());
        let period_s = world.patient.breathing().period_s();
        let mut moved = 0.0f64;
        for t_s in [0.0, 0.3 * period_s, 0.55 * period_s, 2.1 * period_s] {
            let expected = Scene::ambulance(&world.patient.surface_at(t_s), None);
            let got = template.at(&world.patient, t_s);
            assert_eq!(got, expected, "at {t_s} s");
            let rest = &template.scene.vertices_in_bed()[template.body_first..];
            let now = &got.vertices_in_bed()[template.body_first..];
            for (a, b) in rest.iter().zip(now) {
                moved = moved.max(b.z - a.z);
            }
        }
        // The belly rises by its amplitude (1.5 cm by default) near full inhalation.
        assert!(moved > 0.01, "largest rise {moved} m");
    }
}
