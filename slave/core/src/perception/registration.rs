//! Camera-to-robot co-registration (Zhang et al. III.A): the markers' centres seen by a
//! camera, paired with their positions in the robot base frame (measured once by touching
//! each with the probe tip), give `robot_base_from_camera` by least squares (Kabsch /
//! Umeyama without scale).

use nalgebra::{Isometry3, Point3};
use teleecho_geometry::{RigidFitError, fit_rigid_weighted};
use thiserror::Error;

use super::camera::RgbdFrame;
use super::markers::{HsvWindow, find_marker};

/// One co-registration marker: its colour window and where it is in the robot base frame.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerSpec {
    /// Name used in reports and errors, e.g. `"red"`.
    pub name: String,
    /// The colour window that selects its pixels.
    pub window: HsvWindow,
    /// Its centre (the visible top face's geometric centre) in the robot base frame.
    pub centre_in_robot_base: Point3<f64>,
}

/// A solved camera pose and how well the markers agree with it.
#[derive(Debug, Clone, PartialEq)]
pub struct Registration {
    /// The camera's pose: maps camera-frame points into the robot base frame.
    pub robot_base_from_camera: Isometry3<f64>,
    /// RMS distance between the transformed marker centres and their known positions, m.
    pub residual_rms_m: f64,
    /// Largest such distance, m.
    pub residual_max_m: f64,
    /// Depth points behind each marker's centre, in the order of the specs.
    pub marker_points: Vec<usize>,
}

/// Why a camera could not be co-registered.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum RegistrationError {
    /// Fewer than three markers are configured.
    #[error("co-registration needs at least 3 markers, {0} configured")]
    TooFewMarkers(usize),
    /// A marker was not found in the camera's image (covered, out of view, wrong colour).
    #[error("camera {camera}: marker {marker} not found")]
    MarkerNotFound {
        /// The camera.
        camera: String,
        /// The marker.
        marker: String,
    },
    /// The markers are (nearly) collinear: they spread less than [`MIN_SPREAD_M`] off
    /// their line, so the rotation about it is not determined.
    #[error("markers are (nearly) collinear: the camera pose is not determined")]
    Degenerate,
    /// The fit's residual is above the acceptance bound: a marker was mislocated or moved.
    #[error("camera {camera}: marker residual {residual_mm:.1} mm exceeds {bound_mm:.1} mm")]
    ResidualTooLarge {
        /// The camera.
        camera: String,
        /// The largest residual, mm.
        residual_mm: f64,
        /// The configured bound, mm.
        bound_mm: f64,
    },
}

/// Least RMS spread of the markers off their best-fit line for a trustworthy rotation.
pub const MIN_SPREAD_M: f64 = 0.02;

/// Largest marker residual accepted by [`register_camera`] by default.
pub const DEFAULT_MAX_RESIDUAL_M: f64 = 0.010;

/// The rigid transform `to_from_from` minimising Σ |to_from_from · from_i − to_i|²
/// (Kabsch; Umeyama 1991 without scale, with the reflection correction).
pub fn fit_rigid(
    from: &[Point3<f64>],
    to: &[Point3<f64>],
) -> Result<Isometry3<f64>, RegistrationError> {
    if from.len() < 3 || from.len() != to.len() {
        return Err(RegistrationError::TooFewMarkers(from.len().min(to.len())));
    }
    let fit = fit_rigid_weighted(from, to, None).map_err(|error| match error {
        RigidFitError::TooFewPairs(n) => RegistrationError::TooFewMarkers(n),
        RigidFitError::NonFinite | RigidFitError::Degenerate => RegistrationError::Degenerate,
    })?;
    // The points must spread across a plane, not along a line: a line leaves the rotation
    // about it resting on noise.
    if fit.spread_m[1] < MIN_SPREAD_M {
        return Err(RegistrationError::Degenerate);
    }
    Ok(fit.to_from_from)
}

