//! [`FlowError`]: why the flow refused an operator's act.

use teleecho_protocol::PlanId;

use crate::event::SessionError;

/// Why [`crate::flow::ExamFlow`] did not do what the operator (or the autopilot standing
/// in for one) asked. Nothing was sent to the ambulance unless the variant says so; the
/// shell shows the message to the operator.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FlowError {
    /// The control session is not established.
    #[error("not connected to an ambulance")]
    NotConnected,
    /// There is no fit to approve yet.
    #[error("there is no fit to approve yet")]
    NoFit,
    /// The fit is not trustworthy: it cannot be approved, and no plan is made on it.
    #[error("the fit is not trustworthy: it cannot be approved (re-fit or wait)")]
    FitNotTrustworthy,
    /// The operator has not approved the registration (the fit) that targets come from.
    #[error("approve the registration (the fit) first")]
    FitNotApproved,
    /// A plan is being made, proposed, held or running: one target at a time.
    #[error("{0} is already being made, proposed or running")]
    Busy(PlanId),
    /// No robot state has arrived yet: a plan starts from the arm's measured pose.
    #[error("no robot state from the ambulance yet")]
    NoRobotState,
    /// The ambulance has an emergency stop latched.
    #[error("the ambulance's emergency stop is latched")]
    EStopLatched,
    /// The ambulance is silent: nothing new is started until it is heard again.
    #[error("the ambulance is silent")]
    PeerLost,
    /// The plan named is not the one held by the ambulance for approval.
    #[error("{0} is not the plan held by the ambulance awaiting approval")]
    NotHeld(PlanId),
    /// The approval names another hash than the plan held: the operator saw another plan.
    #[error("the approval of {0} names another hash than the plan held")]
    HashMismatch(PlanId),
    /// The autopilot may approve only on a simulated ambulance
    /// ([`crate::flow::FlowConfig::allow_autopilot`]).
    #[error("the autopilot approves only on the simulated ambulance")]
    AutopilotNotAllowed,
    /// No plan is proposed or held, so there is nothing to discard.
    #[error("no plan is proposed or held")]
    NothingToDiscard,
    /// The session refused to send the command.
    #[error(transparent)]
    Session(#[from] SessionError),
}
