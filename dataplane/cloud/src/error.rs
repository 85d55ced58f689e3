//! Error types of the codec and of the frame metadata.

use thiserror::Error;

/// Why a cloud could not be encoded or a payload could not be decoded.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum CodecError {
    /// `precision_m` is not a finite number greater than zero.
    #[error("precision must be a finite step > 0 m, got {precision_m}")]
    InvalidPrecision {
        /// The rejected precision.
        precision_m: f64,
    },
    /// An encode or decode speed is above Draco's maximum of 10.
    #[error("{which} speed must be 0..=10, got {speed}")]
    InvalidSpeed {
        /// `"encode"` or `"decode"`.
        which: &'static str,
        /// The rejected speed.
        speed: u8,
    },
    /// Explicit quantisation bits outside Draco's allowed range.
    #[error("quantisation bits must be {min}..={max}, got {bits}")]
    InvalidBits {
        /// The rejected bit count.
        bits: u32,
        /// Smallest allowed value.
        min: u32,
        /// Largest allowed value.
        max: u32,
    },
    /// The requested precision needs more quantisation bits than Draco allows.
    #[error(
        "a {precision_m} m step over a {extent_m} m cube needs more than {max_bits} quantisation bits"
    )]
    PrecisionUnreachable {
        /// Largest side of the cloud's bounding cube.
        extent_m: f64,
        /// The requested step.
        precision_m: f64,
        /// Draco's maximum bit count.
        max_bits: u32,
    },
    /// The cloud has no points. Draco cannot quantise an empty attribute, so an empty frame
    /// must be represented by not sending a cloud at all.
    #[error("cannot encode an empty cloud")]
    EmptyCloud,
    /// The cloud has more points than [`crate::MAX_POINTS`] (or the decode limit).
    #[error("cloud has {count} points, the limit is {max}")]
    TooManyPoints {
        /// Points given, or announced by the stream.
        count: u64,
        /// The limit.
        max: u64,
    },
    /// A point has a NaN or infinite coordinate.
    #[error("point {index} has a non-finite coordinate")]
    NonFinitePoint {
        /// Index of the first offending point.
        index: usize,
    },
    /// `colours` does not have one entry per point.
    #[error("{colours} colours for {points} points")]
    ColourCountMismatch {
        /// Number of points.
        points: usize,
        /// Number of colours.
        colours: usize,
    },
    /// `DracoParams::colour` is set but no colours were given.
    #[error("colour encoding requested but no colours given")]
    MissingColours,
    /// Draco's encoder reported an error.
    #[error("draco encoder: {0}")]
    Encoder(String),
    /// The payload is larger than the decode limit.
    #[error("payload of {len} bytes exceeds the {max} byte limit")]
    InputTooLarge {
        /// Payload size.
        len: usize,
        /// The limit.
        max: usize,
    },
    /// The payload does not start with the `DRACO` magic.
    #[error("not a Draco bitstream (bad magic)")]
    NotDraco,
    /// The payload ends inside the header or the attribute descriptors.
    #[error("Draco bitstream truncated in the {section}")]
    Truncated {
        /// Which part was cut short.
        section: &'static str,
    },
    /// A bitstream version this decoder does not accept (only 2.0..=2.3).
    #[error("unsupported Draco bitstream version {major}.{minor}")]
    UnsupportedVersion {
        /// Major version.
        major: u8,
        /// Minor version.
        minor: u8,
    },
    /// The bitstream holds a mesh or an unknown geometry, not a point cloud.
    #[error("Draco geometry type {geometry_type} is not a point cloud")]
    NotPointCloud {
        /// The encoded geometry type (0 is a point cloud, 1 a mesh).
        geometry_type: u8,
    },
    /// The point-cloud encoding method is neither sequential (0) nor kd-tree (1).
    #[error("unknown Draco point-cloud method {method}")]
    UnsupportedMethod {
        /// The encoded method.
        method: u8,
    },
    /// Header flags other than zero (Draco metadata is not accepted).
    #[error("unsupported Draco header flags {flags:#06x} (metadata is not accepted)")]
    UnsupportedFlags {
        /// The header flags.
        flags: u16,
    },
    /// The attribute descriptors are inconsistent (as Draco's own decoder would reject, or
    /// in a way that would make reading the decoded attributes unsafe).
    #[error("malformed attribute descriptors: {reason}")]
    MalformedAttributes {
        /// What is wrong.
        reason: &'static str,
    },
    /// No position attribute, or more than one.
    #[error("bitstream has {count} position attributes, expected exactly one")]
    PositionCount {
        /// Number of position attributes.
        count: usize,
    },
    /// An attribute we read has a layout we do not support.
    #[error(
        "unsupported {attribute} attribute: data type {data_type}, {num_components} components"
    )]
    UnsupportedAttribute {
        /// `"position"` or `"colour"`.
        attribute: &'static str,
        /// Draco data type id (9 is float32, 2 is uint8).
        data_type: u8,
        /// Components per value.
        num_components: u8,
    },
    /// Draco's decoder reported an error.
    #[error("draco decoder: {0}")]
    Decoder(String),
    /// Draco's decoded cloud disagrees with what the stream's header announced.
    #[error("decoded cloud inconsistent with its header: {reason}")]
    Inconsistent {
        /// What disagrees.
        reason: &'static str,
    },
}

/// Why frame metadata could not be written or read.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum MetaError {
    /// The attachment is larger than [`crate::MAX_META_BYTES`].
    #[error("metadata of {len} bytes exceeds the {max} byte limit")]
    TooLarge {
        /// Attachment size.
        len: usize,
        /// The limit.
        max: usize,
    },
    /// Not JSON, or JSON not matching the schema.
    #[error("metadata JSON: {0}")]
    Json(#[source] serde_json::Error),
    /// A `version` this build does not understand.
    #[error("unsupported metadata version {version} (this build reads {supported})")]
    UnsupportedVersion {
        /// The version found.
        version: u64,
        /// The version this build reads and writes.
        supported: u32,
    },
    /// A number that must be finite is NaN or infinite.
    #[error("{field} must be finite")]
    NonFinite {
        /// The offending field.
        field: &'static str,
    },
    /// `capture_time_s` is negative.
    #[error("capture_time_s must be >= 0, got {0}")]
    NegativeTime(f64),
    /// A rotation quaternion's norm is not 1.
    #[error("rotation of camera {camera_id:?} has norm {norm}, expected 1")]
    NotUnitQuaternion {
        /// The camera whose pose is wrong.
        camera_id: String,
        /// The quaternion's norm.
        norm: f64,
    },
    /// A camera id is empty, too long or not printable ASCII.
    #[error("invalid camera id {0:?}")]
    InvalidCameraId(String),
    /// More cameras than [`crate::MAX_CAMERAS`].
    #[error("{count} cameras, the limit is {max}")]
    TooManyCameras {
        /// Cameras listed.
        count: usize,
        /// The limit.
        max: usize,
    },
    /// A camera id listed twice in `camera_ids` or in `robot_base_from_camera`.
    #[error("camera {0:?} listed twice")]
    DuplicateCamera(String),
    /// A pose for a camera not in `camera_ids`.
    #[error("pose for camera {0:?} which is not in camera_ids")]
    UnknownCamera(String),
    /// A camera in `camera_ids` without a pose.
    #[error("camera {0:?} has no robot_base_from_camera pose")]
    MissingPose(String),
    /// The codec section is out of range.
    #[error("invalid codec metadata: {0}")]
    InvalidCodec(&'static str),
    /// The quality or budget section is out of range (the field named).
    #[error("invalid quality metadata: {0}")]
    InvalidQuality(&'static str),
}
