//! What the ambulance reports, and the flow's deadlines: how [`ExamFlow`] follows a plan
//! from its proposal to the arm at rest.
//!
//! The ambulance's answers are matched by command sequence number, so an answer to an
//! earlier proposal or stop never moves the current one on. A plan's end is decided only
//! by statuses the ambulance sent after it accepted the approval and, once a stop was
//! asked for, after it accepted the stop: `teleecho_slave_core::SlaveCore` keeps the
//! mode it assumed for a request in its status until the robot loop reports a mode that
//! has handled it, so the first status at rest after the stop's Ack is the stop's end.

use std::time::{Duration, Instant};

use teleecho_protocol::{Abort, CommandBody, Fault, NackReason, RobotMode, Status, WrenchSample};

use super::machine::ExamFlow;
use super::output::{FlowOutput, Outcome, StopKind};
use super::stage::Stage;
use crate::event::MasterEvent;
use crate::session::MasterSession;

/// Modes in which the arm is at rest, moving nothing on its own.
fn at_rest(mode: RobotMode) -> bool {
    matches!(
        mode,
        RobotMode::Holding | RobotMode::Idle | RobotMode::Fault | RobotMode::EStop
    )
}

/// Modes in which the probe is on the skin, regulating the force.
fn in_contact(mode: RobotMode) -> bool {
    matches!(mode, RobotMode::Contact | RobotMode::Scanning)
}

fn seconds(duration: Duration) -> f64 {
    duration.as_secs_f64()
}

impl ExamFlow {
    /// Takes in one session event (all of them, in order: the flow picks what concerns
    /// it). Writes the operator's log lines for faults, refusals and the link.
    pub fn handle_event(&mut self, now: Instant, event: &MasterEvent, session: &mut MasterSession) {
        match event {
            MasterEvent::RobotState(state) => self.robot = Some(state.clone()),
            MasterEvent::Wrench(sample) => self.on_wrench(sample),
            MasterEvent::Status(status) => self.on_status(now, status, session),
            MasterEvent::Acked { seq, .. } => self.on_answer(now, *seq, Ok(()), session),
            MasterEvent::Nacked {
                seq,
                command,
                reason,
            } => {
                self.log_fault(format!(
                    "the ambulance refused the {command} (#{seq}): {reason}"
                ));
                self.on_answer(now, *seq, Err(reason), session);
            }
            MasterEvent::Fault(fault) => self.on_fault(fault),
            MasterEvent::PeerLost { silent_for } => self.on_peer_lost(*silent_for),
            MasterEvent::PeerRecovered => {
                self.peer_lost = false;
                self.log("the ambulance is heard again".into());
            }
            // The plan's own Ack moved it to held (matched by sequence number).
            MasterEvent::AwaitingApproval { .. }
            | MasterEvent::Connected(_)
            | MasterEvent::Rejected(_)
            | MasterEvent::HandshakeTimedOut
            | MasterEvent::ProtocolViolation(_) => {}
        }
    }

    /// When to call [`ExamFlow::handle_timeout`] next, if anything waits on time.
    pub fn poll_timeout(&self) -> Option<Instant> {
        let track = &self.track;
        match &self.stage {
            Stage::Idle | Stage::Planning { .. } | Stage::Held { .. } => None,
            Stage::Proposed { .. } | Stage::Approved { .. } => track.awaiting.map(|a| a.deadline),
            Stage::Running { contact, .. } => match track.stop {
                Some(stop) => stop.deadline,
                None if *contact => track.hold_until,
                None => track.contact_deadline,
            },
        }
    }

    /// Acts on the deadlines due at `now`: an answer that did not come, the end of the
    /// contact hold, a landing or a stop that took too long.
    pub fn handle_timeout(&mut self, now: Instant, session: &mut MasterSession) {
        if self.poll_timeout().is_none_or(|due| due > now) {
            return;
        }
        let answer_s = seconds(self.config.answer_timeout);
        match &self.stage {
            Stage::Idle | Stage::Planning { .. } | Stage::Held { .. } => {}
            Stage::Proposed { plan_id, .. } | Stage::Approved { plan_id, .. } => {
                // The plan may yet be held or accepted, its answer lost: stop it for sure.
                let plan_id = Some(*plan_id);
                let what = if self.stage.is_approved() {
                    "approval"
                } else {
                    "proposal"
                };
                let sent = session.command(CommandBody::Abort(Abort { plan_id }));
                let abort = if sent.is_ok() { "; abort sent" } else { "" };
                self.finish(Outcome::Failed(format!(
                    "no answer to the {what} within {answer_s:.1} s{abort}"
                )));
            }
            Stage::Running { contact, .. } => match self.track.stop {
                Some(stop) if !stop.acked => self.finish(Outcome::Failed(format!(
                    "no answer to the {} within {answer_s:.1} s",
                    stop.kind.as_str()
                ))),
                Some(_) => {
                    let limit_s = self.config.motion_timeout.map_or(0.0, seconds);
                    self.finish(Outcome::Failed(format!(
                        "the arm did not come to rest within {limit_s:.0} s"
                    )));
                }
                None if *contact => self.retract_automatically(now, session),
                None => {
                    let limit_s = self.config.motion_timeout.map_or(0.0, seconds);
                    self.track
                        .failure
                        .get_or_insert_with(|| format!("no contact within {limit_s:.0} s"));
                    self.stop_after_deadline(now, session);
                }
            },
        }
    }

