//! Conversions between the wire [`Pose`] and nalgebra's [`Isometry3`]: one convention for
//! the ambulance and the console (translation in metres, quaternion `[x, y, z, w]`).

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use teleecho_protocol::Pose;

/// A wire pose as an isometry. The quaternion is renormalised (the protocol validates it
/// as unit; rounding must not accumulate); a zero or non-finite one gives a non-finite
/// isometry, which every check downstream refuses.
pub fn isometry_from_pose(pose: &Pose) -> Isometry3<f64> {
    let [x, y, z] = pose.translation_m;
    let [qx, qy, qz, qw] = pose.rotation_xyzw;
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_quaternion(Quaternion::new(qw, qx, qy, qz)),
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pose_survives_the_round_trip_and_a_zero_quaternion_is_not_finite() {
        let pose = Pose {
            translation_m: [0.1, -0.2, 0.3],
            rotation_xyzw: [0.0, 0.0, 2.0_f64.sqrt() / 2.0, 2.0_f64.sqrt() / 2.0],
        };
        let back = pose_from_isometry(&isometry_from_pose(&pose));
        for (a, b) in back.translation_m.iter().zip(&pose.translation_m) {
            assert!((a - b).abs() < 1e-12);
        }
        for (a, b) in back.rotation_xyzw.iter().zip(&pose.rotation_xyzw) {
            assert!((a - b).abs() < 1e-12);
        }
        let zero = Pose {
            translation_m: [0.0; 3],
            rotation_xyzw: [0.0; 4],
        };
        let bad = isometry_from_pose(&zero);
        assert!(!bad.rotation.coords.iter().all(|v| v.is_finite()));
    }
}
