//! Contact and force: the tare at the entry pose, the force loop along the probe axis
//! (depth following what the shaper let through), the landing, the scan across the skin
//! with its face levelling, and the depth limit past the planned landing point.

use nalgebra::{Isometry3, Vector3};
use teleecho_protocol::FaultCode;

use crate::robot::driver::WrenchReading;
use crate::robot::events::ControllerEvent;
use crate::robot::force::FilteredForce;
use crate::robot::guards::{self, Breach, Reaction};
use crate::robot::pose::{along_axis, probe_axis};

use super::{Controller, Phase};

impl Controller {
    /// At the entry pose: starts averaging the F/T sensor to remove its bias.
    pub(super) fn begin_tare(&mut self, now_s: f64) {
        self.tare_sum = Vector3::zeros();
        self.tare_torque_sum = Vector3::zeros();
        self.tare_samples = 0;
        self.set_phase(Phase::Taring { started_s: now_s });
    }

    /// Ends the tare: approaches with the bias removed, or holds if the bias is implausible.
    pub(super) fn finish_tare(&mut self) {
        let n = f64::from(self.tare_samples.max(1));
        let bias = WrenchReading {
            force_n: self.tare_sum / n,
            torque_n_m: self.tare_torque_sum / n,
        };
        match self.sensor.check_bias(&bias) {
            Ok(()) => {
                self.bias = bias;
                self.filtered = FilteredForce::new();
                self.depth_m = 0.0;
                self.set_phase(Phase::Approaching);
            }
            Err(fault) => {
                self.sensor_ok = false;
                self.breach(Breach {
                    code: FaultCode::Sensor,
                    detail: fault.to_string(),
                    reaction: Reaction::Hold,
                });
            }
        }
    }

    /// Reports the landing once the force has stayed at the setpoint for `settle_s`, and
    /// starts the plan's scan if it has one.
    pub(super) fn watch_landing(&mut self, now_s: f64, force_n: Option<f64>) {
        let (Some(force_n), Some(force_loop)) = (force_n, &self.force_loop) else {
            return;
        };
        let settled = (force_n - force_loop.target_n()).abs() <= self.config.settle_band_n
            && (force_loop.setpoint_n() - force_loop.target_n()).abs() < 1e-9;
        if !settled {
            self.settled_since_s = None;
            return;
        }
        let since = *self.settled_since_s.get_or_insert(now_s);
        if now_s - since >= self.config.settle_s
            && let Some(running) = self.running.as_mut()
            && !running.landed
        {
            running.landed = true;
            let scan = !running.checked.scan.is_empty();
            self.events.push_back(ControllerEvent::Landed {
                plan_id: running.checked.plan_id,
                force_n,
            });
            if scan {
                self.scan_time_s = 0.0;
                self.scan_tilt_rad = 0.0;
                self.scan_origin = self.entry;
                self.set_phase(Phase::Scanning);
            }
        }
    }

    /// In contact, the commanded depth is where the shaper put the command, not where the
    /// force loop asked it to be: when the contact speed or acceleration limit holds the
    /// command back, a depth integrated on regardless runs ahead of it, the shaper then
    /// chases it and overshoots, and the force loop rings (see `force`'s module docs).
    pub(super) fn follow_shaper(&mut self, requested_m_per_s: f64) {
        if !matches!(self.phase, Phase::Contact | Phase::Scanning) {
            return;
        }
        let (Some(entry), Some(shaper), Some(force_loop)) =
            (self.entry, self.shaper.as_ref(), self.force_loop.as_mut())
        else {
            return;
        };
        let axis = probe_axis(&entry);
        let achieved_m_per_s = axis.dot(&shaper.velocity_m_per_s());
        force_loop.carried_out(requested_m_per_s, achieved_m_per_s);
        self.depth_m = axis.dot(&(shaper.pose().translation.vector - entry.translation.vector));
    }

    /// The force loop's depth rate this tick (0 without a usable force).
    pub(super) fn regulate(&mut self, force_n: Option<f64>, dt_s: f64) -> f64 {
        let cap = self.config.limits.force_cap_n * self.config.limits.force_soft_share;
        let may_press = force_n.is_some_and(|f| f < cap);
        let max_speed = self.config.limits.contact_axial_speed_m_per_s;
        match (&mut self.force_loop, force_n) {
            (Some(force_loop), Some(_)) => {
                force_loop.update(&self.filtered, dt_s, max_speed, may_press)
            }
            _ => 0.0,
        }
    }

    /// Advances the scan (Yang et al.): along its timeline only while the force is inside the
    /// band, tilting towards the end of the face that presses harder. Returns the entry
    /// pose moved across the skin and the lateral velocity; ends the scan (back to Contact,
    /// holding the force at the last point) when the timeline is done.
    pub(super) fn scan_step(
        &mut self,
        force_n: Option<f64>,
        dt_s: f64,
    ) -> Option<(Isometry3<f64>, Vector3<f64>)> {
        let running = self.running.as_ref()?;
        let origin = self.scan_origin?;
        let checked = &running.checked;
        let in_band = force_n.is_some_and(|f| (f - checked.force_n).abs() <= checked.force_band_n);
        if in_band {
            self.scan_time_s += dt_s;
        }
        let (offset, rate) = checked.scan_sample(self.scan_time_s);
        let goal_rotation = checked.goal.rotation;
        let torque = self.torque_y_n_m;
        let cfg = &self.config;
        if torque.abs() > cfg.scan_tilt_deadband_n_m {
            let rate_rad = (-cfg.scan_tilt_gain_rad_per_s_per_n_m * torque)
                .clamp(-cfg.scan_tilt_rate_rad_per_s, cfg.scan_tilt_rate_rad_per_s);
            self.scan_tilt_rad = (self.scan_tilt_rad + rate_rad * dt_s)
                .clamp(-cfg.scan_max_tilt_rad, cfg.scan_max_tilt_rad);
        }
        let mut moved = origin;
        moved.translation.vector += goal_rotation * Vector3::new(offset[0], offset[1], 0.0);
        // Tilt about the probe tip (at the current depth), not about the entry pose above
        // it, so levelling the face does not slide the tip across the skin.
        let mut tip = along_axis(&moved, self.depth_m);
        tip.rotation = origin.rotation
            * nalgebra::UnitQuaternion::from_axis_angle(&Vector3::y_axis(), self.scan_tilt_rad);
        let pose = along_axis(&tip, -self.depth_m);
        let lateral = if in_band {
            goal_rotation * Vector3::new(rate[0], rate[1], 0.0)
        } else {
            Vector3::zeros()
        };
        if self.scan_time_s >= checked.scan_duration_s() {
            self.entry = Some(pose);
            self.set_phase(Phase::Contact);
        }
        Some((pose, lateral))
    }

    /// In approach or contact, the probe may not press past the goal by more than the
    /// limit: no tissue there means the view of the patient was wrong.
    pub(super) fn check_depth(&mut self) {
        let Some(max_depth_m) = self.max_depth_m else {
            return;
        };
        if let Some(breach) = guards::past_goal(self.depth_m, max_depth_m, &self.config.limits) {
            self.depth_m = max_depth_m;
            self.breach(breach);
        }
    }

    /// How deep below the entry pose, along its probe axis, `measured` is (0 without an
    /// entry pose), metres.
    pub(super) fn measured_depth(&self, measured: &Isometry3<f64>) -> f64 {
        match self.entry {
            Some(entry) => {
                probe_axis(&entry).dot(&(measured.translation.vector - entry.translation.vector))
            }
            None => 0.0,
        }
    }
}
