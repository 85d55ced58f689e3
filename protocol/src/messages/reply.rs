//! The ambulance's answer to every command: [`Ack`] or [`Nack`] with a typed reason.

use serde::{Deserialize, Serialize};

use crate::types::{PlanId, Role};
use crate::validate::{self, Validate, ValidationError};

/// The command with this sequence number was accepted.
///
/// Layout: `command_seq` varint u64.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "arbitrary", derive(arbitrary::Arbitrary))]
pub struct Ack {
    /// `seq` of the accepted [`crate::Command`].
    pub command_seq: u64,
}

/// The command with this sequence number was refused and will never execute.
///
/// Layout: `command_seq` varint u64, `reason` varint tag + fields ([`NackReason`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "arbitrary", derive(arbitrary::Arbitrary))]
pub struct Nack {
    /// `seq` of the refused [`crate::Command`].
    pub command_seq: u64,
    /// Why.
    pub reason: NackReason,
}

/// Why a command was refused. Tags are fixed: new reasons are appended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, thiserror::Error)]
#[cfg_attr(feature = "arbitrary", derive(arbitrary::Arbitrary))]
pub enum NackReason {
    /// Tag 0: the sender's certificate does not grant command rights.
    #[error("the {role} role may not command")]
    NotPermitted {
        /// The sender's role.
        role: Role,
    },
    /// Tag 1: the sequence number is not above the last accepted one (a replay or reorder).
    #[error("sequence number not above the last accepted {last_accepted}")]
    StaleSequence {
        /// The last sequence number the ambulance accepted on this session.
        last_accepted: u64,
    },
    /// Tag 2: the command carries another session's nonce.
    #[error("the command carries another session's nonce")]
    ForeignNonce,
    /// Tag 3: the approval's expiry has passed.
    #[error("approval expired at {expires_at_us} us, ambulance clock is at {now_us} us")]
    ApprovalExpired {
        /// The approval's `expires_at_us`.
        expires_at_us: u64,
        /// The ambulance's link clock when it checked.
        now_us: u64,
    },
    /// Tag 4: the approval is valid for longer than the ambulance allows.
    #[error("approval valid for longer than the allowed {max_validity_ms} ms")]
    ApprovalTooLong {
        /// The ambulance's limit, milliseconds.
        max_validity_ms: u64,
    },
    /// Tag 5: no plan with this id awaits approval.
    #[error("no {plan_id} awaits approval")]
    UnknownPlan {
        /// The plan named.
        plan_id: PlanId,
    },
    /// Tag 6: the approval's hash does not match the plan the ambulance holds.
    #[error("approval hash does not match the plan held")]
    HashMismatch,
    /// Tag 7: this plan was already approved once; a plan runs once per approval.
    #[error("approval already used")]
    ApprovalReplayed,
    /// Tag 8: the plan is outside the ambulance's safety envelope.
    #[error("plan outside the envelope: {detail}")]
    OutsideEnvelope {
        /// Which limit, by how much.
        detail: String,
    },
    /// Tag 9: an emergency stop is latched; only Abort, EStop and EStopClear are accepted.
    #[error("emergency stop latched")]
    EStopLatched,
    /// Tag 10: the command cannot be honoured in the current state.
    #[error("not possible now: {detail}")]
    InvalidState {
        /// What stands in the way.
        detail: String,
    },
}

impl Validate for Ack {
    fn validate(&self) -> Result<(), ValidationError> {
        Ok(())
    }
}

impl Validate for Nack {
    fn validate(&self) -> Result<(), ValidationError> {
        match &self.reason {
            NackReason::OutsideEnvelope { detail } | NackReason::InvalidState { detail } => {
                validate::text("nack.reason.detail", detail)
            }
            _ => Ok(()),
        }
    }
}
