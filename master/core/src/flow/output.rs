//! What the flow tells its shell: [`FlowOutput`]s polled like quinn-proto's events, and
//! the values they carry.

use teleecho_protocol::{PlanHash, PlanId, RobotMode, RobotState};

/// Who approved: the operator, or the demo autopilot standing in for one. Both reach the
/// ambulance as an operator's name; the autopilot's says so, so the ambulance's audit log
/// and the console's never pass it off as a person's act.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Approver {
    /// A person at the console, by the name the console knows them by.
    Operator(String),
    /// The demo autopilot acting for the named operator (simulated ambulance only).
    Autopilot(String),
}

impl Approver {
    /// The operator string the Approval carries: the name, or `"<name> (autopilot)"`.
    pub fn operator_text(&self) -> String {
        match self {
            Approver::Operator(name) => name.clone(),
            Approver::Autopilot(name) => format!("{name} (autopilot)"),
        }
    }

    /// Whether this is the autopilot rather than a person.
    pub fn is_autopilot(&self) -> bool {
        matches!(self, Approver::Autopilot(_))
    }
}

impl std::fmt::Display for Approver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.operator_text())
    }
}

/// How one target ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Outcome {
    /// The probe held contact at the target and came to rest with no fault.
    Reached,
    /// Nothing moved: the planner or the ambulance refused the plan or its approval; the
    /// reason says who and why.
    Refused(String),
    /// The plan was proposed or sent to run and did not end in a clean contact: a fault,
    /// a lost link, a plan the ambulance voided, an answer that never came.
    Failed(String),
    /// The operator stopped it (abort, discard, retraction before contact, emergency
    /// stop before the approval): the target may be tried again. An abort after contact
    /// is reported so too, with [`TargetOutcome::contact`] set, so no shell counts a
    /// stopped exam as a finished one.
    Aborted(String),
}

impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Outcome::Reached => f.write_str("reached"),
            Outcome::Refused(why) => write!(f, "refused: {why}"),
            Outcome::Failed(why) => write!(f, "failed: {why}"),
            Outcome::Aborted(why) => write!(f, "aborted: {why}"),
        }
    }
}

/// The record of one target, from its plan request to its end.
#[derive(Debug, Clone, PartialEq)]
pub struct TargetOutcome {
    /// The plan made for it.
    pub plan_id: PlanId,
    /// The target's name.
    pub target: String,
    /// How it ended.
    pub outcome: Outcome,
    /// The hash of the plan proposed, if one was.
    pub hash: Option<PlanHash>,
    /// Who approved the plan, if anyone did.
    pub approver: Option<Approver>,
    /// Whether the probe touched the skin (the ambulance reported contact).
    pub contact: bool,
    /// Axial force samples (probe z, newtons) from the ambulance's wrench telemetry while
    /// in contact, until a stop was asked for: the report's median and maximum force.
    pub forces_n: Vec<f64>,
}

/// What the operator is shown of a proposed plan (the planner's clearance figures stay
/// with the shell that made the plan).
#[derive(Debug, Clone, PartialEq)]
pub struct ProposalSummary {
    /// The plan's label.
    pub label: String,
    /// Number of waypoints.
    pub waypoints: usize,
    /// Duration of the free motion, seconds.
    pub duration_s: f64,
    /// The contact force setpoint, newtons.
    pub contact_force_n: f64,
}

/// Which stop the flow follows to rest.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopKind {
    /// A retraction to the entry pose; `automatic` when the flow asked for it itself
    /// ([`crate::flow::FlowConfig::hold_contact`]).
    Retract {
        /// Asked for by the flow, not the operator.
        automatic: bool,
    },
    /// The operator's abort (or the flow's, after a deadline).
    Abort,
    /// The operator's emergency stop.
    EStop,
}

impl StopKind {
    /// The command's name for logs ("retract", "abort", "e-stop").
    pub fn as_str(self) -> &'static str {
        match self {
            StopKind::Retract { .. } => "retraction",
            StopKind::Abort => "abort",
            StopKind::EStop => "e-stop",
        }
    }
}

/// A line for the operator's log.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogLine {
    /// What happened, in the operator's words.
    pub text: String,
    /// Whether it is a fault or refusal (shown highlighted).
    pub fault: bool,
}

/// What a plan request was given: the plan's id, and the robot state the plan must start
/// from (the one the flow checked when it accepted the request).
#[derive(Debug, Clone, PartialEq)]
pub struct PlanTicket {
    /// The id the plan must carry; its result goes to [`crate::flow::ExamFlow::planned`].
    pub plan_id: PlanId,
    /// The arm's latest state when the plan was asked for.
    pub state: RobotState,
}

/// What became of a planning result handed to [`crate::flow::ExamFlow::planned`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlanFate {
    /// Proposed to the ambulance; the approval will name this hash.
    Proposed(PlanHash),
    /// The target ended there (the planner refused, or the plan could not be sent): its
    /// [`FlowOutput::Outcome`] says why.
    Ended,
    /// A stale result (an abort, an emergency stop, a re-fit or a new session came
    /// between the request and the result): dropped, never proposed.
    Dropped,
}

/// Something the shell should act on or show, in the order it happened.
#[derive(Debug, Clone, PartialEq)]
pub enum FlowOutput {
    /// Make a plan for `target` starting at `state`, then hand the result to
    /// [`crate::flow::ExamFlow::planned`] with `plan_id`.
    PlanRequested {
        /// The id the plan must carry.
        plan_id: PlanId,
        /// The target chosen.
        target: String,
        /// The arm's state the plan starts from.
        state: RobotState,
    },
    /// The plan went to the ambulance, which checks it against its envelope.
    Proposed {
        /// The plan.
        plan_id: PlanId,
        /// Its target.
        target: String,
        /// The hash an approval names.
        hash: PlanHash,
        /// What the operator is shown.
        summary: ProposalSummary,
    },
    /// The ambulance holds the plan within its envelope: it awaits the operator.
    Held {
        /// The plan.
        plan_id: PlanId,
        /// Its hash.
        hash: PlanHash,
    },
    /// The approval went out.
    Approved {
        /// The plan.
        plan_id: PlanId,
        /// Who approved it.
        approver: Approver,
    },
    /// The ambulance accepted the approval: the plan runs.
    Accepted {
        /// The plan.
        plan_id: PlanId,
        /// Its contact force setpoint, newtons.
        contact_force_n: f64,
    },
    /// The followed plan's mode changed (the ambulance's status).
    Following {
        /// The plan.
        plan_id: PlanId,
        /// The mode now.
        mode: RobotMode,
    },
    /// The probe touched the skin.
    Contact {
        /// The plan.
        plan_id: PlanId,
    },
    /// A retraction was asked for.
    RetractRequested {
        /// The plan followed.
        plan_id: PlanId,
        /// Asked for by the flow ([`crate::flow::FlowConfig::hold_contact`]).
        automatic: bool,
    },
    /// A target ended. Every [`FlowOutput::PlanRequested`] is followed by exactly one.
    Outcome(TargetOutcome),
    /// A line for the operator's log.
    Log(LogLine),
}

impl TargetOutcome {
    /// The median axial contact force (the one quantile's nearest rank), newtons, if any
    /// was sampled.
    pub fn median_force_n(&self) -> Option<f64> {
        teleecho_geometry::stats::quantile(&self.forces_n, 0.5)
    }

    /// The largest axial contact force, newtons, if any was sampled.
    pub fn max_force_n(&self) -> Option<f64> {
        self.forces_n.iter().copied().reduce(f64::max)
    }
}
