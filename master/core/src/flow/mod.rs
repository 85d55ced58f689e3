//! The exam flow: one sans-IO state machine for the sequence every shell runs per target.
//! The console's window, the headless exam and the tests drive this one [`ExamFlow`]
//! instead of each writing the sequence again.
//!
//! ```text
//!  fit_updated, approve_fit   choose          planned            Ack of the plan
//!  registration approved ──► goal chosen ──► plan made ──► proposed ──► held
//!                              (PlanRequested: the shell plans)           │ approve: an
//!                                                                         ▼ operator act
//!  outcome ◄── at rest ◄── retraction ◄── followed ◄────── accepted ◄── approved
//!  Reached,    Holding,    the operator,  Moving,          Ack of the
//!  Refused,    Idle,       or the flow    Approaching,     approval
//!  Failed,     Fault,      (hold_contact) Contact
//!  Aborted     EStop
//! ```
//!
//! The ambulance decides what moves; the flow decides only what the console asks next and
//! how a target ended. Its guards: no plan without an approved, still trustworthy fit,
//! while another target is in progress, without the arm's state, or while the ambulance
//! is silent or e-stopped; an approval only of the plan held with the hash shown; an
//! answer within [`FlowConfig::answer_timeout`]; a held plan the ambulance no longer
//! names is void; a refusal carries the ambulance's reason; a fault or a lost link while
//! a plan runs fails it; an emergency stop voids everything in flight.
//!
//! Planning (seconds of CPU) and everything drawn (the snapshot, the force plot, the
//! progress along the path) stay in the shells; the flow needs only what decides the
//! sequence. Submodules: `machine` (state, registration, goal, plan, approval), `stops`
//! (abort, retract, e-stop, the session's end), `events` (the ambulance's reports and the
//! deadlines), `stage` (the read-only view), `output`, `config`, `error`.

mod config;
mod error;
mod events;
mod machine;
mod output;
mod stage;
mod stops;

pub use config::FlowConfig;
pub use error::FlowError;
pub use machine::ExamFlow;
pub use output::{
    Approver, FlowOutput, LogLine, Outcome, PlanFate, PlanTicket, ProposalSummary, StopKind,
    TargetOutcome,
};
pub use stage::Stage;

#[cfg(test)]
mod tests;
