//! Per-frame metadata, carried as the zenoh sample's attachment in UTF-8 JSON.
//!
//! Wire format (version 1), one JSON object; unknown fields are ignored so that fields can
//! be added within version 1, anything else changes `version`:
//!
//! ```json
//! {"version":1, "sequence":42, "capture_time_s":12.5,
//!  "capture_time_unix_ns":1699999999990000000, "publish_time_unix_ns":1700000000000000000,
//!  "camera_ids":["front"],
//!  "robot_base_from_camera":[{"camera_id":"front","translation_m":[0.1,0.0,0.5],
//!                             "rotation_xyzw":[0.0,0.0,0.0,1.0]}],
//!  "codec":{"name":"draco","quantisation_bits":11,"step_m":0.00098,"encode_speed":10,
//!           "decode_speed":10,"point_count":30000,"has_colour":true},
//!  "frame":"robot_base"}
//! ```
//!
//! `capture_time_s` is the agent's monotonic clock (seconds since an arbitrary origin, only
//! differences mean anything); `capture_time_unix_ns` is the same instant on the wall clock
//! (so a receiver on a synchronised clock measures capture-to-display latency) and
//! `publish_time_unix_ns` is wall-clock time at publication.
//! Every camera in `camera_ids` has exactly one pose `robot_base_from_camera`, which maps
//! points in that camera's frame into `robot_base` (rotation as a unit quaternion, x y z w).
//!
//! Two optional sections were added within version 1, `quality` (points, voxel, precision,
//! region) and `budget` (the uplink budget's state): see [`CloudQuality`] and
//! [`UplinkBudgetMeta`]. They are left out when absent and ignored by older readers.

use serde::{Deserialize, Serialize};

use crate::codec::EncodedCloud;
use crate::error::MetaError;
use crate::params::{MAX_POINTS, MAX_QUANTISATION_BITS, MIN_QUANTISATION_BITS};
use crate::quality::{CloudQuality, UplinkBudgetMeta};

/// The metadata version this build writes and reads.
pub const FRAME_META_VERSION: u32 = 1;
/// Largest attachment [`FrameMeta::from_json_bytes`] parses.
pub const MAX_META_BYTES: usize = 64 * 1024;
/// Most cameras one frame may list.
pub const MAX_CAMERAS: usize = 16;
const MAX_CAMERA_ID_LEN: usize = 64;
/// Allowed deviation of a rotation quaternion's norm from 1.
const UNIT_NORM_TOLERANCE: f64 = 1e-6;

/// Metadata of one published cloud frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameMeta {
    /// Frame counter, incremented per published frame.
    pub sequence: u64,
    /// Capture time on the agent's monotonic clock, seconds.
    pub capture_time_s: f64,
    /// The capture instant on the wall clock, nanoseconds since the Unix epoch.
    pub capture_time_unix_ns: u64,
    /// Wall-clock publication time, nanoseconds since the Unix epoch.
    pub publish_time_unix_ns: u64,
    /// Cameras that contributed to the cloud.
    pub camera_ids: Vec<String>,
    /// Pose of each camera in the robot base frame.
    pub robot_base_from_camera: Vec<CameraPose>,
    /// How the payload is encoded.
    pub codec: CodecMeta,
    /// Frame the points are expressed in.
    pub frame: CloudFrame,
    /// What the cloud is worth (points, voxel, precision, region); absent from older
    /// agents.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub quality: Option<CloudQuality>,
    /// The uplink budget's state; absent when the agent holds none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub budget: Option<UplinkBudgetMeta>,
}

/// `robot_base_from_camera` for one camera: `p_in_base = R * p_in_camera + t`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CameraPose {
    /// The camera this pose belongs to.
    pub camera_id: String,
    /// Camera origin in the robot base frame, metres.
    pub translation_m: [f64; 3],
    /// Rotation as a unit quaternion `[x, y, z, w]`.
    pub rotation_xyzw: [f64; 4],
}

/// The payload's encoding.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CodecMeta {
    /// The codec; only Draco for now.
    pub name: CodecName,
    /// Position quantisation bits.
    pub quantisation_bits: u32,
    /// Quantisation step, metres.
    pub step_m: f64,
    /// Draco encode speed (10: sequential, order kept).
    pub encode_speed: u8,
    /// Draco decode speed.
    pub decode_speed: u8,
    /// Points in the payload.
    pub point_count: u64,
    /// Whether the payload has per-point colours.
    pub has_colour: bool,
}

impl CodecMeta {
    /// The codec section describing an encoded cloud.
    pub fn from_encoded(cloud: &EncodedCloud) -> Self {
        Self {
            name: CodecName::Draco,
            quantisation_bits: cloud.quantisation_bits,
            step_m: cloud.step_m,
            encode_speed: cloud.encode_speed,
            decode_speed: cloud.decode_speed,
            point_count: cloud.point_count as u64,
            has_colour: cloud.has_colour,
        }
    }
}

/// Codec names on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum CodecName {
    /// A Draco point-cloud bitstream (`"draco"`).
    #[serde(rename = "draco")]
    Draco,
}

/// Frames a cloud may be expressed in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum CloudFrame {
    /// The robot's base frame (`"robot_base"`), see docs/frames.md.
    #[serde(rename = "robot_base")]
    RobotBase,
}

