//! The wire-pose conversions (shared with the console, `teleecho_geometry`) and the small
//! pose arithmetic the controller needs.

use nalgebra::{Isometry3, Vector3};
pub use teleecho_geometry::{isometry_from_pose, pose_from_isometry};

/// The probe axis (the pose's z axis) in the parent frame.
pub fn probe_axis(pose: &Isometry3<f64>) -> Vector3<f64> {
    pose.rotation * Vector3::z()
}

/// Translation and rotation distance between two poses: metres and radians.
pub fn pose_error(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    let translation_m = (a.translation.vector - b.translation.vector).norm();
    let rotation_rad = a.rotation.angle_to(&b.rotation);
    (translation_m, rotation_rad)
}

/// `pose` moved by `distance_m` along its own probe axis (positive: into the patient).
pub fn along_axis(pose: &Isometry3<f64>, distance_m: f64) -> Isometry3<f64> {
    let mut moved = *pose;
    moved.translation.vector += probe_axis(pose) * distance_m;
    moved
}

#[cfg(test)]
mod tests {
    use super::*;
    use teleecho_protocol::Pose;

    #[test]
    fn wire_round_trip_keeps_the_pose() {
        let pose = Pose {
            translation_m: [0.1, -0.2, 0.3],
            rotation_xyzw: [1.0, 0.0, 0.0, 0.0],
        };
        let back = pose_from_isometry(&isometry_from_pose(&pose));
        for (a, b) in back.translation_m.iter().zip(pose.translation_m.iter()) {
            assert!((a - b).abs() < 1e-12);
        }
        // A 180 degree turn about x points the probe axis down.
        let axis = probe_axis(&isometry_from_pose(&pose));
        assert!((axis - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-12);
    }
}
