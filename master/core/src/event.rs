//! What the console session reports to the application, and its errors.

use std::time::Duration;

use teleecho_protocol::{
    EncodeError, Fault, HelloAck, HelloReject, NackReason, PlanHash, PlanId, RobotState, Status,
    WrenchSample,
};

/// Something the application should know about, in the order it happened.
#[derive(Debug, Clone, PartialEq)]
pub enum MasterEvent {
    /// The ambulance accepted the session.
    Connected(HelloAck),
    /// The ambulance refused the session.
    Rejected(HelloReject),
    /// No HelloAck in time.
    HandshakeTimedOut,
    /// The ambulance fell silent for the peer timeout.
    PeerLost {
        /// How long it had been silent.
        silent_for: Duration,
    },
    /// The ambulance is heard again.
    PeerRecovered,
    /// A command was accepted.
    Acked {
        /// Its sequence number.
        seq: u64,
        /// What it was (`plan`, `approval`, ...).
        command: &'static str,
    },
    /// A command was refused.
    Nacked {
        /// Its sequence number.
        seq: u64,
        /// What it was.
        command: &'static str,
        /// Why.
        reason: NackReason,
    },
    /// The ambulance holds a plan of ours and it awaits the operator's approval.
    AwaitingApproval {
        /// The plan.
        plan_id: PlanId,
        /// Its hash, which the approval will name.
        hash: PlanHash,
    },
    /// Robot state telemetry.
    RobotState(RobotState),
    /// Force/torque telemetry.
    Wrench(WrenchSample),
    /// Session status from the ambulance.
    Status(Status),
    /// A fault on the ambulance.
    Fault(Fault),
    /// The ambulance sent something it must not (the session should be closed).
    ProtocolViolation(String),
}

/// Why the session cannot do what the application asked.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SessionError {
    /// The handshake has not completed (or failed).
    #[error("not connected to an ambulance")]
    NotConnected,
    /// No plan with this id awaits approval.
    #[error("no {0} awaits approval")]
    NoSuchPlan(PlanId),
    /// The ambulance has not yet confirmed it holds the plan.
    #[error("{0} is not yet held by the ambulance")]
    NotYetHeld(PlanId),
    /// We have no estimate of the ambulance's clock yet (no heartbeat heard).
    #[error("no heartbeat from the ambulance yet; cannot date the approval")]
    NoPeerClock,
    /// The message cannot be encoded (e.g. a NaN in a plan).
    #[error("cannot encode: {0}")]
    Encode(#[from] EncodeError),
}
