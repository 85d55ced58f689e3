//! The control message set. One [`Message`] travels in each frame ([`crate::frame`]).
//!
//! Tags are part of the wire format: variants are only ever appended, never reordered
//! (a golden-bytes test pins them).

mod command;
mod description;
mod heartbeat;
mod hello;
mod plan;
mod reply;
mod telemetry;

pub use command::{Abort, Approval, Command, CommandBody, EStop, ModeRequest, RequestedMode};
pub use description::{
    AmbulanceDescription, ArmDescription, DESCRIBED_JOINTS, JointDescription, MAX_LINK_M,
    MAX_PROBE_FACE_M, ProbeDescription,
};
pub use heartbeat::{Heartbeat, HeartbeatEcho};
pub use hello::{Hello, HelloAck, HelloReject, RejectReason};
pub use plan::{Plan, PlanHash, ScanPoint, Waypoint};
pub use reply::{Ack, Nack, NackReason};
pub use telemetry::{Fault, FaultCode, RobotMode, RobotState, Status, WrenchSample};

use serde::{Deserialize, Serialize};

use crate::validate::{Validate, ValidationError};

/// Every message on the control stream.
///
/// Layout: varint tag (the number below), then the variant's own layout.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "arbitrary", derive(arbitrary::Arbitrary))]
pub enum Message {
    /// Tag 0, console to ambulance: open a session.
    Hello(Hello),
    /// Tag 1, ambulance to console: session accepted.
    HelloAck(HelloAck),
    /// Tag 2, ambulance to console: session refused (then the connection closes).
    HelloReject(HelloReject),
    /// Tag 3, both ways: liveness and round-trip time.
    Heartbeat(Heartbeat),
    /// Tag 4, console to ambulance: a command.
    Command(Command),
    /// Tag 5, ambulance to console: command accepted.
    Ack(Ack),
    /// Tag 6, ambulance to console: command refused.
    Nack(Nack),
    /// Tag 7, ambulance to console: arm state.
    RobotState(RobotState),
    /// Tag 8, ambulance to console: force/torque sample.
    WrenchSample(WrenchSample),
    /// Tag 9, ambulance to console: session-level status.
    Status(Status),
    /// Tag 10, ambulance to console: a fault.
    Fault(Fault),
}

impl Message {
    /// Every message kind's name, in tag order.
    pub const KINDS: [&'static str; 11] = [
        "hello",
        "hello_ack",
        "hello_reject",
        "heartbeat",
        "command",
        "ack",
        "nack",
        "robot_state",
        "wrench_sample",
        "status",
        "fault",
    ];

    /// This message's kind name (one of [`Message::KINDS`]).
    pub fn kind(&self) -> &'static str {
        match self {
            Message::Hello(_) => "hello",
            Message::HelloAck(_) => "hello_ack",
            Message::HelloReject(_) => "hello_reject",
            Message::Heartbeat(_) => "heartbeat",
            Message::Command(_) => "command",
            Message::Ack(_) => "ack",
            Message::Nack(_) => "nack",
            Message::RobotState(_) => "robot_state",
            Message::WrenchSample(_) => "wrench_sample",
            Message::Status(_) => "status",
            Message::Fault(_) => "fault",
        }
    }
}

impl Validate for Message {
    fn validate(&self) -> Result<(), ValidationError> {
        match self {
            Message::Hello(m) => m.validate(),
            Message::HelloAck(m) => m.validate(),
            Message::HelloReject(m) => m.validate(),
            Message::Heartbeat(m) => m.validate(),
            Message::Command(m) => m.validate(),
            Message::Ack(m) => m.validate(),
            Message::Nack(m) => m.validate(),
            Message::RobotState(m) => m.validate(),
            Message::WrenchSample(m) => m.validate(),
            Message::Status(m) => m.validate(),
            Message::Fault(m) => m.validate(),
        }
    }
}
