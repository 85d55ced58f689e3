//! TeleEcho wire protocol, shared by the ambulance agent (slave) and the console (master).
//!
//! This crate owns the control message set ([`Message`]), its binary encoding inside
//! length-prefixed frames ([`frame`]), the plan hash that approvals bind to ([`PlanHash`]),
//! and the sans-IO link state machines both sides run ([`link`]). It does no I/O and reads
//! no clock: callers pass `now` in, as quinn-proto does. docs/wire.md describes the format.
#![deny(clippy::indexing_slicing, clippy::unwrap_used, clippy::panic)]

pub mod close;
pub mod error;
pub mod frame;
pub mod link;
pub mod messages;
pub mod types;
pub mod validate;

pub use close::CloseCode;
pub use error::{DecodeError, EncodeError};
pub use frame::{Decoded, FrameDecoder, FrameHeader, MAX_PAYLOAD_LEN, decode_frame, encode_frame};
pub use messages::*;
pub use types::*;
pub use validate::{Validate, ValidationError};

/// Version of the control message set. Both sides exchange it in [`Hello`]/[`HelloAck`]
/// and refuse a session whose version differs (a later version may add a compatibility
/// range). Version 2 added the ambulance's description ([`AmbulanceDescription`]) to
/// [`HelloAck`]: version 1 consoles planned with an arm of their own.
pub const PROTOCOL_VERSION: u16 = 2;
