//! The operator's stops (discard, abort, retract, emergency stop) and the end of a
//! session: what each voids at once and what it follows to rest.

use std::time::Instant;

use teleecho_protocol::{Abort, CommandBody, EStop, ModeRequest, RequestedMode};

use super::error::FlowError;
use super::machine::{ExamFlow, Registration, Stop};
use super::output::{FlowOutput, Outcome, StopKind};
use super::stage::Stage;
use crate::session::MasterSession;

impl ExamFlow {
    /// The operator withdraws the plan proposed or held (nothing of it has been
    /// approved): the ambulance is told to drop it. Returns the abort's sequence number.
    pub fn discard(&mut self, session: &mut MasterSession) -> Result<u64, FlowError> {
        if !matches!(self.stage, Stage::Proposed { .. } | Stage::Held { .. }) {
            return Err(FlowError::NothingToDiscard);
        }
        let plan_id = self.stage.plan_id();
        let seq = session.command(CommandBody::Abort(Abort { plan_id }))?;
        self.finish(Outcome::Aborted("discarded by the operator".into()));
        Ok(seq)
    }

    /// The operator aborts: the ambulance stops whatever runs and drops what it holds
    /// (the abort is sent whatever the stage: stopping is never refused). A plan being
    /// made or held ends at once; an approved one is followed to rest. Returns the
    /// abort's sequence number.
    pub fn abort(&mut self, now: Instant, session: &mut MasterSession) -> Result<u64, FlowError> {
        let plan_id = self.stage.plan_id();
        let sent = session.command(CommandBody::Abort(Abort { plan_id }));
        if !self.stage.is_approved() {
            if !self.stage.is_idle() {
                self.finish(Outcome::Aborted("aborted by the operator".into()));
            }
        } else if let Ok(seq) = sent {
            self.follow_stop(now, StopKind::Abort, seq);
        }
        Ok(sent?)
    }

    /// The operator asks for the probe to be lifted back to the entry pose (sent whatever
    /// the stage, e.g. after a lost link). An approved plan is followed until the arm
    /// rests; a held plan is void (the ambulance drops it). Returns the sequence number.
    pub fn retract(&mut self, now: Instant, session: &mut MasterSession) -> Result<u64, FlowError> {
        let seq = session.command(CommandBody::ModeRequest(ModeRequest {
            mode: RequestedMode::Retract,
        }))?;
        match self.stage {
            Stage::Approved { .. } | Stage::Running { .. } => {
                self.follow_stop(now, StopKind::Retract { automatic: false }, seq);
            }
            Stage::Proposed { .. } | Stage::Held { .. } => self.finish(Outcome::Aborted(
                "the operator retracted the probe: the plan held is void".into(),
            )),
            Stage::Idle | Stage::Planning { .. } => {}
        }
        Ok(seq)
    }

    /// The operator's emergency stop: everything in flight is void (a plan being made is
    /// dropped, a held one ends); an approved plan is followed to rest and fails. Returns
    /// the e-stop's sequence number.
    pub fn estop(
        &mut self,
        now: Instant,
        reason: &str,
        session: &mut MasterSession,
    ) -> Result<u64, FlowError> {
        let sent = session.command(CommandBody::EStop(EStop {
            reason: reason.to_owned(),
        }));
        if self.stage.is_approved() {
            self.track
                .failure
                .get_or_insert_with(|| "emergency stop".into());
            if let Ok(seq) = sent {
                self.follow_stop(now, StopKind::EStop, seq);
            }
        } else if !self.stage.is_idle() {
            self.finish(Outcome::Aborted("emergency stop".into()));
        }
        Ok(sent?)
    }

    /// The session ended (closed, refused, lost for good): whatever was in progress is
    /// over, and a new session starts with a new registration and no robot state.
    pub fn session_ended(&mut self, why: &str) {
        match self.stage {
            Stage::Idle => {}
            Stage::Planning { .. } => {
                self.finish(Outcome::Aborted(format!("the session ended: {why}")))
            }
            _ => self.finish(Outcome::Failed(format!("the session ended: {why}"))),
        }
        self.registration = Registration::None;
        self.robot = None;
        self.estop_latched = false;
        self.peer_lost = false;
    }

    /// Follows `kind` (sent as `seq`) as the end of the approved plan.
    pub(super) fn follow_stop(&mut self, now: Instant, kind: StopKind, seq: u64) {
        self.track.stop = Some(Stop {
            kind,
            seq,
            acked: false,
            deadline: Some(now + self.config.answer_timeout),
        });
        if let Stage::Running { stopping, .. } = &mut self.stage {
            *stopping = Some(kind);
        }
        if let (StopKind::Retract { automatic }, Some(plan_id)) = (kind, self.stage.plan_id()) {
            self.outputs
                .push_back(FlowOutput::RetractRequested { plan_id, automatic });
        }
    }

    /// The flow's own retraction ([`crate::flow::FlowConfig::hold_contact`]); a refusal to send ends
    /// the plan as failed (the session is gone).
    pub(super) fn retract_automatically(&mut self, now: Instant, session: &mut MasterSession) {
        match session.command(CommandBody::ModeRequest(ModeRequest {
            mode: RequestedMode::Retract,
        })) {
            Ok(seq) => {
                self.log("retracting to the entry pose".into());
                self.follow_stop(now, StopKind::Retract { automatic: true }, seq);
            }
            Err(e) => self.finish(Outcome::Failed(format!("could not retract: {e}"))),
        }
    }
}
