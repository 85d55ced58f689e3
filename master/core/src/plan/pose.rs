//! Wire [`teleecho_protocol::Pose`] and nalgebra's [`Isometry3`] for the planner: the
//! conversions are the ones the ambulance uses (`teleecho_geometry`), plus a finiteness
//! check.

use nalgebra::Isometry3;
pub use teleecho_geometry::{isometry_from_pose, pose_from_isometry};

/// Whether every component of an isometry is finite.
pub fn is_finite(isometry: &Isometry3<f64>) -> bool {
    isometry.translation.vector.iter().all(|v| v.is_finite())
        && isometry.rotation.coords.iter().all(|v| v.is_finite())
}
