//! Following one plan through the ambulance: propose it, wait until the ambulance holds
//! it, approve it (the automatic approval of a headless loopback run, said so), follow the
//! robot loop to contact and the force it settles at, retract, and report the outcome.

use std::time::Duration;

use crate::console::{Console, ConsoleError};

/// Proposes `plan`, waits until the ambulance holds it, approves it as `operator` (the
/// automatic approval of a headless loopback run, said so in `out`) and waits for the
/// ambulance to accept it for execution. Returns the plan's hash, or the ambulance's
/// reason for refusing the plan or the approval (`Ok(Err(reason))`).
pub async fn propose_and_approve(
    console: &mut Console,
    plan: teleecho_protocol::Plan,
    operator: &str,
    out: &mut impl std::io::Write,
) -> Result<Result<teleecho_protocol::PlanHash, String>, ConsoleError> {
    use teleecho_master_core::MasterEvent;

    const STEP: Duration = Duration::from_secs(5);
    let plan_id = plan.plan_id;
    let hash = console.act(|session, _| session.propose(plan))?;
    let _ = writeln!(out, "{plan_id} proposed, hash {hash}");
    let held = console
        .wait_for(
            "the ambulance to hold the plan",
            STEP,
            |event| match event {
                MasterEvent::AwaitingApproval { plan_id: id, .. } if id == plan_id => Some(Ok(())),
                MasterEvent::Nacked { reason, .. } => Some(Err(reason)),
                _ => None,
            },
        )
        .await?;
    if let Err(reason) = held {
        return Ok(Err(format!("plan refused: {reason}")));
    }
    let _ = writeln!(out, "{plan_id} held by the ambulance, awaiting approval");
    let seq = console.act(|session, now| session.approve(now, plan_id, operator))?;
    let _ = writeln!(
        out,
        "{plan_id} approved by {operator} (auto-approved: headless loopback)"
    );
    let accepted = console
        .wait_for("the approval's answer", STEP, |event| match event {
            MasterEvent::Acked { seq: s, .. } if s == seq => Some(Ok(())),
            MasterEvent::Nacked { seq: s, reason, .. } if s == seq => Some(Err(reason)),
            _ => None,
        })
        .await?;
    if let Err(reason) = accepted {
        return Ok(Err(format!("approval refused: {reason}")));
    }
    let _ = writeln!(out, "{plan_id} accepted for execution by the ambulance");
    Ok(Ok(hash))
}

/// How an approved landing went.
#[derive(Debug, Clone, Default)]
pub struct LandingOutcome {
    /// The probe reached the skin (the ambulance reported contact).
    pub contact: bool,
    /// Axial force samples during the hold, newtons.
    pub forces_n: Vec<f64>,
    /// The first fault the ambulance reported from the approval on, if any: the robot
    /// loop stopped the landing (before contact, or during the hold) or the retraction.
    pub fault: Option<teleecho_protocol::Fault>,
}

/// What ends one wait while the probe holds contact.
enum Held {
    Force(f64),
    Fault(teleecho_protocol::Fault),
}

/// Modes in which the arm is at rest, moving nothing on its own.
fn at_rest(mode: teleecho_protocol::RobotMode) -> bool {
    use teleecho_protocol::RobotMode;
    matches!(
        mode,
        RobotMode::Holding | RobotMode::Fault | RobotMode::EStop | RobotMode::Idle
    )
}

/// Follows an approved landing: the modes the ambulance reports, the force over `hold`
/// of contact, then a retraction to the entry pose. Every landing ends with a retraction
/// request and the arm at rest, also one the robot loop stopped: a fault (a missed
/// deadline, a lost link, a limit) is an outcome recorded in [`LandingOutcome::fault`],
/// never a wait for a mode the ambulance will not reach.
pub async fn follow_landing(
    console: &mut Console,
    hold: Duration,
    out: &mut impl std::io::Write,
) -> Result<LandingOutcome, ConsoleError> {
    use teleecho_master_core::MasterEvent;
    use teleecho_protocol::RobotMode;

    const LANDING: Duration = Duration::from_secs(40);
    let mut outcome = LandingOutcome::default();
    let touched = console
        .wait_for(
            "the probe to touch the skin",
            LANDING,
            |event| match event {
                MasterEvent::Status(status) if status.mode == RobotMode::Contact => Some(Ok(())),
                MasterEvent::Fault(fault) => Some(Err(fault)),
                _ => None,
            },
        )
        .await?;
    match touched {
        Ok(()) => {
            outcome.contact = true;
            let _ = writeln!(out, "in contact; regulating the force");
            hold_contact(console, hold, &mut outcome).await?;
            let mut sorted = outcome.forces_n.clone();
            sorted.sort_by(f64::total_cmp);
            if let Some(median) = sorted.get(sorted.len() / 2) {
                let _ = writeln!(
                    out,
                    "contact force {median:.2} N (median of {} samples, setpoint 5 N)",
                    sorted.len()
                );
            }
        }
        Err(fault) => outcome.fault = Some(fault),
    }
    if let Some(fault) = &outcome.fault {
        let _ = writeln!(
            out,
            "landing stopped by the ambulance ({:?}); retracting",
            fault.code
        );
    }
    let rest = retract(console, &mut outcome).await?;
    if rest == RobotMode::Holding {
        let _ = writeln!(out, "retracted to the entry pose; holding");
    } else {
        let _ = writeln!(out, "retraction ended; the arm rests in {rest:?}");
    }
    Ok(outcome)
}

