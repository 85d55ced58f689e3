//! What the controller does when a limit breaks, the link is lost or the e-stop is
//! pressed: hold (braking to a stop), retract along the probe axis to the entry pose, or
//! back off at once; and the phase changes and events these report.

use nalgebra::{Isometry3, Point3};
use teleecho_protocol::FaultCode;

use crate::robot::events::ControllerEvent;
use crate::robot::guards::{self, Breach, Reaction};
use crate::robot::pose::{along_axis, probe_axis};

use super::{Controller, Phase};

impl Controller {
    /// What a breach of a motion limit calls for in this phase: retract while pressing
    /// (approaching or in contact), hold in free motion.
    pub(super) fn reaction_for_motion(&self) -> Reaction {
        if self.in_contact || matches!(self.phase, Phase::Approaching) {
            Reaction::Retract
        } else {
            Reaction::Hold
        }
    }

    /// The link to the commanding console is lost: retract while pressing, hold in free
    /// motion.
    pub(super) fn on_link_lost(&mut self) {
        self.link_lost = true;
        if !self.phase.is_active() {
            return;
        }
        let detail;
        if self.in_contact || matches!(self.phase, Phase::Approaching) {
            detail = "control link lost in contact: force released, retracting to the entry pose";
            self.events.push_back(ControllerEvent::Fault {
                code: FaultCode::LinkLost,
                detail: detail.into(),
            });
            self.begin_retract(false);
        } else {
            detail = "control link lost in free motion: stopped, holding";
            self.events.push_back(ControllerEvent::Fault {
                code: FaultCode::LinkLost,
                detail: detail.into(),
            });
            self.stop_and_hold();
        }
    }

    /// Latches the emergency stop where the probe is.
    pub(super) fn estop(&mut self, reason: &str) {
        // Stop at once: the arm's rest pose becomes where the probe is, so it neither
        // continues nor presses; the force cap still backs off if it is ever breached.
        if let Some(reading) = &self.last_reading {
            let here = reading.arm.robot_base_from_probe_tip;
            if let Some(shaper) = self.shaper.as_mut() {
                shaper.jump_to(here);
            }
            self.hold = Some(here);
            // Regulation ends here: a later retraction lifts from where the probe is and
            // nothing presses back down to an old commanded depth.
            self.force_loop = None;
            self.depth_m = self.measured_depth(&here);
        }
        self.end_plan();
        self.events.push_back(ControllerEvent::Fault {
            code: FaultCode::EStop,
            detail: format!("emergency stop: {reason}"),
        });
        self.set_phase(Phase::EStop);
    }

    /// Brakes the command to a stop and holds there.
    pub(super) fn stop_and_hold(&mut self) {
        // Hold where the commanded pose can stop: braking at the mode's acceleration limit
        // from its current velocity, straight ahead on the path it was following (and
        // whose clearance was checked), without coming back.
        let accel = self.bounds().accel_m_per_s2.max(1e-6);
        self.hold = self.shaper.as_ref().map(|s| {
            let v = s.velocity_m_per_s();
            let mut stop = *s.pose();
            stop.translation.vector += v * (v.norm() / (2.0 * accel));
            stop
        });
        self.end_plan();
        self.set_phase(Phase::Holding);
    }

    /// Lifts along the probe axis back to the entry pose (or by `retract_distance_m` without
    /// one); then `Fault` if `then_fault`, else `Holding`.
    pub(super) fn begin_retract(&mut self, then_fault: bool) {
        self.force_loop = None;
        if self.entry.is_none() || self.running.is_none() && !self.in_contact {
            // No plan: lift along the current probe axis.
            if let Some(reading) = &self.last_reading {
                let here = reading.arm.robot_base_from_probe_tip;
                self.entry = Some(along_axis(&here, -self.config.retract_distance_m));
                self.depth_m = self.config.retract_distance_m;
            }
        }
        if matches!(self.phase, Phase::Retracting { .. }) {
            if then_fault {
                self.set_phase(Phase::Retracting { then_fault });
            }
            return;
        }
        self.set_phase(Phase::Retracting { then_fault });
    }

