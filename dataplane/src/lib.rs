//! TeleEcho's zenoh data plane as both sides see it (docs/wire.md, "Data plane (zenoh)"):
//! the key space ([`keys`]), the session configuration ([`config`]) and the ROS 2 CDR
//! codecs of the telemetry ([`ros2`]). The ambulance agent publishes with these, the
//! console and its tools subscribe with the same; neither side defines them for the other.
//! The point-cloud codec is its own crate (`teleecho-cloud`, Draco).
//!
//! No I/O happens here: opening sessions and publishing are the shells' work.
#![deny(clippy::indexing_slicing, clippy::unwrap_used, clippy::panic)]

pub mod config;
pub mod keys;
pub mod ros2;

pub use config::{CLOUD_PRIORITY, ConfigError, DataPlaneOptions, TELEMETRY_PRIORITY};
pub use keys::{
    BadKeyName, CLOUD_CHUNK, DataPlaneKeys, KEY_PREFIX, PROBE_POSE_CHUNK, REGISTRATION_CHUNK,
    WRENCH_CHUNK,
};