    /// Aborts a landing that missed its deadline and follows it to rest.
    fn stop_after_deadline(&mut self, now: Instant, session: &mut MasterSession) {
        let plan_id = self.stage.plan_id();
        match session.command(CommandBody::Abort(Abort { plan_id })) {
            Ok(seq) => self.follow_stop(now, StopKind::Abort, seq),
            Err(e) => self.finish(Outcome::Failed(format!("could not abort: {e}"))),
        }
    }

    /// An Ack (`Ok`) or Nack of command `seq`.
    fn on_answer(
        &mut self,
        now: Instant,
        seq: u64,
        answer: Result<(), &NackReason>,
        session: &mut MasterSession,
    ) {
        let awaited = self.track.awaiting.is_some_and(|a| a.seq == seq);
        match (&self.stage, answer) {
            (Stage::Proposed { .. }, answer) if awaited => self.proposal_answered(answer, session),
            (Stage::Approved { .. }, answer) if awaited => self.approval_answered(now, answer),
            _ => self.stop_answered(now, seq, answer),
        }
    }

    fn proposal_answered(&mut self, answer: Result<(), &NackReason>, session: &MasterSession) {
        let Stage::Proposed {
            plan_id,
            target,
            hash,
        } = &self.stage
        else {
            return;
        };
        let (plan_id, target, hash) = (*plan_id, target.clone(), *hash);
        if let Err(reason) = answer {
            self.finish(Outcome::Refused(format!(
                "the ambulance refused the plan: {reason}"
            )));
            return;
        }
        // The session marks the plan held on the same Ack; it must be ours, unchanged.
        let held = session
            .pending_plan(plan_id)
            .is_some_and(|p| p.held && p.hash == hash);
        if !held {
            self.finish(Outcome::Failed(
                "the ambulance acknowledged a plan the session no longer holds".into(),
            ));
            return;
        }
        self.track.awaiting = None;
        self.stage = Stage::Held {
            plan_id,
            target,
            hash,
        };
        self.log(format!(
            "{plan_id} held by the ambulance after its own checks: awaiting the operator's approval"
        ));
        self.outputs.push_back(FlowOutput::Held { plan_id, hash });
    }

    fn approval_answered(&mut self, now: Instant, answer: Result<(), &NackReason>) {
        let Stage::Approved {
            plan_id,
            target,
            hash,
            approver,
        } = &self.stage
        else {
            return;
        };
        if let Err(reason) = answer {
            let outcome = match self.track.stop.map(|s| s.kind) {
                // Stopped before the ambulance had answered: nothing ran, as asked.
                Some(StopKind::EStop) => Outcome::Aborted("emergency stop".into()),
                Some(_) => Outcome::Aborted("aborted by the operator".into()),
                None => Outcome::Refused(format!("the ambulance refused the approval: {reason}")),
            };
            self.finish(outcome);
            return;
        }
        let plan_id = *plan_id;
        self.stage = Stage::Running {
            plan_id,
            target: target.clone(),
            hash: *hash,
            approver: approver.clone(),
            mode: None,
            contact: false,
            stopping: self.track.stop.map(|s| s.kind),
        };
        self.track.awaiting = None;
        self.track.contact_deadline = Self::after(now, self.config.motion_timeout);
        self.log(format!("{plan_id} accepted for execution by the ambulance"));
        self.outputs.push_back(FlowOutput::Accepted {
            plan_id,
            contact_force_n: self.track.contact_force_n,
        });
    }

    /// An answer to the stop the flow follows (others are not the flow's).
    fn stop_answered(&mut self, now: Instant, seq: u64, answer: Result<(), &NackReason>) {
        let Some(stop) = self.track.stop.filter(|s| s.seq == seq && !s.acked) else {
            return;
        };
        match answer {
            Ok(()) => {
                self.track.stop = Some(super::machine::Stop {
                    acked: true,
                    deadline: Self::after(now, self.config.motion_timeout),
                    ..stop
                });
            }
            // An e-stop latched meanwhile: the arm stands still, the most a stop could
            // end in.
            Err(NackReason::EStopLatched) => {
                self.track
                    .failure
                    .get_or_insert_with(|| "emergency stop".into());
                if self.stage.is_running() {
                    self.decide(RobotMode::EStop);
                } else {
                    self.track.stop = Some(super::machine::Stop {
                        acked: true,
                        deadline: Self::after(now, self.config.motion_timeout),
                        ..stop
                    });
                }
            }
            Err(reason) => {
                let kind = stop.kind.as_str();
                self.finish(Outcome::Failed(format!(
                    "the ambulance refused the {kind}: {reason}"
                )));
            }
        }
    }

