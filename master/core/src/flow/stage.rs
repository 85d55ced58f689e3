//! [`Stage`]: where the flow is, as the operator's screen shows it.

use teleecho_protocol::{PlanHash, PlanId, RobotMode};

use super::output::{Approver, StopKind};

/// The stage of the one target in progress. Read-only for shells (the window's snapshot,
/// the headless exam's progress); only the flow's own methods move it.
#[derive(Debug, Clone, PartialEq)]
pub enum Stage {
    /// No target in progress: a goal may be chosen.
    Idle,
    /// A plan is being made outside the flow.
    Planning {
        /// The plan's id.
        plan_id: PlanId,
        /// The target.
        target: String,
    },
    /// Sent to the ambulance; its answer is awaited.
    Proposed {
        /// The plan's id.
        plan_id: PlanId,
        /// The target.
        target: String,
        /// The plan's hash.
        hash: PlanHash,
    },
    /// Held by the ambulance within its envelope, awaiting the operator's approval.
    Held {
        /// The plan's id.
        plan_id: PlanId,
        /// The target.
        target: String,
        /// The plan's hash, which the approval must name.
        hash: PlanHash,
    },
    /// The approval went out; the ambulance's answer is awaited. From here the plan may
    /// run whatever the console does next, so it is followed to the end.
    Approved {
        /// The plan's id.
        plan_id: PlanId,
        /// The target.
        target: String,
        /// The plan's hash.
        hash: PlanHash,
        /// Who approved.
        approver: Approver,
    },
    /// Accepted for execution: followed through the ambulance's modes to rest.
    Running {
        /// The plan's id.
        plan_id: PlanId,
        /// The target.
        target: String,
        /// The plan's hash.
        hash: PlanHash,
        /// Who approved.
        approver: Approver,
        /// The latest mode the ambulance reported since it accepted the plan.
        mode: Option<RobotMode>,
        /// Whether the probe has touched the skin.
        contact: bool,
        /// The stop asked for, if any (its end is the plan's end).
        stopping: Option<StopKind>,
    },
}

impl Stage {
    /// The plan in progress.
    pub fn plan_id(&self) -> Option<PlanId> {
        match self {
            Stage::Idle => None,
            Stage::Planning { plan_id, .. }
            | Stage::Proposed { plan_id, .. }
            | Stage::Held { plan_id, .. }
            | Stage::Approved { plan_id, .. }
            | Stage::Running { plan_id, .. } => Some(*plan_id),
        }
    }

    /// The target in progress.
    pub fn target(&self) -> Option<&str> {
        match self {
            Stage::Idle => None,
            Stage::Planning { target, .. }
            | Stage::Proposed { target, .. }
            | Stage::Held { target, .. }
            | Stage::Approved { target, .. }
            | Stage::Running { target, .. } => Some(target),
        }
    }

    /// The hash of the plan proposed, once there is one.
    pub fn hash(&self) -> Option<PlanHash> {
        match self {
            Stage::Idle | Stage::Planning { .. } => None,
            Stage::Proposed { hash, .. }
            | Stage::Held { hash, .. }
            | Stage::Approved { hash, .. }
            | Stage::Running { hash, .. } => Some(*hash),
        }
    }

    /// Whether nothing is in progress.
    pub fn is_idle(&self) -> bool {
        matches!(self, Stage::Idle)
    }

    /// Whether the plan is held for approval (approvable).
    pub fn is_held(&self) -> bool {
        matches!(self, Stage::Held { .. })
    }

    /// Whether the approval went out (the plan may run).
    pub fn is_approved(&self) -> bool {
        matches!(self, Stage::Approved { .. } | Stage::Running { .. })
    }

    /// Whether the ambulance accepted the plan for execution.
    pub fn is_running(&self) -> bool {
        matches!(self, Stage::Running { .. })
    }

    /// Whether the probe is (or was, during this plan) in contact.
    pub fn contact(&self) -> bool {
        matches!(self, Stage::Running { contact: true, .. })
    }

    /// The stage in the operator's words, for the progress line.
    pub fn describe(&self) -> &'static str {
        match self {
            Stage::Idle => "idle",
            Stage::Planning { .. } => "planning",
            Stage::Proposed { .. } => "proposed: the ambulance checks the plan",
            Stage::Held { .. } => "held by the ambulance: awaiting approval",
            Stage::Approved { .. } => "approved: awaiting the ambulance",
            Stage::Running { mode, stopping, .. } => match (mode, stopping) {
                (Some(RobotMode::EStop), _) => "EMERGENCY STOP",
                (Some(RobotMode::Fault), _) => "stopped by a fault",
                (Some(RobotMode::Retracting), _) => "retracting to the entry pose",
                (_, Some(StopKind::Abort)) => "aborting",
                (_, Some(StopKind::EStop)) => "EMERGENCY STOP",
                (_, Some(StopKind::Retract { .. })) => "retracting to the entry pose",
                (None, None) => "accepted by the ambulance",
                (Some(RobotMode::Moving), None) => "moving along the arc",
                (Some(RobotMode::Approaching), None) => "approaching the skin",
                (Some(RobotMode::Contact | RobotMode::Scanning), None) => {
                    "in contact: regulating the force"
                }
                (Some(RobotMode::Holding), None) => "holding",
                (Some(RobotMode::Idle), None) => "idle",
            },
        }
    }
}
