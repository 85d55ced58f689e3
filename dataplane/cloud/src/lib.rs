//! TeleEcho point-cloud frames: the Draco codec, the per-frame metadata and a settings sweep.
//!
//! The ambulance agent encodes each fused cloud (positions in metres, in the `robot_base`
//! frame, optional RGB colours) into a plain Draco point-cloud bitstream with [`encode`], and
//! publishes it over zenoh with a [`FrameMeta`] as the sample's attachment (UTF-8 JSON, so
//! Python tools read it too). The console turns the payload back into points with [`decode`].
//!
//! Everything here is pure computation over byte slices: no sockets, no clock (the sweep,
//! a bench helper, is the one place that times things).
//!
//! # Precision
//!
//! Draco quantises positions over the bounding cube of the cloud: with the cube's largest
//! side `L` and `b` bits it uses `2^b - 1` steps, so the step is `L / (2^b - 1)` and every
//! decoded coordinate lies within half a step of the original (each point within
//! `step * sqrt(3) / 2`). [`DracoParams::precision_m`] is the step we must not exceed; the
//! bits are derived from it and the cloud's extent ([`quantisation_bits_for`]).
//!
//! # Point order
//!
//! * encode speed 10 selects Draco's *sequential* coder: decoded points come back in the
//!   order they were given (index `i` in, index `i` out). It compresses well only when
//!   consecutive points are close, as in a camera's scan order.
//! * encode speeds 0..=9 select the *kd-tree* coder: it reorders points (decoded order is
//!   the tree's order, not the input's) and does not care about input order. Colours stay
//!   attached to their point.

mod bitstream;
mod codec;
mod error;
mod meta;
pub mod metrics;
mod params;
mod quality;
mod registration;
pub mod sweep;

pub use bitstream::{AttributeDescriptor, EncodingMethod, StreamInfo, parse_stream_info};
pub use codec::{DecodeLimits, DecodedCloud, EncodedCloud, decode, decode_with_limits, encode};
pub use error::{CodecError, MetaError};
pub use meta::{
    CameraPose, CloudFrame, CodecMeta, CodecName, FRAME_META_VERSION, FrameMeta, MAX_CAMERAS,
    MAX_META_BYTES,
};
pub use params::{
    DracoParams, MAX_POINTS, MAX_QUANTISATION_BITS, MIN_QUANTISATION_BITS, SEQUENTIAL_SPEED,
    cube_extent_m, quantisation_bits_for, step_for_bits,
};
pub use quality::{CloudQuality, UplinkBudgetMeta};
pub use registration::{CameraRegistration, REGISTRATION_REPORT_VERSION, RegistrationReport};
pub use sweep::{SweepRow, sweep};
