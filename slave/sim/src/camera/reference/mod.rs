//! The simulated Kinect as it was before the table-driven Kinect model and the leaner
//! rasteriser: the earlier [`Raster`] and Kinect pass ([`kinect::apply`]), byte for byte,
//! behind a [`ReferenceCamera`] that renders like the earlier [`SimCamera`] did.
//!
//! Nothing in the simulator uses it. It exists so `teleecho-slave bench camera` can
//! measure the current camera against the earlier one in the same run on the same
//! scenes (docs/benchmarks.md, "Simulated cameras").
//!
//! [`SimCamera`]: super::SimCamera

pub mod kinect;
pub mod raster;

use rand::SeedableRng;
use rand::rngs::SmallRng;
use teleecho_slave_core::perception::RgbdFrame;

pub use raster::Raster;

use super::rig::{NEAR_PLANE_M, SimCamera};
use super::scene::Scene;

/// One camera rendered the earlier way: the pose, intrinsics and model of a
/// [`SimCamera`], a `SmallRng` for its noise, and the earlier raster's buffers.
#[derive(Debug, Clone)]
pub struct ReferenceCamera {
    camera: SimCamera,
    rng: SmallRng,
    raster: Raster,
    mask: Vec<u8>,
}

impl ReferenceCamera {
    /// The earlier rendering of `camera` (its id, pose, intrinsics and model), its noise
    /// seeded by `seed` as the earlier camera seeded it.
    pub fn new(camera: &SimCamera, seed: u64) -> ReferenceCamera {
        ReferenceCamera {
            camera: camera.clone(),
            rng: SmallRng::seed_from_u64(seed),
            raster: Raster::new(),
            mask: Vec::new(),
        }
    }

    /// Renders `scene` into `frame` the earlier way, reusing its buffers.
    pub fn render_into(&mut self, scene: &Scene, capture_time_s: f64, frame: &mut RgbdFrame) {
        let intrinsics = self.camera.info.intrinsics;
        self.raster.render(
            scene,
            &self.camera.bed_from_camera,
            &intrinsics,
            NEAR_PLANE_M,
        );
        kinect::apply(
            &self.camera.model,
            &self.raster,
            scene.triangle_rgb(),
            &mut self.rng,
            &mut self.mask,
            &mut frame.depth_mm,
            &mut frame.rgb,
        );
        frame.camera_id.clone_from(&self.camera.info.id);
        frame.capture_time_s = capture_time_s;
        frame.intrinsics = intrinsics;
    }

    /// Ground truth of the last render.
    pub fn raster(&self) -> &Raster {
        &self.raster
    }
}