    /// Backs off for `breach` (a limit that stays broken tick after tick, like the force
    /// cap), at most once per 50 ms.
    pub(super) fn back_off(&mut self, now_s: f64, breach: Breach) {
        // Once per 50 ms at most: each back-off already lifts by `back_off_m`.
        if now_s - self.last_back_off_s < 0.05 {
            return;
        }
        self.last_back_off_s = now_s;
        self.breach(Breach {
            reaction: Reaction::BackOff,
            ..breach
        });
    }

    /// Applies a reaction within this tick and reports the fault.
    pub(super) fn breach(&mut self, breach: Breach) {
        let Breach {
            code,
            detail,
            reaction,
        } = breach;
        let already_faulted = matches!(
            self.phase,
            Phase::Fault | Phase::Retracting { then_fault: true }
        );
        if already_faulted && reaction != Reaction::BackOff {
            return;
        }
        let pressing = self.in_contact || matches!(self.phase, Phase::Approaching);
        let what = match reaction {
            Reaction::Hold => "holding",
            Reaction::Retract => "retracting",
            Reaction::BackOff if pressing => "backing off and retracting",
            Reaction::BackOff => "backing off and holding",
        };
        self.events.push_back(ControllerEvent::Fault {
            code,
            detail: format!("{detail}; {what}"),
        });
        match reaction {
            Reaction::Hold => {
                self.stop_and_hold();
                self.set_phase(Phase::Fault);
            }
            Reaction::Retract => self.begin_retract(true),
            Reaction::BackOff => {
                let pressing = self.in_contact || matches!(self.phase, Phase::Approaching);
                if let Some(reading) = &self.last_reading {
                    let here = reading.arm.robot_base_from_probe_tip;
                    // In contact, lift along the probe axis; in free motion, move away
                    // from whatever pushes on the probe (the force on it is minus the
                    // force it exerts).
                    let away = if pressing {
                        -probe_axis(&here)
                    } else {
                        (-self.force_in_base_n)
                            .try_normalize(1e-9)
                            .unwrap_or_else(|| -probe_axis(&here))
                    };
                    let lift = -probe_axis(&here);
                    let mut back = here;
                    back.translation.vector += away * self.config.back_off_m;
                    // Never back off towards the patient or out of the box.
                    let clearance = |pose: &Isometry3<f64>| {
                        self.surface.as_ref().map_or(f64::INFINITY, |s| {
                            s.clearance_m(&Point3::from(pose.translation.vector))
                        })
                    };
                    if !pressing && clearance(&back) < clearance(&here) {
                        back = here;
                        back.translation.vector += lift * self.config.back_off_m;
                    }
                    let back = guards::clamp_to_box(&back, &self.config.limits);
                    if let Some(shaper) = self.shaper.as_mut() {
                        shaper.jump_to(back);
                    }
                    self.hold = Some(back);
                    if self.entry.is_some() {
                        self.depth_m = self.measured_depth(&back);
                    }
                }
                if matches!(self.phase, Phase::EStop) {
                    return;
                }
                if pressing {
                    self.begin_retract(true);
                } else {
                    self.end_plan();
                    self.set_phase(Phase::Fault);
                }
            }
        }
    }

    /// Drops the running plan, if any, and reports its end.
    pub(super) fn end_plan(&mut self) {
        if let Some(running) = self.running.take() {
            self.events.push_back(ControllerEvent::PlanEnded {
                plan_id: running.checked.plan_id,
            });
        }
    }

    /// Enters `phase`, keeping a hold pose for the still phases, and reports a mode change.
    pub(super) fn set_phase(&mut self, phase: Phase) {
        let before = self.phase.mode();
        self.phase = phase;
        if matches!(
            phase,
            Phase::Holding | Phase::Fault | Phase::EStop | Phase::Idle
        ) && self.hold.is_none()
        {
            self.hold = self.shaper.as_ref().map(|s| *s.pose());
        }
        if phase.mode() != before {
            self.events.push_back(ControllerEvent::ModeChanged {
                mode: phase.mode(),
                requests_handled: self.requests_handled,
            });
        }
    }
}
