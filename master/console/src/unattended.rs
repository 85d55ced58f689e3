//! The exam flow ([`ExamFlow`]) driven over a connected [`Console`] without a window: the
//! headless exam and the loopback's smoke landing. Every session event and every one of
//! the flow's deadlines goes to the flow; the flow's log goes to `out`; once the
//! ambulance holds a plan the autopilot (an operator stand-in, recorded as such)
//! approves it.

use std::future::Future;
use std::time::Duration;

use teleecho_link::clock;
use teleecho_master_core::MasterEvent;
use teleecho_master_core::flow::{
    Approver, ExamFlow, FlowError, FlowOutput, LogLine, PlanTicket, TargetOutcome,
};
use teleecho_protocol::Plan;

use crate::console::{Console, ConsoleError};

/// How long to wait for the arm's first state before a plan can start from it.
const STATE_WAIT: Duration = Duration::from_secs(5);

/// Why an unattended target did not get as far as an outcome.
#[derive(Debug, thiserror::Error)]
pub enum VisitError {
    /// The session broke.
    #[error(transparent)]
    Console(#[from] ConsoleError),
    /// The flow refused the goal before any plan was asked for (no state, no
    /// registration, another target in progress...).
    #[error("cannot plan: {0}")]
    NotChosen(FlowError),
    /// The planning job did not come back (it panicked or was cancelled).
    #[error("the planning job failed: {0}")]
    Planning(String),
}

/// What one unattended target came to: the flow's record of it, and what the planning
/// job returned besides the plan (its figures), if it made one.
#[derive(Debug)]
pub struct Visit<X> {
    /// The flow's outcome.
    pub outcome: TargetOutcome,
    /// The planner's own result, when it made a plan.
    pub planned: Option<X>,
}

/// Waits for whatever moves the flow next: a session event (handed to the flow, and
/// returned for shells that use it) or one of the flow's deadlines (`None`).
pub async fn step(
    console: &mut Console,
    flow: &mut ExamFlow,
) -> Result<Option<MasterEvent>, ConsoleError> {
    let deadline = flow.poll_timeout();
    let timer = async {
        match deadline {
            Some(at) => tokio::time::sleep_until(tokio::time::Instant::from_std(at)).await,
            None => std::future::pending().await,
        }
    };
    tokio::select! {
        event = console.next_event() => {
            let event = event?;
            console.act(|session, now| {
                flow.handle_event(now, &event, session);
                Ok(())
            })?;
            Ok(Some(event))
        }
        () = timer => {
            console.act(|session, now| {
                flow.handle_timeout(now, session);
                Ok(())
            })?;
            Ok(None)
        }
    }
}

/// Awaits `work` while the session and the flow keep going (heartbeats, telemetry, the
/// flow's deadlines), so waiting for the stream or a plan never looks like a lost
/// console to the ambulance.
pub async fn drive<T>(
    console: &mut Console,
    flow: &mut ExamFlow,
    work: impl Future<Output = T>,
) -> Result<T, ConsoleError> {
    tokio::pin!(work);
    loop {
        tokio::select! {
            done = &mut work => return Ok(done),
            stepped = step(console, flow) => { stepped?; }
        }
    }
}

/// One target, unattended: chooses `target` (waiting up to 5 s for the arm's first
/// state), plans it with `plan` off the async task, proposes it, approves it as
/// `approver` once the ambulance holds it, and follows it to its outcome. The flow's log
/// lines and the steps go to `out`.
pub async fn visit<X: Send + 'static>(
    console: &mut Console,
    flow: &mut ExamFlow,
    target: &str,
    approver: &Approver,
    plan: impl FnOnce(PlanTicket) -> Result<(Plan, X), String> + Send + 'static,
    out: &mut impl std::io::Write,
) -> Result<Visit<X>, VisitError> {
    let ticket = choose(console, flow, target).await?;
    let plan_id = ticket.plan_id;
    let planning = tokio::task::spawn_blocking(move || plan(ticket));
    let made = drive(console, flow, planning)
        .await?
        .map_err(|e| VisitError::Planning(e.to_string()))?;
    let (result, planned) = match made {
        Ok((plan, extra)) => (Ok(plan), Some(extra)),
        Err(why) => (Err(why), None),
    };
    console.act(|session, now| Ok(flow.planned(now, plan_id, result, session)))?;
    loop {
        while let Some(output) = flow.poll_output() {
            if let Some(outcome) = react(console, flow, approver, output, out)? {
                return Ok(Visit { outcome, planned });
            }
        }
        step(console, flow).await?;
    }
}

/// Asks the flow for a plan of `target`, waiting for the arm's first state if needed.
async fn choose(
    console: &mut Console,
    flow: &mut ExamFlow,
    target: &str,
) -> Result<PlanTicket, VisitError> {
    let until = clock::now() + STATE_WAIT;
    loop {
        match console.act(|session, _| Ok(flow.choose(target, session)))? {
            Ok(ticket) => return Ok(ticket),
            Err(FlowError::NoRobotState) if clock::now() < until => {
                tokio::time::timeout_at(until.into(), step(console, flow))
                    .await
                    .unwrap_or(Ok(None))?;
            }
            Err(e) => return Err(VisitError::NotChosen(e)),
        }
    }
}

/// Acts on one output: approves a held plan, writes the flow's log (which says what
/// happened at each step); the outcome when it comes.
fn react(
    console: &mut Console,
    flow: &mut ExamFlow,
    approver: &Approver,
    output: FlowOutput,
    out: &mut impl std::io::Write,
) -> Result<Option<TargetOutcome>, ConsoleError> {
    match output {
        FlowOutput::Held { plan_id, hash } => {
            let approved = console.act(|session, now| {
                Ok(flow.approve(now, plan_id, hash, approver.clone(), session))
            })?;
            if let Err(e) = approved {
                let _ = writeln!(out, "{plan_id}: the approval was not sent: {e}");
            }
        }
        FlowOutput::Log(LogLine { text, .. }) => {
            let _ = writeln!(out, "{text}");
        }
        FlowOutput::Outcome(outcome) => return Ok(Some(outcome)),
        FlowOutput::PlanRequested { .. }
        | FlowOutput::Proposed { .. }
        | FlowOutput::Accepted { .. }
        | FlowOutput::Contact { .. }
        | FlowOutput::Approved { .. }
        | FlowOutput::Following { .. }
        | FlowOutput::RetractRequested { .. } => {}
    }
    Ok(None)
}
