//! [`SimCamera`]: one simulated Kinect v1 on a stand, and the default two-camera rig.
//!
//! The default rig puts a camera on each side of the bed, 0.9 m out from the bed's centre
//! line and 1.0 m above its top, level with a point 0.2 m headwards of the torso centre,
//! looking down at 45 degrees at a point 0.1 m above the bed's centre line there: each is
//! about 1.25 m from the torso centre and sees the whole torso, the bed's full width and
//! the three markers. `cam0` stands on the patient's right (bed -x), on the robot's side,
//! so it sees the arm too and the arm occludes part of its view when it reaches over the
//! patient (intended); `cam1` on the patient's left (bed +x).

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use teleecho_slave_core::perception::{CameraInfo, Intrinsics, RgbdFrame};

use super::kinect::KinectModel;
use super::kinect_pass::KinectScratch;
use super::noise::frame_key;
use super::raster::Raster;
use super::scene::Scene;

/// Surfaces closer to the camera than this are not rendered, metres (well inside the
/// Kinect's 0.8 m minimum range, so what is clipped could never be measured).
pub const NEAR_PLANE_M: f64 = 0.05;
/// The Kinect v1's frame rate, frames per second.
pub const KINECT_RATE_HZ: f64 = 30.0;

/// Where the default cameras stand, bed frame, metres: `cam0` on the patient's right,
/// `cam1` on the left.
pub const DEFAULT_EYES_IN_BED: [[f64; 3]; 2] = [[-0.9, 0.2, 1.0], [0.9, 0.2, 1.0]];
/// What the default cameras look at, bed frame, metres: above the bed's centre line,
/// 0.2 m headwards of the torso centre (so the head-end markers are in view).
pub const DEFAULT_TARGET_IN_BED: [f64; 3] = [0.0, 0.2, 0.1];

/// The camera pose that puts the optical centre at `eye` and the optical axis through
/// `target`, with the image's "up" (-y, OpenCV axes: x right, y down, z forward) as close
/// to `up` as possible; all in the frame the result maps into (e.g. the bed).
///
/// Degenerate input falls back rather than failing: if `target` is (almost) at `eye` the
/// camera looks along -z of that frame, and if `up` is (almost) along the optical axis
/// the frame's +y serves as up (or +x if that is along the axis too).
pub fn look_at(eye: &Point3<f64>, target: &Point3<f64>, up: &Vector3<f64>) -> Isometry3<f64> {
    let forward = (target - eye)
        .try_normalize(1e-9)
        .unwrap_or_else(|| -Vector3::z());
    let right = [*up, Vector3::y(), Vector3::x()]
        .iter()
        .find_map(|u| forward.cross(u).try_normalize(1e-6))
        .unwrap_or_else(Vector3::x);
    let down = forward.cross(&right);
    let rotation = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[right, down, forward]));
    Isometry3::from_parts(
        Translation3::from(eye.coords),
        UnitQuaternion::from_rotation_matrix(&rotation),
    )
}

/// The default rig's camera poses, `[bed_from_camera0, bed_from_camera1]` (see the module
/// docs).
pub fn default_bed_from_cameras() -> [Isometry3<f64>; 2] {
    let target = Point3::from(DEFAULT_TARGET_IN_BED);
    DEFAULT_EYES_IN_BED.map(|eye| look_at(&Point3::from(eye), &target, &Vector3::z()))
}

/// One simulated RGB-D camera: a Kinect v1 with its pose, depth model and noise seed, and
/// the render buffers and tables it reuses from frame to frame. The `n`-th frame it
/// renders draws its noise from `(seed, n)` only (see [`super::noise`]).
#[derive(Debug, Clone)]
pub struct SimCamera {
    /// Static facts (id, intrinsics, rate, range) as a real driver reports them.
    pub info: CameraInfo,
    /// Where the camera is: maps camera-frame points into the bed frame.
    pub bed_from_camera: Isometry3<f64>,
    /// How true depth becomes a reading; its range is the one that applies (keep
    /// `info`'s range equal to it, as [`SimCamera::new`] does).
    pub model: KinectModel,
    /// Seed of the noise; frame `n`'s random bits are keyed by `(seed, n)`.
    seed: u64,
    /// Frames rendered so far.
    frames: u64,
    raster: Raster,
    scratch: KinectScratch,
}

