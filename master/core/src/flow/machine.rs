//! [`ExamFlow`]: its state and the operator's acts up to the approval (the registration,
//! a goal, a plan's result, the approval). The stops are in `stops.rs`, what the ambulance
//! reports in `events.rs`.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use teleecho_protocol::{Plan, PlanHash, PlanId, RobotState};

use super::config::FlowConfig;
use super::error::FlowError;
use super::output::{
    Approver, FlowOutput, LogLine, Outcome, PlanFate, PlanTicket, ProposalSummary, StopKind,
    TargetOutcome,
};
use super::stage::Stage;
use crate::fit::FitQuality;
use crate::session::MasterSession;

/// The registration as far as planning cares.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Registration {
    /// No fit yet (or a re-fit started).
    None,
    /// The latest fit is not trustworthy.
    Untrusted,
    /// The latest fit is trustworthy, not yet approved.
    Trusted,
    /// The operator approved a trustworthy fit, and the fit has stayed trustworthy since.
    Approved,
}

/// A command whose answer moves the stage on, and when it must have come.
#[derive(Debug, Clone, Copy)]
pub(super) struct Awaited {
    pub(super) seq: u64,
    pub(super) deadline: Instant,
}

/// A stop the flow follows to rest. Only statuses after its Ack decide the plan's end: a
/// status sent before the ambulance handled the stop describes the motion it stopped.
#[derive(Debug, Clone, Copy)]
pub(super) struct Stop {
    pub(super) kind: StopKind,
    pub(super) seq: u64,
    pub(super) acked: bool,
    /// Before the Ack, the answer's deadline; after it, the deadline to rest, if any.
    pub(super) deadline: Option<Instant>,
}

/// Bookkeeping of the target in progress that the stage does not show.
#[derive(Debug, Default)]
pub(super) struct Track {
    /// The proposal (stage Proposed) or the approval (stage Approved) awaiting its answer.
    pub(super) awaiting: Option<Awaited>,
    /// The stop asked for, once the approval went out.
    pub(super) stop: Option<Stop>,
    /// The plan's contact force setpoint, newtons.
    pub(super) contact_force_n: f64,
    /// When the flow retracts by itself ([`FlowConfig::hold_contact`]).
    pub(super) hold_until: Option<Instant>,
    /// When the landing must have reached contact ([`FlowConfig::motion_timeout`]).
    pub(super) contact_deadline: Option<Instant>,
    /// Axial force samples during contact, newtons.
    pub(super) forces_n: Vec<f64>,
    /// The first fault (or other failure) seen while the plan ran: the outcome, once at rest.
    pub(super) failure: Option<String>,
}

/// The exam's one workflow, sans-IO: registration approved → goal chosen → plan
/// requested → plan made → proposed → held by the ambulance → approved by an operator act
/// → accepted → followed (moving, approaching, contact) → retracted → one outcome per
/// target. The console's window, the headless exam and the tests drive this one machine.
///
/// It composes with [`MasterSession`] rather than owning it: every shell already owns its
/// session (the window's backend, the headless console, the tests' simulated link) and
/// sends commands outside the exam through it (releasing an e-stop). Every method that
/// acts takes the session, so an Approval is still sent only by [`MasterSession::approve`],
/// reached only from [`ExamFlow::approve`], which only an operator's act (or the
/// autopilot, recorded as such) calls.
///
/// Planning takes seconds of CPU and stays outside: the flow asks for a plan
/// ([`FlowOutput::PlanRequested`]) and is told the result ([`ExamFlow::planned`]). Plan
/// ids are the flow's own, one per goal chosen, so an id is also its generation: a result
/// is current only while the flow still plans that id, and one that comes back after an
/// abort, an emergency stop, a re-fit or a new session is dropped.
///
/// A target's end is decided with the arm at rest, from the ambulance's statuses (never
/// from the console's guess of the motion): contact and no fault is reached, a fault or a
/// lost link is a failure, the operator's stop an abort.
///
/// Drive it like quinn-proto: pass every [`crate::MasterEvent`] to
/// [`ExamFlow::handle_event`], call [`ExamFlow::handle_timeout`] at
/// [`ExamFlow::poll_timeout`], send what the session queued, and act on
/// [`ExamFlow::poll_output`]. Time is always an argument.
#[derive(Debug)]
pub struct ExamFlow {
    pub(super) config: FlowConfig,
    pub(super) registration: Registration,
    pub(super) robot: Option<RobotState>,
    pub(super) estop_latched: bool,
    pub(super) peer_lost: bool,
    next_plan_id: u64,
    pub(super) stage: Stage,
    pub(super) track: Track,
    pub(super) outputs: VecDeque<FlowOutput>,
}

impl ExamFlow {
    /// A flow with nothing registered and no target in progress.
    pub fn new(config: FlowConfig) -> ExamFlow {
        ExamFlow {
            config,
            registration: Registration::None,
            robot: None,
            estop_latched: false,
            peer_lost: false,
            next_plan_id: 1,
            stage: Stage::Idle,
            track: Track::default(),
            outputs: VecDeque::new(),
        }
    }

