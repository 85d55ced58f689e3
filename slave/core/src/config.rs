//! The slave core's settings.

use std::time::Duration;

use teleecho_protocol::link::HeartbeatConfig;
use teleecho_protocol::{AmbulanceDescription, PROTOCOL_VERSION};

use crate::envelope::Envelope;

/// Everything the slave core needs to know that is not a message.
#[derive(Debug, Clone)]
pub struct SlaveConfig {
    /// This ambulance's name (its certificate's common name), sent in `HelloAck`.
    pub ambulance_id: String,
    /// Software version string sent in `HelloAck`.
    pub software_version: String,
    /// Protocol version this side speaks; [`PROTOCOL_VERSION`] except in tests.
    pub protocol_version: u16,
    /// Heartbeat interval and peer timeout.
    pub heartbeat: HeartbeatConfig,
    /// How long a new connection may take to send its `Hello`.
    pub handshake_timeout: Duration,
    /// The longest an approval may stay valid; longer ones are refused.
    pub max_approval_validity: Duration,
    /// How often `Status` is sent even when nothing changed.
    pub status_interval: Duration,
    /// The most sessions (the console in command plus observers) served at once; more
    /// are refused, so watchers cannot starve the ambulance's uplink.
    pub max_sessions: u32,
    /// The plan envelope.
    pub envelope: Envelope,
    /// The arm, probe and mount this ambulance has, sent in `HelloAck` so consoles plan
    /// with them (the agent describes its drivers here).
    pub description: AmbulanceDescription,
}

impl Default for SlaveConfig {
    fn default() -> Self {
        SlaveConfig {
            ambulance_id: "ambulance-1".into(),
            software_version: format!("teleecho-slave {}", env!("CARGO_PKG_VERSION")),
            protocol_version: PROTOCOL_VERSION,
            heartbeat: HeartbeatConfig::default(),
            handshake_timeout: Duration::from_secs(2),
            max_approval_validity: Duration::from_secs(30),
            status_interval: Duration::from_secs(1),
            max_sessions: 8,
            envelope: Envelope::default(),
            description: teleecho_robot_model::RobotModel::default().describe(),
        }
    }
}
