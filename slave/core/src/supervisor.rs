//! What admitted commands do. The supervisor owns the robot-side session state: the plan
//! waiting for approval, the running plan, the latched emergency stop and the link state of
//! the console in command. It answers every command with `Ok` (Ack) or a [`NackReason`] and
//! emits [`ExecRequest`]s, the only path to motion.

use std::collections::VecDeque;
use std::time::Duration;

use teleecho_protocol::{
    Approval, CommandBody, ModeRequest, NackReason, Plan, PlanHash, PlanId, RequestedMode,
    RobotMode,
};

use teleecho_protocol::validate::truncate_text;

use crate::envelope::Envelope;
use crate::exec::{ApprovedPlan, ExecRequest};
use crate::robot::{ControllerEvent, RobotView, check_plan};

/// How many consumed plan hashes are remembered to refuse a second approval of the same plan.
const CONSUMED_MEMORY: usize = 256;

#[derive(Debug, Clone)]
struct Proposal {
    plan: Plan,
    hash: PlanHash,
}

/// The robot-side state machine behind the command gate. See the module docs.
#[derive(Debug, Clone)]
pub struct Supervisor {
    envelope: Envelope,
    max_approval_validity: Duration,
    mode: RobotMode,
    estop_reason: Option<String>,
    /// Whether the latched e-stop came from the ambulance itself (its button), which only
    /// the ambulance can release.
    estop_local: bool,
    proposal: Option<Proposal>,
    active: Option<PlanId>,
    consumed: VecDeque<PlanHash>,
    link_lost: bool,
    robot: Option<RobotView>,
}

impl Supervisor {
    /// A supervisor at rest, no plan, no e-stop.
    pub fn new(envelope: Envelope, max_approval_validity: Duration) -> Supervisor {
        Supervisor {
            envelope,
            max_approval_validity,
            mode: RobotMode::Idle,
            estop_reason: None,
            estop_local: false,
            proposal: None,
            active: None,
            consumed: VecDeque::new(),
            link_lost: false,
            robot: None,
        }
    }

    /// Handles one admitted command from the console `console` at ambulance link time
    /// `now_us`. Returns the answer and appends what the robot loop must do to `exec`.
    pub fn handle(
        &mut self,
        now_us: u64,
        console: &str,
        body: CommandBody,
        exec: &mut VecDeque<ExecRequest>,
    ) -> Result<(), NackReason> {
        match body {
            CommandBody::Plan(plan) => self.propose(plan),
            CommandBody::Approval(approval) => {
                let approved = self.approve(now_us, console, &approval)?;
                exec.push_back(ExecRequest::RunPlan(approved));
                Ok(())
            }
            CommandBody::Abort(_) => {
                // Stopping is always allowed, whatever plan it names.
                self.stop_plans();
                if self.estop_reason.is_none() {
                    self.mode = self.mode_after_stop();
                }
                exec.push_back(ExecRequest::Abort);
                Ok(())
            }
            CommandBody::EStop(estop) => {
                self.stop_plans();
                self.mode = RobotMode::EStop;
                self.estop_reason = Some(estop.reason.clone());
                exec.push_back(ExecRequest::EStop {
                    reason: format!("{console}: {}", estop.reason),
                });
                Ok(())
            }
            CommandBody::EStopClear => {
                if self.estop_local {
                    return Err(NackReason::InvalidState {
                        detail:
                            "the ambulance's own emergency stop is released only at the ambulance"
                                .into(),
                    });
                }
                if self.estop_reason.take().is_some() {
                    self.mode = RobotMode::Holding;
                    exec.push_back(ExecRequest::EStopClear);
                }
                Ok(())
            }
            CommandBody::ModeRequest(ModeRequest { mode }) => self.request_mode(mode, exec),
        }
    }

    /// The ambulance's own emergency stop (a button beside the bed): latches like a
    /// console's, but only [`Supervisor::local_estop_clear`] releases it.
    pub fn local_estop(&mut self, reason: &str, exec: &mut VecDeque<ExecRequest>) {
        self.stop_plans();
        self.mode = RobotMode::EStop;
        self.estop_reason = Some(reason.to_owned());
        self.estop_local = true;
        exec.push_back(ExecRequest::EStop {
            reason: format!("ambulance: {reason}"),
        });
    }

