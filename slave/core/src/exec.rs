//! What the supervisor hands to the robot loop: the only path from the network to motion.

use teleecho_protocol::{Plan, PlanHash};

/// A request for the robot loop. Produced only by the [`crate::Supervisor`] after a command
/// passed the gate and every check; the robot loop enforces its own limits on top, whatever
/// it is asked (docs/safety.md).
#[derive(Debug, Clone, PartialEq)]
pub enum ExecRequest {
    /// Run an approved plan.
    RunPlan(ApprovedPlan),
    /// Stop the running plan and hold.
    Abort,
    /// Emergency stop: stop at once and latch.
    EStop {
        /// Who or what triggered it.
        reason: String,
    },
    /// The emergency stop was released; hold, move nothing.
    EStopClear,
    /// Hold still where the probe is.
    Hold,
    /// Retract along the probe axis to the entry pose, then hold.
    Retract,
    /// Go idle (no plan, at rest).
    Idle,
    /// The commanding console fell silent: in free motion stop and hold, in contact reduce
    /// force and retract. Approvals are void.
    LinkLost,
    /// The console is heard again. Nothing moves until a fresh approval.
    LinkRestored,
}

/// A plan that passed the envelope and whose approval matched its hash, in time, once.
#[derive(Debug, Clone, PartialEq)]
pub struct ApprovedPlan {
    /// The plan as proposed.
    pub plan: Plan,
    /// Its hash, which the approval named.
    pub hash: PlanHash,
    /// The operator who approved it, as the console reported.
    pub operator: String,
    /// The certificate identity of the console that sent the approval.
    pub console: String,
}