/// Finds every marker in `frame` and solves the camera's pose in the robot base frame.
/// Refuses a fit whose largest marker residual exceeds `max_residual_m`.
pub fn register_camera(
    frame: &RgbdFrame,
    markers: &[MarkerSpec],
    max_residual_m: f64,
) -> Result<Registration, RegistrationError> {
    if markers.len() < 3 {
        return Err(RegistrationError::TooFewMarkers(markers.len()));
    }
    let mut in_camera = Vec::with_capacity(markers.len());
    let mut marker_points = Vec::with_capacity(markers.len());
    for marker in markers {
        let obs = find_marker(frame, &marker.window).ok_or_else(|| {
            RegistrationError::MarkerNotFound {
                camera: frame.camera_id.clone(),
                marker: marker.name.clone(),
            }
        })?;
        in_camera.push(obs.centre_in_camera);
        marker_points.push(obs.points);
    }
    let in_robot: Vec<Point3<f64>> = markers.iter().map(|m| m.centre_in_robot_base).collect();
    let robot_base_from_camera = fit_rigid(&in_camera, &in_robot)?;
    let residuals: Vec<f64> = in_camera
        .iter()
        .zip(&in_robot)
        .map(|(c, r)| (robot_base_from_camera * c - r).norm())
        .collect();
    let residual_max_m = residuals.iter().copied().fold(0.0, f64::max);
    let residual_rms_m =
        (residuals.iter().map(|r| r * r).sum::<f64>() / residuals.len() as f64).sqrt();
    if residual_max_m > max_residual_m {
        return Err(RegistrationError::ResidualTooLarge {
            camera: frame.camera_id.clone(),
            residual_mm: residual_max_m * 1e3,
            bound_mm: max_residual_m * 1e3,
        });
    }
    Ok(Registration {
        robot_base_from_camera,
        residual_rms_m,
        residual_max_m,
        marker_points,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    fn sample_points() -> Vec<Point3<f64>> {
        vec![
            Point3::new(0.3, -0.4, 0.0),
            Point3::new(-0.35, -0.45, 0.01),
            Point3::new(0.0, 0.6, 0.0),
            Point3::new(0.1, 0.1, 0.2),
        ]
    }

    #[test]
    fn recovers_a_known_transform() {
        let truth = Isometry3::from_parts(
            Translation3::new(0.4, -1.1, 0.9),
            UnitQuaternion::from_euler_angles(2.1, -0.3, 0.8),
        );
        let from = sample_points();
        let to: Vec<_> = from.iter().map(|p| truth * p).collect();
        let fit = fit_rigid(&from, &to).expect("fit");
        assert!((fit.translation.vector - truth.translation.vector).norm() < 1e-9);
        assert!(fit.rotation.angle_to(&truth.rotation) < 1e-9);
        // Three points suffice.
        let fit3 = fit_rigid(&from[..3], &to[..3]).expect("fit");
        assert!(fit3.rotation.angle_to(&truth.rotation) < 1e-9);
    }

    #[test]
    fn never_returns_a_reflection() {
        // Mirror images cannot be matched by a rotation: the fit must stay a proper rotation.
        let from = sample_points();
        let to: Vec<_> = from.iter().map(|p| Point3::new(-p.x, p.y, p.z)).collect();
        let fit = fit_rigid(&from, &to).expect("fit");
        let det = fit.rotation.to_rotation_matrix().matrix().determinant();
        assert!((det - 1.0).abs() < 1e-9);
    }

    #[test]
    fn collinear_markers_are_refused() {
        let from: Vec<_> = (0..3)
            .map(|i| Point3::new(f64::from(i), 0.0, 0.0))
            .collect();
        assert_eq!(fit_rigid(&from, &from), Err(RegistrationError::Degenerate));
        assert_eq!(
            fit_rigid(&from[..2], &from[..2]),
            Err(RegistrationError::TooFewMarkers(2))
        );
    }
}