impl SimCamera {
    /// A Kinect v1 (640x480, [`Intrinsics::kinect_v1`], 30 Hz) called `id` at
    /// `bed_from_camera` with depth model `model`, its noise seeded by `seed`.
    pub fn new(id: &str, bed_from_camera: Isometry3<f64>, model: KinectModel, seed: u64) -> Self {
        SimCamera {
            info: CameraInfo {
                id: id.to_owned(),
                intrinsics: Intrinsics::kinect_v1(),
                rate_hz: KINECT_RATE_HZ,
                min_depth_m: model.min_depth_m,
                max_depth_m: model.max_depth_m,
            },
            bed_from_camera,
            model,
            seed,
            frames: 0,
            raster: Raster::new(),
            scratch: KinectScratch::new(),
        }
    }

    /// Renders `scene` (bed frame) into a new frame stamped `capture_time_s`.
    pub fn render(&mut self, scene: &Scene, capture_time_s: f64) -> RgbdFrame {
        let mut frame = RgbdFrame {
            camera_id: String::new(),
            capture_time_s,
            intrinsics: self.info.intrinsics,
            depth_mm: Vec::new(),
            rgb: Vec::new(),
        };
        self.render_into(scene, capture_time_s, &mut frame);
        frame
    }

    /// [`SimCamera::render`] into an existing frame, reusing its buffers.
    pub fn render_into(&mut self, scene: &Scene, capture_time_s: f64, frame: &mut RgbdFrame) {
        let intrinsics = self.info.intrinsics;
        self.raster
            .render(scene, &self.bed_from_camera, &intrinsics, NEAR_PLANE_M);
        self.model.apply(
            &self.raster,
            scene.triangle_rgb(),
            frame_key(self.seed, self.frames),
            &mut self.scratch,
            &mut frame.depth_mm,
            &mut frame.rgb,
        );
        self.frames += 1;
        frame.camera_id.clone_from(&self.info.id);
        frame.capture_time_s = capture_time_s;
        frame.intrinsics = intrinsics;
    }

    /// Ground truth of the last render: true depth, triangle ids and incidence per pixel.
    pub fn raster(&self) -> &Raster {
        &self.raster
    }
}

/// The default rig (see the module docs): `cam0` and `cam1`, Kinect v1 models, noise seeded
/// from `seed` (differently per camera).
pub fn default_rig(seed: u64) -> [SimCamera; 2] {
    let [pose0, pose1] = default_bed_from_cameras();
    [
        SimCamera::new("cam0", pose0, KinectModel::kinect_v1(), seed),
        SimCamera::new(
            "cam1",
            pose1,
            KinectModel::kinect_v1(),
            seed ^ 0x9e37_79b9_7f4a_7c15,
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn look_at_uses_opencv_axes() {
        let eye = Point3::new(1.0, 2.0, 3.0);
        let bed_from_camera = look_at(&eye, &Point3::new(1.0, 5.0, 3.0), &Vector3::z());
        // Looking along bed +y with z up: x right is bed +x, y down is bed -z.
        let r = bed_from_camera.rotation;
        assert!((r * Vector3::z() - Vector3::y()).norm() < 1e-12);
        assert!((r * Vector3::x() - Vector3::x()).norm() < 1e-12);
        assert!((r * Vector3::y() + Vector3::z()).norm() < 1e-12);
        assert!((bed_from_camera * Point3::origin() - eye).norm() < 1e-12);
        // Degenerate inputs still give a rotation.
        let down = look_at(&eye, &eye, &Vector3::z());
        assert!((down.rotation * Vector3::z() + Vector3::z()).norm() < 1e-12);
        let straight_down = look_at(&eye, &Point3::new(1.0, 2.0, 0.0), &Vector3::z());
        assert!((straight_down.rotation * Vector3::z() + Vector3::z()).norm() < 1e-12);
    }

    #[test]
    fn default_cameras_stand_either_side_facing_the_torso() {
        let [c0, c1] = default_bed_from_cameras();
        let torso = Point3::new(0.0, 0.0, 0.15);
        for (c, side) in [(c0, -1.0), (c1, 1.0)] {
            let eye = c * Point3::origin();
            assert!(eye.x * side > 0.8 && (eye.z - 1.0).abs() < 1e-12);
            let d = (torso - eye).norm();
            assert!((1.2..1.4).contains(&d), "{d}");
            let in_camera = c.inverse() * torso;
            let (u, v) = Intrinsics::kinect_v1()
                .project(&in_camera)
                .unwrap_or((-1.0, -1.0));
            assert!((100.0..540.0).contains(&u) && (100.0..380.0).contains(&v));
        }
    }
}