/// The JSON object: the version, then the fields.
#[derive(Serialize, Deserialize)]
struct Wire<M> {
    version: u32,
    #[serde(flatten)]
    meta: M,
}

/// Just the version, read first so that a future version's other changes still give a
/// clear "unsupported version" error.
#[derive(Deserialize)]
struct VersionProbe {
    version: u64,
}

impl FrameMeta {
    /// Validates and serialises to UTF-8 JSON.
    pub fn to_json_bytes(&self) -> Result<Vec<u8>, MetaError> {
        self.validate()?;
        serde_json::to_vec(&Wire {
            version: FRAME_META_VERSION,
            meta: self,
        })
        .map_err(MetaError::Json)
    }

    /// Parses and validates an attachment (at most [`MAX_META_BYTES`]).
    pub fn from_json_bytes(bytes: &[u8]) -> Result<Self, MetaError> {
        if bytes.len() > MAX_META_BYTES {
            return Err(MetaError::TooLarge {
                len: bytes.len(),
                max: MAX_META_BYTES,
            });
        }
        let probe: VersionProbe = serde_json::from_slice(bytes).map_err(MetaError::Json)?;
        if probe.version != u64::from(FRAME_META_VERSION) {
            return Err(MetaError::UnsupportedVersion {
                version: probe.version,
                supported: FRAME_META_VERSION,
            });
        }
        let wire: Wire<FrameMeta> = serde_json::from_slice(bytes).map_err(MetaError::Json)?;
        wire.meta.validate()?;
        Ok(wire.meta)
    }

    /// Checks finiteness, the time, camera ids and poses, and the codec section.
    pub fn validate(&self) -> Result<(), MetaError> {
        if !self.capture_time_s.is_finite() {
            return Err(MetaError::NonFinite {
                field: "capture_time_s",
            });
        }
        if self.capture_time_s < 0.0 {
            return Err(MetaError::NegativeTime(self.capture_time_s));
        }
        self.validate_cameras()?;
        if let Some(quality) = &self.quality {
            quality.validate()?;
        }
        if let Some(budget) = &self.budget {
            budget.validate()?;
        }
        validate_codec(&self.codec)
    }

    fn validate_cameras(&self) -> Result<(), MetaError> {
        for list_len in [self.camera_ids.len(), self.robot_base_from_camera.len()] {
            if list_len > MAX_CAMERAS {
                return Err(MetaError::TooManyCameras {
                    count: list_len,
                    max: MAX_CAMERAS,
                });
            }
        }
        for (i, id) in self.camera_ids.iter().enumerate() {
            let printable = id.bytes().all(|b| b.is_ascii_graphic());
            if id.is_empty() || id.len() > MAX_CAMERA_ID_LEN || !printable {
                return Err(MetaError::InvalidCameraId(id.clone()));
            }
            if self.camera_ids[..i].contains(id) {
                return Err(MetaError::DuplicateCamera(id.clone()));
            }
        }
        for (i, pose) in self.robot_base_from_camera.iter().enumerate() {
            if !self.camera_ids.contains(&pose.camera_id) {
                return Err(MetaError::UnknownCamera(pose.camera_id.clone()));
            }
            if self.robot_base_from_camera[..i]
                .iter()
                .any(|p| p.camera_id == pose.camera_id)
            {
                return Err(MetaError::DuplicateCamera(pose.camera_id.clone()));
            }
            pose.validate()?;
        }
        if let Some(missing) = self.camera_ids.iter().find(|id| {
            !self
                .robot_base_from_camera
                .iter()
                .any(|p| &p.camera_id == *id)
        }) {
            return Err(MetaError::MissingPose(missing.clone()));
        }
        Ok(())
    }
}

impl CameraPose {
    /// Checks that the translation is finite and the rotation a finite unit quaternion.
    pub fn validate(&self) -> Result<(), MetaError> {
        if !self.translation_m.iter().all(|v| v.is_finite()) {
            return Err(MetaError::NonFinite {
                field: "translation_m",
            });
        }
        if !self.rotation_xyzw.iter().all(|v| v.is_finite()) {
            return Err(MetaError::NonFinite {
                field: "rotation_xyzw",
            });
        }
        let norm = self.rotation_xyzw.iter().map(|v| v * v).sum::<f64>().sqrt();
        if (norm - 1.0).abs() > UNIT_NORM_TOLERANCE {
            return Err(MetaError::NotUnitQuaternion {
                camera_id: self.camera_id.clone(),
                norm,
            });
        }
        Ok(())
    }
}

fn validate_codec(codec: &CodecMeta) -> Result<(), MetaError> {
    if !(MIN_QUANTISATION_BITS..=MAX_QUANTISATION_BITS).contains(&codec.quantisation_bits) {
        return Err(MetaError::InvalidCodec("quantisation_bits out of range"));
    }
    if !codec.step_m.is_finite() {
        return Err(MetaError::NonFinite { field: "step_m" });
    }
    if codec.step_m <= 0.0 {
        return Err(MetaError::InvalidCodec("step_m must be > 0"));
    }
    if codec.encode_speed > 10 || codec.decode_speed > 10 {
        return Err(MetaError::InvalidCodec("speeds must be 0..=10"));
    }
    if codec.point_count > MAX_POINTS as u64 {
        return Err(MetaError::InvalidCodec("point_count above the limit"));
    }
    Ok(())
}
