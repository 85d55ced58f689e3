//! Ambulance-side perception, sans-IO: RGB-D frames in, a registered, cropped, downsampled
//! point cloud in the robot base frame out (Zhang et al. sections II.A-B, III.A).
//!
//! - [`camera`]: the driver trait a real Kinect or RealSense driver implements.
//! - [`markers`] and [`registration`]: co-registration of each camera to the robot.
//! - [`cloud`]: deprojection, crop, merge and voxel downsampling.

pub mod camera;
pub mod cloud;
pub mod markers;
pub mod registration;

pub use camera::{CameraDriver, CameraError, CameraInfo, Intrinsics, RgbdFrame};
pub use cloud::{Cloud, CloudError, CropBox, VoxelGrid, VoxelOrder, deproject_cropped};
pub use markers::{HsvWindow, MarkerObservation, find_marker};
pub use registration::{MarkerSpec, Registration, RegistrationError, fit_rigid, register_camera};
