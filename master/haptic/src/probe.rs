//! The probe pose a snapped surface point gives.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

use crate::SurfacePoint;

/// The probe pose a surface point gives: tip on the point, the probe's z axis along the
/// INWARD normal (into the patient), the probe's x axis as close as possible to `x_hint`
/// (projected onto the tangent plane; any perpendicular if the hint is parallel to the
/// normal, zero or not finite).
///
/// This is the landing goal handed to the planner: the probe presses along its z axis and
/// the operator's hint keeps the image plane's orientation.
pub fn probe_pose_at(point: &SurfacePoint, x_hint: &Vector3<f64>) -> Isometry3<f64> {
    let z = -point.outward_normal.into_inner();
    let projected = x_hint - z * x_hint.dot(&z);
    let x = if projected.iter().all(|c| c.is_finite()) {
        projected.try_normalize(1e-9 * x_hint.norm().max(f64::MIN_POSITIVE))
    } else {
        None
    }
    .unwrap_or_else(|| any_perpendicular(&z));
    let y = z.cross(&x);
    let rotation = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    Isometry3::from_parts(
        Translation3::from(point.point_m.coords),
        UnitQuaternion::from_rotation_matrix(&rotation),
    )
}

/// A unit vector perpendicular to the unit vector `z`, built from the world axis least
/// aligned with it.
fn any_perpendicular(z: &Vector3<f64>) -> Vector3<f64> {
    let abs = z.abs();
    let axis = if abs.x <= abs.y && abs.x <= abs.z {
        Vector3::x()
    } else if abs.y <= abs.z {
        Vector3::y()
    } else {
        Vector3::z()
    };
    let perpendicular = axis - z * axis.dot(z);
    perpendicular.normalize()
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;
    use nalgebra::{Point3, Unit};

    fn point(normal: Vector3<f64>) -> SurfacePoint {
        SurfacePoint {
            point_m: Point3::new(0.1, 0.2, 0.3),
            outward_normal: Unit::new_normalize(normal),
            distance_m: 0.0,
        }
    }

    fn assert_orthonormal(pose: &Isometry3<f64>) {
        let m = pose.rotation.to_rotation_matrix().into_inner();
        assert!((m.transpose() * m - Matrix3::identity()).norm() < 1e-9);
        assert!((m.determinant() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn z_is_inward_and_x_follows_the_hint() {
        let p = point(Vector3::new(0.0, 1.0, 1.0));
        let pose = probe_pose_at(&p, &Vector3::new(1.0, 0.3, 0.0));
        assert_orthonormal(&pose);
        let z = pose.rotation * Vector3::z();
        let x = pose.rotation * Vector3::x();
        assert!((z + p.outward_normal.into_inner()).norm() < 1e-9);
        // The hint projected onto the tangent plane, normalised.
        let hint = Vector3::new(1.0, 0.3, 0.0);
        let expected = (hint - z * hint.dot(&z)).normalize();
        assert!((x - expected).norm() < 1e-9);
        assert_eq!(pose.translation.vector, p.point_m.coords);
    }

    #[test]
    fn parallel_zero_or_nan_hint_falls_back_to_a_perpendicular() {
        let p = point(Vector3::z());
        for hint in [
            Vector3::z(),
            -Vector3::z() * 3.0,
            Vector3::zeros(),
            Vector3::new(f64::NAN, 0.0, 0.0),
        ] {
            let pose = probe_pose_at(&p, &hint);
            assert_orthonormal(&pose);
            let z = pose.rotation * Vector3::z();
            let x = pose.rotation * Vector3::x();
            assert!((z + Vector3::z()).norm() < 1e-9);
            assert!(x.dot(&z).abs() < 1e-9);
        }
    }
}