    /// Releases the ambulance's own emergency stop; the robot holds, nothing moves.
    pub fn local_estop_clear(&mut self, exec: &mut VecDeque<ExecRequest>) {
        if self.estop_local && self.estop_reason.take().is_some() {
            self.estop_local = false;
            self.mode = RobotMode::Holding;
            exec.push_back(ExecRequest::EStopClear);
        }
    }

    /// The console in command fell silent: stop, void proposals and approvals.
    pub fn on_link_lost(&mut self, exec: &mut VecDeque<ExecRequest>) {
        if self.link_lost {
            return;
        }
        self.link_lost = true;
        self.stop_plans();
        if self.estop_reason.is_none() {
            self.mode = self.mode_after_stop();
        }
        exec.push_back(ExecRequest::LinkLost);
    }

    /// The mode the loop goes to when told to stop (an abort, a lost link), until it
    /// reports: on the patient it retracts, and a retraction goes on; elsewhere it holds.
    /// Never an at-rest guess for an arm that still moves.
    fn mode_after_stop(&self) -> RobotMode {
        match self.mode {
            RobotMode::Approaching
            | RobotMode::Contact
            | RobotMode::Scanning
            | RobotMode::Retracting => RobotMode::Retracting,
            _ => RobotMode::Holding,
        }
    }

    /// The console in command is heard again. Nothing resumes: a fresh approval is needed.
    pub fn on_link_restored(&mut self, exec: &mut VecDeque<ExecRequest>) {
        if self.link_lost {
            self.link_lost = false;
            exec.push_back(ExecRequest::LinkRestored);
        }
    }

    /// A console took command: its link is live. The robot loop hears `LinkRestored` if the
    /// previous console had been lost, so its requests always pair up. Nothing resumes.
    /// The memory of used approvals starts afresh: a new session has a new nonce, so an
    /// old approval cannot be replayed into it, and the same plan may be approved anew.
    pub fn on_console_attached(&mut self, exec: &mut VecDeque<ExecRequest>) {
        self.consumed.clear();
        self.on_link_restored(exec);
    }

    /// The robot loop's latest state and the slave's own view of the patient. Once set,
    /// every proposal and every approval is checked against it as the loop itself will
    /// check it before the first tick (reach, joint limits, clearance above the patient,
    /// where the probe is now), so a plan the loop would refuse is refused here with the
    /// reason. Without it (no robot attached) only the envelope is checked.
    pub fn set_robot_view(&mut self, view: RobotView) {
        self.robot = Some(view);
    }

    /// What the robot loop reported: its real mode, and plans it refused or ended.
    pub fn on_controller_event(&mut self, event: &ControllerEvent) {
        match event {
            ControllerEvent::ModeChanged { mode, .. } => {
                if self.estop_reason.is_none() {
                    self.mode = *mode;
                }
            }
            ControllerEvent::PlanRefused { plan_id, .. }
            | ControllerEvent::PlanEnded { plan_id } => {
                if self.active == Some(*plan_id) {
                    self.active = None;
                }
            }
            ControllerEvent::Fault { .. } | ControllerEvent::Landed { .. } => {}
        }
    }

    /// Whether the console in command is currently lost (or none is attached).
    pub fn link_lost(&self) -> bool {
        self.link_lost
    }

    /// Current (commanded) robot mode.
    pub fn mode(&self) -> RobotMode {
        self.mode
    }

    /// Whether an emergency stop is latched.
    pub fn estop_latched(&self) -> bool {
        self.estop_reason.is_some()
    }

    /// The plan awaiting approval, if any.
    pub fn awaiting_approval(&self) -> Option<PlanId> {
        self.proposal.as_ref().map(|p| p.plan.plan_id)
    }

    /// The plan running, if any.
    pub fn active_plan(&self) -> Option<PlanId> {
        self.active
    }

    fn propose(&mut self, plan: Plan) -> Result<(), NackReason> {
        self.refuse_if_estopped()?;
        self.refuse_if_link_lost()?;
        if let Some(active) = self.active {
            return Err(NackReason::InvalidState {
                detail: format!("{active} is running; abort it first"),
            });
        }
        if matches!(
            self.mode,
            RobotMode::Approaching | RobotMode::Contact | RobotMode::Scanning
        ) {
            return Err(NackReason::InvalidState {
                detail: "the probe is on the patient; retract first".into(),
            });
        }
        self.envelope
            .check(&plan)
            .map_err(|violation| NackReason::OutsideEnvelope {
                detail: truncate_text(&violation.to_string()),
            })?;
        self.check_with_robot(&plan)?;
        let hash = PlanHash::of(&plan).map_err(|e| NackReason::InvalidState {
            detail: format!("cannot hash plan: {e}"),
        })?;
        // A new proposal replaces an unapproved older one.
        self.proposal = Some(Proposal { plan, hash });
        Ok(())
    }

