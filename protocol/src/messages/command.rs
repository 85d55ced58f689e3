//! Commands: everything the console asks the ambulance to do.

use serde::{Deserialize, Serialize};

use crate::messages::plan::{Plan, PlanHash};
use crate::types::{PlanId, SessionNonce};
use crate::validate::{self, Validate, ValidationError};

/// A command from the console. The ambulance executes it only if `nonce` is this session's,
/// `seq` is above the last one it accepted, and the sender's certificate grants the
/// `console` role; otherwise it answers [`crate::Nack`] and drops it. Either way it answers
/// with an Ack or a Nack naming `seq`.
///
/// Layout: `nonce` 16 bytes, `seq` varint u64, `body` varint tag + fields ([`CommandBody`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "arbitrary", derive(arbitrary::Arbitrary))]
pub struct Command {
    /// The session nonce from [`crate::HelloAck`].
    pub nonce: SessionNonce,
    /// Command sequence number: starts at 1, strictly increasing per session.
    pub seq: u64,
    /// What to do.
    pub body: CommandBody,
}

/// The command set. Tags are fixed: new commands are appended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "arbitrary", derive(arbitrary::Arbitrary))]
pub enum CommandBody {
    /// Tag 0: propose a plan. The ambulance checks it against its envelope and holds it for
    /// approval; it does not move.
    Plan(Plan),
    /// Tag 1: the operator approved the plan with this hash; run it.
    Approval(Approval),
    /// Tag 2: stop the running plan and hold; also voids a plan held for approval.
    /// Always accepted, even during an e-stop.
    Abort(Abort),
    /// Tag 3: emergency stop. Latches until [`CommandBody::EStopClear`].
    EStop(EStop),
    /// Tag 4: release a latched emergency stop (the robot then holds; nothing moves without
    /// a fresh approval).
    EStopClear,
    /// Tag 5: ask for an operating mode.
    ModeRequest(ModeRequest),
}

impl CommandBody {
    /// Short name for logs and errors.
    pub fn name(&self) -> &'static str {
        match self {
            CommandBody::Plan(_) => "plan",
            CommandBody::Approval(_) => "approval",
            CommandBody::Abort(_) => "abort",
            CommandBody::EStop(_) => "estop",
            CommandBody::EStopClear => "estop_clear",
            CommandBody::ModeRequest(_) => "mode_request",
        }
    }
}

/// The operator's approval of one exact plan.
///
/// Layout: `plan_id` varint u64, `plan_hash` 32 bytes, `operator` string,
/// `expires_at_us` varint u64.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "arbitrary", derive(arbitrary::Arbitrary))]
pub struct Approval {
    /// The plan approved.
    pub plan_id: PlanId,
    /// [`PlanHash::of`] the plan the operator saw.
    pub plan_hash: PlanHash,
    /// Who approved it (the operator's name as the console knows it), for the audit log.
    pub operator: String,
    /// The approval is void from this instant on the *ambulance's* link clock (microseconds
    /// since its epoch, as in its heartbeats' `sent_at_us`). The console derives it from the
    /// ambulance's latest heartbeat, so no clock synchronisation is needed.
    pub expires_at_us: u64,
}

/// Stop the running plan, whichever it is: stopping is never refused, so `plan_id` is
/// recorded for the log but does not have to match.
///
/// Layout: `plan_id` option byte then varint u64.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "arbitrary", derive(arbitrary::Arbitrary))]
pub struct Abort {
    /// The plan the operator meant to abort, for the log; `None` for "whatever runs".
    pub plan_id: Option<PlanId>,
}

/// Emergency stop.
///
/// Layout: `reason` string.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "arbitrary", derive(arbitrary::Arbitrary))]
pub struct EStop {
    /// Why, for the log (e.g. `operator key`).
    pub reason: String,
}

/// Ask for a mode the operator may choose directly.
///
/// Layout: `mode` varint tag ([`RequestedMode`]).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "arbitrary", derive(arbitrary::Arbitrary))]
pub struct ModeRequest {
    /// The mode wanted.
    pub mode: RequestedMode,
}

/// Modes an operator may request; the others are entered only by running an approved plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "arbitrary", derive(arbitrary::Arbitrary))]
pub enum RequestedMode {
    /// Tag 0: stay still, compliant, wherever the probe is.
    Hold,
    /// Tag 1: lift off along the probe axis back to the entry pose, then hold.
    Retract,
    /// Tag 2: idle (only from hold or idle, with no plan running).
    Idle,
}

impl Validate for Command {
    fn validate(&self) -> Result<(), ValidationError> {
        match &self.body {
            CommandBody::Plan(plan) => plan.validate(),
            CommandBody::Approval(approval) => {
                validate::text("approval.operator", &approval.operator)
            }
            CommandBody::EStop(estop) => validate::text("estop.reason", &estop.reason),
            CommandBody::Abort(_) | CommandBody::EStopClear | CommandBody::ModeRequest(_) => Ok(()),
        }
    }
}
