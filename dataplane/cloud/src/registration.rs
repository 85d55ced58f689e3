//! The co-registration report an ambulance answers on
//! `teleecho/<fleet>/<ambulance>/registration` (docs/wire.md): each camera's pose in the
//! robot base frame and how well the markers agree with it, as UTF-8 JSON. A console shows
//! it to the operator; a query with the parameter `redo` asks for a fresh co-registration
//! first.

use serde::{Deserialize, Serialize};

use crate::error::MetaError;
use crate::meta::{CameraPose, MAX_META_BYTES};

/// The report's wire version.
pub const REGISTRATION_REPORT_VERSION: u32 = 1;

/// One camera's co-registration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CameraRegistration {
    /// `robot_base_from_camera`.
    pub pose: CameraPose,
    /// RMS distance between the transformed marker centres and their known positions, m.
    pub residual_rms_m: f64,
    /// The largest such distance, m.
    pub residual_max_m: f64,
    /// Depth points behind each marker's centre.
    pub marker_points: Vec<u64>,
}

/// The state of an ambulance's co-registration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RegistrationReport {
    /// Wire version, [`REGISTRATION_REPORT_VERSION`].
    pub version: u32,
    /// Counts co-registration attempts since the agent started (1 = the start-up one).
    pub attempt: u64,
    /// When the attempt finished, seconds on the agent's monotonic clock.
    pub time_s: f64,
    /// Whether every camera is registered by this attempt.
    pub ok: bool,
    /// Why not, if not (the first camera that failed).
    pub error: Option<String>,
    /// The registrations in use, one per registered camera (a camera that failed keeps
    /// its previous registration, if any).
    pub cameras: Vec<CameraRegistration>,
}

impl RegistrationReport {
    /// Serialises to UTF-8 JSON.
    pub fn to_json_bytes(&self) -> Result<Vec<u8>, MetaError> {
        serde_json::to_vec(self).map_err(MetaError::Json)
    }

    /// Parses a report, refusing oversized input, other versions and invalid poses.
    pub fn from_json_bytes(bytes: &[u8]) -> Result<RegistrationReport, MetaError> {
        if bytes.len() > MAX_META_BYTES {
            return Err(MetaError::TooLarge {
                len: bytes.len(),
                max: MAX_META_BYTES,
            });
        }
        let report: RegistrationReport = serde_json::from_slice(bytes).map_err(MetaError::Json)?;
        if report.version != REGISTRATION_REPORT_VERSION {
            return Err(MetaError::UnsupportedVersion {
                version: u64::from(report.version),
                supported: REGISTRATION_REPORT_VERSION,
            });
        }
        for camera in &report.cameras {
            camera.pose.validate()?;
            for (field, value) in [
                ("residual_rms_m", camera.residual_rms_m),
                ("residual_max_m", camera.residual_max_m),
            ] {
                if !value.is_finite() {
                    return Err(MetaError::NonFinite { field });
                }
            }
        }
        if !report.time_s.is_finite() {
            return Err(MetaError::NonFinite { field: "time_s" });
        }
        Ok(report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_refusals() {
        let report = RegistrationReport {
            version: REGISTRATION_REPORT_VERSION,
            attempt: 2,
            time_s: 3.5,
            ok: true,
            error: None,
            cameras: vec![CameraRegistration {
                pose: CameraPose {
                    camera_id: "cam0".into(),
                    translation_m: [1.0, 0.0, 1.1],
                    rotation_xyzw: [0.0, 0.0, 0.0, 1.0],
                },
                residual_rms_m: 0.001,
                residual_max_m: 0.002,
                marker_points: vec![600, 200, 300],
            }],
        };
        let bytes = report.to_json_bytes().expect("serialises");
        assert_eq!(
            RegistrationReport::from_json_bytes(&bytes).expect("parses"),
            report
        );
        let mut bad = report.clone();
        bad.cameras[0].pose.rotation_xyzw = [0.0, 0.0, 0.0, 2.0];
        let bytes = bad.to_json_bytes().expect("serialises");
        assert!(RegistrationReport::from_json_bytes(&bytes).is_err());
        assert!(RegistrationReport::from_json_bytes(b"{}").is_err());
        assert!(RegistrationReport::from_json_bytes(&[0xff; 10]).is_err());
    }
}
