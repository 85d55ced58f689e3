//! Sans-IO link machinery both sides run: heartbeats, peer-loss detection, round-trip time,
//! and the estimate of the peer's clock. Time comes in as arguments; nothing here sleeps.

mod heartbeat;

pub use heartbeat::{
    HeartbeatConfig, HeartbeatConfigError, HeartbeatMonitor, LinkEvent, StaleHeartbeat,
};