    fn on_status(&mut self, now: Instant, status: &Status, session: &mut MasterSession) {
        self.estop_latched = status.estop_latched;
        if status.estop_latched {
            match self.stage {
                Stage::Idle => {}
                Stage::Approved { .. } | Stage::Running { .. } => {
                    self.track
                        .failure
                        .get_or_insert_with(|| "emergency stop".into());
                }
                Stage::Planning { .. } | Stage::Proposed { .. } | Stage::Held { .. } => {
                    self.finish(Outcome::Aborted(
                        "emergency stop latched on the ambulance".into(),
                    ));
                }
            }
        }
        match &self.stage {
            // Every status after the plan's Ack names it while the ambulance holds it.
            Stage::Held { plan_id, .. } if status.awaiting_approval != Some(*plan_id) => {
                self.finish(Outcome::Failed(
                    "voided by the ambulance: it no longer holds the plan for approval".into(),
                ));
            }
            Stage::Running { .. } => self.follow(now, status.mode, session),
            _ => {}
        }
    }

    /// The running plan's mode, as the ambulance reports it.
    fn follow(&mut self, now: Instant, mode: RobotMode, session: &mut MasterSession) {
        let hold = self.config.hold_contact;
        let stop = self.track.stop;
        let Stage::Running {
            plan_id,
            target,
            mode: shown,
            contact,
            ..
        } = &mut self.stage
        else {
            return;
        };
        let plan_id = *plan_id;
        if *shown != Some(mode) {
            *shown = Some(mode);
            self.outputs
                .push_back(FlowOutput::Following { plan_id, mode });
        }
        if in_contact(mode) && !*contact && stop.is_none_or(|s| !s.acked) {
            *contact = true;
            let target = target.clone();
            self.track.contact_deadline = None;
            self.track.hold_until = Self::after(now, hold);
            self.log(format!("{target}: in contact; regulating the force"));
            self.outputs.push_back(FlowOutput::Contact { plan_id });
        }
        if !at_rest(mode) {
            return;
        }
        match stop {
            // A status from before the ambulance handled the stop.
            Some(stop) if !stop.acked => {}
            Some(_) => self.decide(mode),
            // Unattended, every landing ends with a retraction and the arm at rest, also
            // one the robot loop stopped (a fault, a refused plan): the next target then
            // starts from the entry pose, not from wherever the arm stopped.
            None if hold.is_some() => {
                if !self.stage.contact() && self.track.failure.is_none() {
                    self.track.failure = Some(format!("stopped in {mode:?} before contact"));
                }
                self.retract_automatically(now, session);
            }
            None => self.decide(mode),
        }
    }

    /// The arm rests in `mode` at the plan's end: the outcome.
    fn decide(&mut self, mode: RobotMode) {
        let contact = self.stage.contact();
        let outcome = match (self.track.failure.take(), self.track.stop.map(|s| s.kind)) {
            (Some(failure), _) => Outcome::Failed(failure),
            (None, Some(StopKind::Abort)) => Outcome::Aborted("aborted by the operator".into()),
            (None, Some(StopKind::EStop)) => Outcome::Failed("emergency stop".into()),
            (None, _) if contact => Outcome::Reached,
            (None, Some(StopKind::Retract { automatic: false })) => {
                Outcome::Aborted("retracted by the operator before contact".into())
            }
            (None, _) => Outcome::Failed(format!("stopped in {mode:?} before contact")),
        };
        self.finish(outcome);
    }

    fn on_wrench(&mut self, sample: &WrenchSample) {
        if self.stage.contact() && self.track.stop.is_none() {
            self.track.forces_n.push(sample.force_n[2]);
        }
    }

    fn on_fault(&mut self, fault: &Fault) {
        self.log_fault(format!(
            "ambulance fault {:?}: {}",
            fault.code, fault.detail
        ));
        // Only a running plan's faults are its own; the robot loop ends it and rests.
        if self.stage.is_running() {
            self.track
                .failure
                .get_or_insert_with(|| format!("{:?}: {}", fault.code, fault.detail));
        }
    }

    fn on_peer_lost(&mut self, silent_for: Duration) {
        self.peer_lost = true;
        let ms = silent_for.as_secs_f64() * 1e3;
        self.log_fault(format!(
            "the ambulance is silent ({ms:.0} ms): it holds or retracts on its own"
        ));
        // A plan being made may still be proposed once the ambulance is heard again;
        // anything sent is void on the ambulance's side (it drops proposals and stops
        // plans when it loses the console).
        if !matches!(self.stage, Stage::Idle | Stage::Planning { .. }) {
            self.finish(Outcome::Failed(format!(
                "the link was lost ({ms:.0} ms of silence): the ambulance holds or retracts on its own"
            )));
        }
    }
}
