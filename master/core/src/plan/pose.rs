//! Conversions between the wire [`Pose`] and nalgebra's [`Isometry3`] for the planner
//! (the same convention as the ambulance: translation in metres, quaternion `[x, y, z, w]`).

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use teleecho_protocol::Pose;

/// A wire pose as an isometry; the quaternion is renormalised (a zero or non-finite one
/// gives a non-finite isometry, which every planner check refuses).
pub fn isometry_from_pose(pose: &Pose) -> Isometry3<f64> {
    let [x, y, z] = pose.translation_m;
    let [qx, qy, qz, qw] = pose.rotation_xyzw;
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::new_unchecked(Quaternion::new(qw, qx, qy, qz).normalize()),
    )
}

/// An isometry as a wire pose.
pub fn pose_from_isometry(isometry: &Isometry3<f64>) -> Pose {
    let t = isometry.translation.vector;
    let q = isometry.rotation.quaternion();
    Pose {
        translation_m: [t.x, t.y, t.z],
        rotation_xyzw: [q.i, q.j, q.k, q.w],
    }
}

/// Whether every component of an isometry is finite.
pub fn is_finite(isometry: &Isometry3<f64>) -> bool {
    isometry.translation.vector.iter().all(|v| v.is_finite())
        && isometry.rotation.coords.iter().all(|v| v.is_finite())
}