    /// The policy it runs.
    pub fn config(&self) -> &FlowConfig {
        &self.config
    }

    /// Where the target in progress is.
    pub fn stage(&self) -> &Stage {
        &self.stage
    }

    /// Whether the operator's approval of the registration stands.
    pub fn fit_approved(&self) -> bool {
        self.registration == Registration::Approved
    }

    /// The arm's latest state, as the next plan would start from it.
    pub fn robot_state(&self) -> Option<&RobotState> {
        self.robot.as_ref()
    }

    /// The next output for the shell.
    pub fn poll_output(&mut self) -> Option<FlowOutput> {
        self.outputs.pop_front()
    }

    /// A new fit of the torso came in. An approved registration whose fit stops being
    /// trustworthy is no longer approved: what the operator approved no longer holds.
    pub fn fit_updated(&mut self, quality: &FitQuality) {
        self.registration = match (self.registration, quality.trustworthy) {
            (Registration::Approved, true) => Registration::Approved,
            (Registration::Approved, false) => {
                let why = quality
                    .reason
                    .map_or_else(|| "no reason given".to_owned(), |r| r.to_string());
                self.log_fault(format!(
                    "the fit is no longer trustworthy ({why}): planning waits; the registration must be approved again"
                ));
                Registration::Untrusted
            }
            (_, true) => Registration::Trusted,
            (_, false) => Registration::Untrusted,
        };
    }

    /// The operator approves the registration: targets and plans come from this fit.
    pub fn approve_fit(&mut self, approver: &Approver) -> Result<(), FlowError> {
        if approver.is_autopilot() && !self.config.allow_autopilot {
            return Err(FlowError::AutopilotNotAllowed);
        }
        match self.registration {
            Registration::None => Err(FlowError::NoFit),
            Registration::Untrusted => Err(FlowError::FitNotTrustworthy),
            Registration::Trusted | Registration::Approved => {
                self.registration = Registration::Approved;
                self.log(format!(
                    "registration approved ({approver}): targets and plans use this fit"
                ));
                Ok(())
            }
        }
    }

    /// The operator starts the fit afresh: the registration must be approved again, and
    /// a plan still being made on the old fit is dropped.
    pub fn refit(&mut self) {
        self.registration = Registration::None;
        if matches!(self.stage, Stage::Planning { .. }) {
            self.finish(Outcome::Aborted("the fit was restarted".into()));
        }
    }

    /// The operator chose a goal: the flow asks for its plan ([`FlowOutput::PlanRequested`])
    /// and returns the plan's id and starting state. Refused without a session, while the
    /// ambulance is silent or e-stopped, without an approved registration (unless
    /// [`FlowConfig::require_registration`] is off), while another target is in progress,
    /// or before the arm's state has arrived.
    pub fn choose(
        &mut self,
        target: &str,
        session: &MasterSession,
    ) -> Result<PlanTicket, FlowError> {
        if !session.is_established() {
            return Err(FlowError::NotConnected);
        }
        if self.peer_lost {
            return Err(FlowError::PeerLost);
        }
        if self.estop_latched {
            return Err(FlowError::EStopLatched);
        }
        match self.registration {
            _ if !self.config.require_registration => {}
            Registration::Approved => {}
            Registration::Untrusted => return Err(FlowError::FitNotTrustworthy),
            Registration::None | Registration::Trusted => return Err(FlowError::FitNotApproved),
        }
        if let Some(plan_id) = self.stage.plan_id() {
            return Err(FlowError::Busy(plan_id));
        }
        let state = self.robot.clone().ok_or(FlowError::NoRobotState)?;
        let plan_id = PlanId(self.next_plan_id);
        self.next_plan_id += 1;
        self.stage = Stage::Planning {
            plan_id,
            target: target.to_owned(),
        };
        self.track = Track::default();
        self.log(format!("{target}: planning {plan_id}"));
        self.outputs.push_back(FlowOutput::PlanRequested {
            plan_id,
            target: target.to_owned(),
            state: state.clone(),
        });
        Ok(PlanTicket { plan_id, state })
    }

