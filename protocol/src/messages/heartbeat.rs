//! Liveness and round-trip measurement, sent by both sides on the control stream.

use serde::{Deserialize, Serialize};

use crate::validate::{Validate, ValidationError};

/// Sent by each side every heartbeat interval (default 50 ms). Silence longer than the peer
/// timeout (default 200 ms) means the peer is lost ([`crate::link::HeartbeatMonitor`]).
///
/// Layout: `seq` varint u64, `sent_at_us` varint u64, `last_seen` option byte (0 or 1)
/// followed, when 1, by [`HeartbeatEcho`].
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "arbitrary", derive(arbitrary::Arbitrary))]
pub struct Heartbeat {
    /// Heartbeat sequence number, starting at 1, strictly increasing per sender.
    pub seq: u64,
    /// The sender's link clock when sent: microseconds since the sender's epoch (monotonic).
    pub sent_at_us: u64,
    /// The last heartbeat the sender received from the other side, if any.
    pub last_seen: Option<HeartbeatEcho>,
}

/// Echo of the peer's latest heartbeat, as in RTCP's LSR/DLSR: lets the peer compute the
/// round-trip time without synchronised clocks: `rtt = now - sent_at_us - held_us`.
///
/// Layout: `seq` varint u64, `sent_at_us` varint u64, `held_us` varint u64.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "arbitrary", derive(arbitrary::Arbitrary))]
pub struct HeartbeatEcho {
    /// The peer's heartbeat sequence number being echoed.
    pub seq: u64,
    /// That heartbeat's `sent_at_us`, on the peer's clock, copied back unchanged.
    pub sent_at_us: u64,
    /// How long the echoing side held it before this heartbeat went out, microseconds.
    pub held_us: u64,
}

impl Validate for Heartbeat {
    fn validate(&self) -> Result<(), ValidationError> {
        Ok(())
    }
}
