//! What the supervisor's requests do to the controller: run a plan (after the loop's own
//! check of it), abort, retract, hold, idle, the e-stop and its release, the link state.

use crate::exec::{ApprovedPlan, ExecRequest};
use crate::robot::events::ControllerEvent;
use crate::robot::plan_check::check_plan;
use crate::robot::shaper::Shaper;

use super::{Controller, Phase, Running};

impl Controller {
    /// Handles one request from the supervisor at `now_s`. Reports the mode afterwards
    /// even when the request left it as it was (a retraction that had already ended, a hold
    /// while pressing, a refused plan): the supervisor assumes the mode a request asks for
    /// until the loop answers, and without an answer its status would keep that guess.
    /// Every mode reported from here on counts this request as handled, so the supervisor
    /// can tell them from reports made before the loop saw it.
    pub fn handle(&mut self, now_s: f64, request: ExecRequest) {
        self.requests_handled += 1;
        let before = self.mode();
        self.apply(now_s, request);
        if self.mode() == before {
            self.events.push_back(ControllerEvent::ModeChanged {
                mode: before,
                requests_handled: self.requests_handled,
            });
        }
    }

    fn apply(&mut self, now_s: f64, request: ExecRequest) {
        // A latched e-stop ignores everything but another e-stop, its release, and the
        // link state; nothing else may move the arm.
        if matches!(self.phase, Phase::EStop)
            && !matches!(
                request,
                ExecRequest::EStop { .. }
                    | ExecRequest::EStopClear
                    | ExecRequest::LinkLost
                    | ExecRequest::LinkRestored
            )
        {
            if let ExecRequest::RunPlan(approved) = &request {
                self.events.push_back(ControllerEvent::PlanRefused {
                    plan_id: approved.plan.plan_id,
                    detail: "emergency stop latched".into(),
                });
            }
            return;
        }
        let pressing = self.in_contact || matches!(self.phase, Phase::Approaching);
        let fault_retract = matches!(self.phase, Phase::Retracting { then_fault: true });
        match request {
            ExecRequest::RunPlan(approved) => self.start_plan(now_s, &approved),
            ExecRequest::Abort | ExecRequest::Retract => {
                if fault_retract {
                    // Already retracting from a fault: keep going.
                } else if pressing {
                    self.begin_retract(false);
                } else {
                    // In free motion there is nothing to lift from: stop where it is.
                    self.stop_and_hold();
                }
            }
            ExecRequest::EStop { reason } => self.estop(&reason),
            ExecRequest::EStopClear => {
                if matches!(self.phase, Phase::EStop) {
                    self.set_phase(Phase::Holding);
                }
            }
            ExecRequest::Hold => {
                if matches!(self.phase, Phase::Contact | Phase::Scanning) {
                    self.end_plan();
                    // In contact, holding means keeping the force, not the pose: a
                    // breathing chest would otherwise swing it.
                    self.set_phase(Phase::Contact);
                } else if !pressing && !fault_retract {
                    self.stop_and_hold();
                }
                // A hold cannot cancel a fault's retraction or an approach's lift-off.
            }
            ExecRequest::Idle => {
                if matches!(self.phase, Phase::Holding | Phase::Idle) && !self.in_contact {
                    self.set_phase(Phase::Idle);
                }
            }
            ExecRequest::LinkLost => self.on_link_lost(),
            ExecRequest::LinkRestored => self.link_lost = false,
        }
    }

    fn start_plan(&mut self, now_s: f64, approved: &ApprovedPlan) {
        let plan_id = approved.plan.plan_id;
        let refuse = |this: &mut Controller, detail: String| {
            this.events
                .push_back(ControllerEvent::PlanRefused { plan_id, detail });
        };
        let timeout_s = self.config.limits.watchdog_timeout_s;
        let fresh = self
            .last_link_pulse_s
            .is_some_and(|pulse| now_s - pulse <= timeout_s);
        if self.link_lost || !fresh {
            return refuse(self, "the control link is lost".into());
        }
        if !self.sensor_ok {
            return refuse(self, "the F/T sensor is faulty".into());
        }
        match self.phase {
            Phase::Idle | Phase::Holding | Phase::Fault => {}
            other => return refuse(self, format!("cannot start a plan in {:?}", other.mode())),
        }
        if self.in_contact {
            return refuse(self, "the probe is in contact; retract first".into());
        }
        let Some(reading) = self.last_reading.clone() else {
            return refuse(self, "no arm state yet".into());
        };
        let checked = match check_plan(
            &approved.plan,
            &self.config.limits,
            &self.arm,
            self.surface.as_deref(),
            &reading.arm,
        ) {
            Ok(checked) => checked,
            Err(refusal) => return refuse(self, refusal.to_string()),
        };
        self.entry = Some(checked.entry);
        self.max_depth_m = Some(checked.entry_height_m + self.config.limits.max_depth_past_goal_m);
        self.depth_m = 0.0;
        self.force_loop = None;
        self.settled_since_s = None;
        self.running = Some(Running {
            checked,
            landed: false,
        });
        // The commanded pose starts from the measured one: the plan begins where the probe is.
        self.shaper = Some(Shaper::at(reading.arm.robot_base_from_probe_tip));
        self.set_phase(Phase::Moving { started_s: now_s });
    }
}