    fn approve(
        &mut self,
        now_us: u64,
        console: &str,
        approval: &Approval,
    ) -> Result<ApprovedPlan, NackReason> {
        self.refuse_if_estopped()?;
        self.refuse_if_link_lost()?;
        if self.consumed.contains(&approval.plan_hash) {
            return Err(NackReason::ApprovalReplayed);
        }
        let proposal = match &self.proposal {
            Some(p) if p.plan.plan_id == approval.plan_id => p,
            _ => {
                return Err(NackReason::UnknownPlan {
                    plan_id: approval.plan_id,
                });
            }
        };
        if proposal.hash != approval.plan_hash {
            return Err(NackReason::HashMismatch);
        }
        if approval.expires_at_us <= now_us {
            return Err(NackReason::ApprovalExpired {
                expires_at_us: approval.expires_at_us,
                now_us,
            });
        }
        let max_validity_us =
            u64::try_from(self.max_approval_validity.as_micros()).unwrap_or(u64::MAX);
        if approval.expires_at_us - now_us > max_validity_us {
            return Err(NackReason::ApprovalTooLong {
                max_validity_ms: max_validity_us / 1000,
            });
        }
        self.check_with_robot(&proposal.plan)?;
        let Some(proposal) = self.proposal.take() else {
            return Err(NackReason::UnknownPlan {
                plan_id: approval.plan_id,
            });
        };
        if self.consumed.len() == CONSUMED_MEMORY {
            self.consumed.pop_front();
        }
        self.consumed.push_back(proposal.hash);
        self.active = Some(proposal.plan.plan_id);
        self.mode = RobotMode::Moving;
        Ok(ApprovedPlan {
            plan: proposal.plan,
            hash: proposal.hash,
            operator: approval.operator.clone(),
            console: console.to_owned(),
        })
    }

    fn request_mode(
        &mut self,
        mode: RequestedMode,
        exec: &mut VecDeque<ExecRequest>,
    ) -> Result<(), NackReason> {
        self.refuse_if_estopped()?;
        match mode {
            RequestedMode::Hold => {
                self.stop_plans();
                self.mode = RobotMode::Holding;
                exec.push_back(ExecRequest::Hold);
            }
            RequestedMode::Retract => {
                self.stop_plans();
                self.mode = RobotMode::Retracting;
                exec.push_back(ExecRequest::Retract);
            }
            RequestedMode::Idle => {
                if let Some(active) = self.active {
                    return Err(NackReason::InvalidState {
                        detail: format!("{active} is running; abort it first"),
                    });
                }
                if !matches!(self.mode, RobotMode::Holding | RobotMode::Idle) {
                    return Err(NackReason::InvalidState {
                        detail: format!("idle only from hold, not from {:?}", self.mode),
                    });
                }
                self.mode = RobotMode::Idle;
                exec.push_back(ExecRequest::Idle);
            }
        }
        Ok(())
    }

    fn check_with_robot(&self, plan: &Plan) -> Result<(), NackReason> {
        let Some(view) = &self.robot else {
            return Ok(());
        };
        check_plan(
            plan,
            &view.limits,
            &view.arm,
            view.surface.as_deref(),
            &view.sample,
        )
        .map(|_| ())
        .map_err(|refusal| NackReason::OutsideEnvelope {
            detail: truncate_text(&refusal.to_string()),
        })
    }

    fn stop_plans(&mut self) {
        self.proposal = None;
        self.active = None;
    }

    fn refuse_if_estopped(&self) -> Result<(), NackReason> {
        match self.estop_reason {
            Some(_) => Err(NackReason::EStopLatched),
            None => Ok(()),
        }
    }

    fn refuse_if_link_lost(&self) -> Result<(), NackReason> {
        if self.link_lost {
            Err(NackReason::InvalidState {
                detail: "the control link is degraded".into(),
            })
        } else {
            Ok(())
        }
    }
}
