//! The console session's settings.

use std::time::Duration;

use teleecho_protocol::link::HeartbeatConfig;
use teleecho_protocol::{PROTOCOL_VERSION, Role};

/// Settings for one [`crate::MasterSession`].
#[derive(Debug, Clone)]
pub struct MasterConfig {
    /// The role our certificate grants (`console` to command, `observer` to watch).
    pub role: Role,
    /// Protocol version to announce; [`PROTOCOL_VERSION`] except in tests.
    pub protocol_version: u16,
    /// Software version string for the Hello.
    pub software_version: String,
    /// Heartbeat interval and peer timeout on this side.
    pub heartbeat: HeartbeatConfig,
    /// How long to wait for HelloAck.
    pub handshake_timeout: Duration,
    /// How long an approval stays valid once given (the ambulance caps it too).
    pub approval_validity: Duration,
}

impl Default for MasterConfig {
    fn default() -> Self {
        MasterConfig {
            role: Role::Console,
            protocol_version: PROTOCOL_VERSION,
            software_version: format!("teleecho-master {}", env!("CARGO_PKG_VERSION")),
            heartbeat: HeartbeatConfig::default(),
            handshake_timeout: Duration::from_secs(3),
            approval_validity: Duration::from_secs(10),
        }
    }
}