/// Collects the axial force for `hold` of contact, or until the ambulance reports a fault
/// (the loop then releases the force and retracts by itself).
async fn hold_contact(
    console: &mut Console,
    hold: Duration,
    outcome: &mut LandingOutcome,
) -> Result<(), ConsoleError> {
    use teleecho_master_core::MasterEvent;

    let until = teleecho_link::clock::now() + hold;
    loop {
        let remaining = until.saturating_duration_since(teleecho_link::clock::now());
        if remaining.is_zero() {
            break;
        }
        match console
            .wait_for("a wrench sample", remaining, |event| match event {
                MasterEvent::Wrench(w) => Some(Held::Force(w.force_n[2])),
                MasterEvent::Fault(fault) => Some(Held::Fault(fault)),
                _ => None,
            })
            .await
        {
            Ok(Held::Force(force_n)) => outcome.forces_n.push(force_n),
            Ok(Held::Fault(fault)) => {
                outcome.fault = Some(fault);
                break;
            }
            Err(ConsoleError::Timeout { .. }) => break,
            Err(e) => return Err(e),
        }
    }
    Ok(())
}

/// Asks the ambulance to retract and waits until the arm is at rest; returns the mode it
/// rests in (`Holding` at the entry pose, `Fault` after a fault's own retraction). Only
/// statuses sent after the request's acknowledgement count, so none from before it can
/// pass for its outcome; and the ambulance's status after the acknowledgement says
/// `Retracting` until its robot loop reports its mode having handled the retraction (a
/// mode the loop reported earlier, even one that reaches the supervisor later, is left
/// out: see `teleecho_slave_core::SlaveCore`), so the first at-rest status is this
/// retraction's outcome.
async fn retract(
    console: &mut Console,
    outcome: &mut LandingOutcome,
) -> Result<teleecho_protocol::RobotMode, ConsoleError> {
    use teleecho_master_core::MasterEvent;
    use teleecho_protocol::{CommandBody, ModeRequest, RequestedMode};

    const ANSWER: Duration = Duration::from_secs(5);
    const RETRACTION: Duration = Duration::from_secs(40);
    let seq = console.act(|session, _| {
        session.command(CommandBody::ModeRequest(ModeRequest {
            mode: RequestedMode::Retract,
        }))
    })?;
    let answer = console
        .wait_for("the retraction's answer", ANSWER, |event| match event {
            MasterEvent::Acked { seq: s, .. } if s == seq => Some(Ok(())),
            MasterEvent::Nacked { seq: s, reason, .. } if s == seq => Some(Err(reason)),
            MasterEvent::Fault(fault) => {
                outcome.fault.get_or_insert(fault);
                None
            }
            _ => None,
        })
        .await?;
    match answer {
        Ok(()) => {}
        // An e-stop latched meanwhile (its fault was heard): the arm stands still, the
        // most a retraction could end in.
        Err(teleecho_protocol::NackReason::EStopLatched) => {
            return Ok(teleecho_protocol::RobotMode::EStop);
        }
        Err(reason) => {
            return Err(ConsoleError::ProtocolViolation(format!(
                "the ambulance refused to retract the probe: {reason}"
            )));
        }
    }
    console
        .wait_for("the probe to retract", RETRACTION, |event| match event {
            MasterEvent::Status(status) if at_rest(status.mode) => Some(status.mode),
            MasterEvent::Fault(fault) => {
                outcome.fault.get_or_insert(fault);
                None
            }
            _ => None,
        })
        .await
}
