//! [`CloudSettings`]: how the agent turns its cameras into the streamed point cloud (region
//! of interest, voxel size, point order, Draco settings), and the pipeline over a
//! [`CameraRig`] with them.

use std::time::Instant;

use nalgebra::Isometry3;
use teleecho_cloud::DracoParams;
use teleecho_slave_core::CameraRig;
use teleecho_slave_core::perception::registration::DEFAULT_MAX_RESIDUAL_M;
use teleecho_slave_core::perception::{CameraDriver, CropBox, VoxelOrder};

use crate::budget::BudgetConfig;
use crate::data_plane::PublishedBytes;
use crate::perception::{Perception, PerceptionSettings};
use crate::threaded_camera::ThreadedCamera;
use crate::uplink::{UplinkBudget, UplinkError, UplinkGovernor};

/// Default voxel edge: about one point in ten of the region survives on the default scene
/// (9.6 %, as Zhang et al. downsample), which also keeps the stream under 5 Mbit/s at a
/// 1 mm quantisation step (measured: docs/benchmarks.md, "Point-cloud stream").
pub const DEFAULT_VOXEL_M: f64 = 0.010;

/// How the cloud stream is set up.
#[derive(Debug, Clone, PartialEq)]
pub struct CloudSettings {
    /// Voxel edge for downsampling, metres.
    pub voxel_m: f64,
    /// The order the downsampled points are sent in.
    pub order: VoxelOrder,
    /// Draco settings (quantisation step, speeds, colour).
    pub codec: DracoParams,
    /// The region of interest in the bed frame: centre, metres.
    pub roi_centre_in_bed_m: [f64; 3],
    /// The region of interest: half its size along the bed's axes, metres.
    pub roi_half_extent_m: [f64; 3],
    /// The uplink budget the stream adapts to (its voxel, step and region coarsen from
    /// the settings above, which are the finest it sends); `None`: fixed settings.
    pub budget: Option<BudgetConfig>,
}

impl Default for CloudSettings {
    /// The torso region of the bed, 10 mm voxels sent row by row, 1 mm Draco quantisation
    /// with the sequential coder, no colour, held to the default uplink budget (6 Mbit/s
    /// for cloud, video and telemetry together).
    fn default() -> CloudSettings {
        CloudSettings {
            voxel_m: DEFAULT_VOXEL_M,
            order: Default::default(),
            codec: DracoParams {
                colour: false,
                ..DracoParams::default()
            },
            // From 15 mm above the bed top (the bed and the markers are not the patient) to
            // 0.415 m; across the bed's width; from the upper thighs (y = -0.35 m, so the
            // groin, the torso's lower edge, is in the cloud) to above the shoulders.
            roi_centre_in_bed_m: [0.0, 0.2, 0.215],
            roi_half_extent_m: [0.4, 0.55, 0.2],
            budget: Some(BudgetConfig::default()),
        }
    }
}

impl CloudSettings {
    /// The budget's run-time handle and the governor that holds the stream to it, starting
    /// at `now_s` (`None` with fixed settings). `telemetry` counts the telemetry bytes
    /// that share the uplink.
    pub fn governor(
        &self,
        telemetry: Option<PublishedBytes>,
        now_s: f64,
    ) -> Result<Option<(UplinkBudget, UplinkGovernor)>, UplinkError> {
        let Some(config) = &self.budget else {
            return Ok(None);
        };
        let handle = UplinkBudget::new(config.budget_bit_per_s)?;
        let governor = UplinkGovernor::new(
            config,
            self.voxel_m,
            self.codec.precision_m,
            handle.clone(),
            telemetry,
            now_s,
        )?;
        Ok(Some((handle, governor)))
    }

    /// The region of interest as a crop box in the robot base frame.
    pub fn crop(&self, robot_base_from_bed: &Isometry3<f64>) -> CropBox {
        let [cx, cy, cz] = self.roi_centre_in_bed_m;
        CropBox {
            robot_base_from_box: robot_base_from_bed * Isometry3::translation(cx, cy, cz),
            half_extent_m: self.roi_half_extent_m.into(),
        }
    }

    /// The pipeline over `rig` for an arm standing at `bed_from_robot_base`: each
    /// free-running camera read on its own thread (always the newest frame), the rig's
    /// markers, this region of interest. Fails only if a camera thread cannot be started.
    pub fn perception(
        &self,
        rig: CameraRig,
        bed_from_robot_base: &Isometry3<f64>,
        epoch: Instant,
    ) -> std::io::Result<Perception> {
        let CameraRig {
            cameras,
            markers,
            free_running,
        } = rig;
        let cameras = cameras
            .into_iter()
            .map(|driver| {
                if free_running {
                    ThreadedCamera::spawn(driver)
                        .map(|threaded| Box::new(threaded) as Box<dyn CameraDriver>)
                } else {
                    Ok(driver)
                }
            })
            .collect::<std::io::Result<_>>()?;
        let settings = PerceptionSettings {
            crop: self.crop(&bed_from_robot_base.inverse()),
            voxel_m: self.voxel_m,
            order: self.order,
            codec: self.codec,
            markers,
            max_residual_m: DEFAULT_MAX_RESIDUAL_M,
        };
        Ok(Perception::new(cameras, settings, epoch))
    }
}