    /// The plan asked for as `plan_id` was made (`Ok`) or refused by the planner (`Err`,
    /// its reason). A current plan is proposed to the ambulance at once; a stale one
    /// (see [`PlanFate::Dropped`]) is dropped.
    pub fn planned(
        &mut self,
        now: Instant,
        plan_id: PlanId,
        result: Result<Plan, String>,
        session: &mut MasterSession,
    ) -> PlanFate {
        let target = match &self.stage {
            Stage::Planning { plan_id: p, target } if *p == plan_id => target.clone(),
            _ => {
                tracing::debug!(%plan_id, "a stale plan result is dropped");
                return PlanFate::Dropped;
            }
        };
        let plan = match result {
            Ok(plan) if plan.plan_id == plan_id => plan,
            Ok(plan) => {
                let other = plan.plan_id;
                self.finish(Outcome::Failed(format!(
                    "the planner returned {other} for {plan_id}"
                )));
                return PlanFate::Ended;
            }
            Err(why) => {
                self.finish(Outcome::Refused(format!("plan refused: {why}")));
                return PlanFate::Ended;
            }
        };
        let summary = ProposalSummary {
            label: plan.label.clone(),
            waypoints: plan.waypoints.len(),
            duration_s: plan.waypoints.last().map_or(0.0, |w| w.time_from_start_s),
            contact_force_n: plan.contact_force_n,
        };
        let (seq, hash) = match session.propose_with_seq(plan) {
            Ok(sent) => sent,
            Err(e) => {
                self.finish(Outcome::Failed(format!("could not propose the plan: {e}")));
                return PlanFate::Ended;
            }
        };
        self.track.awaiting = Some(Awaited {
            seq,
            deadline: now + self.config.answer_timeout,
        });
        self.track.contact_force_n = summary.contact_force_n;
        self.stage = Stage::Proposed {
            plan_id,
            target: target.clone(),
            hash,
        };
        self.log(format!(
            "{plan_id} to {target} proposed: {} waypoints, {:.2} s, hash {hash}",
            summary.waypoints, summary.duration_s
        ));
        self.outputs.push_back(FlowOutput::Proposed {
            plan_id,
            target,
            hash,
            summary,
        });
        PlanFate::Proposed(hash)
    }

    /// The operator approves the plan on show: it must be the plan the ambulance holds,
    /// with the hash the operator saw. The only path to [`MasterSession::approve`].
    /// Returns the approval's command sequence number.
    pub fn approve(
        &mut self,
        now: Instant,
        plan_id: PlanId,
        hash: PlanHash,
        approver: Approver,
        session: &mut MasterSession,
    ) -> Result<u64, FlowError> {
        if approver.is_autopilot() && !self.config.allow_autopilot {
            return Err(FlowError::AutopilotNotAllowed);
        }
        let (held_hash, target) = match &self.stage {
            Stage::Held {
                plan_id: held,
                hash,
                target,
            } if *held == plan_id => (*hash, target.clone()),
            _ => return Err(FlowError::NotHeld(plan_id)),
        };
        if held_hash != hash {
            return Err(FlowError::HashMismatch(plan_id));
        }
        let seq = session.approve(now, plan_id, &approver.operator_text())?;
        self.track.awaiting = Some(Awaited {
            seq,
            deadline: now + self.config.answer_timeout,
        });
        self.log(format!("{plan_id} approved by {approver}"));
        self.outputs.push_back(FlowOutput::Approved {
            plan_id,
            approver: approver.clone(),
        });
        self.stage = Stage::Approved {
            plan_id,
            target,
            hash,
            approver,
        };
        Ok(seq)
    }

    /// Ends the target in progress with `outcome`: one [`FlowOutput::Outcome`] and a log
    /// line, then idle.
    pub(super) fn finish(&mut self, outcome: Outcome) {
        let stage = std::mem::replace(&mut self.stage, Stage::Idle);
        let track = std::mem::take(&mut self.track);
        let Some(plan_id) = stage.plan_id() else {
            return;
        };
        let approver = match &stage {
            Stage::Approved { approver, .. } | Stage::Running { approver, .. } => {
                Some(approver.clone())
            }
            _ => None,
        };
        let record = TargetOutcome {
            plan_id,
            target: stage.target().unwrap_or_default().to_owned(),
            outcome,
            hash: stage.hash(),
            approver,
            contact: stage.contact(),
            forces_n: track.forces_n,
        };
        let force = match record.median_force_n() {
            Some(median) => format!(
                " (contact force {median:.2} N, median of {} samples)",
                record.forces_n.len()
            ),
            None => String::new(),
        };
        let text = format!("{plan_id} to {}: {}{force}", record.target, record.outcome);
        match record.outcome {
            Outcome::Reached | Outcome::Aborted(_) => self.log(text),
            Outcome::Refused(_) | Outcome::Failed(_) => self.log_fault(text),
        }
        self.outputs.push_back(FlowOutput::Outcome(record));
    }

    /// A line for the operator's log.
    pub(super) fn log(&mut self, text: String) {
        tracing::info!("{text}");
        self.outputs
            .push_back(FlowOutput::Log(LogLine { text, fault: false }));
    }

    /// A fault line for the operator's log.
    pub(super) fn log_fault(&mut self, text: String) {
        tracing::warn!("{text}");
        self.outputs
            .push_back(FlowOutput::Log(LogLine { text, fault: true }));
    }

    /// `now + limit`, if there is a limit.
    pub(super) fn after(now: Instant, limit: Option<Duration>) -> Option<Instant> {
        limit.map(|limit| now + limit)
    }
}
