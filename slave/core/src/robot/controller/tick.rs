//! One control tick: the interval since the last one, the link watchdog, the F/T sample
//! and the arm state held against every limit (the verdicts are [`crate::robot::guards`];
//! this module says which apply in which phase and hands breaches to the reactions), then
//! the phase's motion and the command.

use teleecho_protocol::FaultCode;

use crate::robot::driver::{CartesianCommand, RobotReading, WrenchReading};
use crate::robot::guards::{self, Breach, Reaction};
use crate::robot::sensor::SampleVerdict;
use crate::robot::shaper::Shaper;

use super::{Controller, Phase};

impl Controller {
    /// One control tick at `now_s` (seconds on the loop's monotonic clock) with this tick's
    /// measurements. Returns the command for the arm.
    pub fn step(&mut self, now_s: f64, reading: &RobotReading) -> CartesianCommand {
        let (dt_s, dt_raw_s) = self.tick_interval(now_s);
        if !guards::arm_sample_finite(&reading.arm) {
            // Never copy a broken sample into a command: keep the last good one and stop.
            if !matches!(self.phase, Phase::Fault | Phase::EStop) {
                self.breach(Breach {
                    code: FaultCode::Sensor,
                    detail: "arm state is not finite".into(),
                    reaction: Reaction::Hold,
                });
            }
            return self.command();
        }
        let measured = reading.arm.robot_base_from_probe_tip;
        if self.shaper.is_none() {
            self.shaper = Some(Shaper::at(measured));
            self.hold = Some(measured);
        }
        self.last_reading = Some(reading.clone());
        self.watch_link(now_s);
        let force_n = self.sense_force(now_s, dt_raw_s, &reading.wrench);
        self.check_arm(reading);
        if let Some(force_n) = force_n {
            self.check_force(now_s, force_n, &reading.wrench);
        }
        self.advance(now_s, dt_s, &measured, force_n);
        self.command()
    }

    /// The interval since the last tick: capped for integrating setpoints, and as measured
    /// for filters (a capped interval would inflate the force rate after a gap).
    fn tick_interval(&mut self, now_s: f64) -> (f64, f64) {
        let period_s = self.config.period_s;
        let dt_s = match self.last_step_s {
            Some(last) if now_s > last => now_s - last,
            _ => period_s,
        };
        self.last_step_s = Some(now_s);
        if dt_s > self.config.limits.overrun_gap_s {
            self.late_in_row += 1;
            if self.phase.is_active()
                && let Some(breach) = guards::overrun(
                    dt_s,
                    period_s,
                    self.late_in_row,
                    &self.config.limits,
                    self.reaction_for_motion(),
                )
            {
                self.breach(breach);
            }
        } else {
            self.late_in_row = 0;
        }
        // Integrate at most a few periods at once so a long gap cannot fling the setpoint.
        (dt_s.min(4.0 * period_s), dt_s)
    }

    fn watch_link(&mut self, now_s: f64) {
        let silent = guards::link_silent(self.last_link_pulse_s, now_s, &self.config.limits);
        if silent && self.phase.is_active() && !self.link_lost {
            self.watchdog_tripped = true;
            self.on_link_lost();
        }
    }

    /// Checks the sample and returns the tared, filtered axial force, or `None` if the
    /// sensor cannot be used this tick (after reacting to it).
    fn sense_force(&mut self, now_s: f64, dt_s: f64, raw: &WrenchReading) -> Option<f64> {
        // The cap is checked on every finite raw sample, before any filtering: a force spike
        // above the cap backs off too. Better one needless lift than one late one.
        if raw.is_finite() {
            if let Some(reading) = &self.last_reading {
                self.force_in_base_n = reading.arm.robot_base_from_probe_tip.rotation
                    * (raw.force_n - self.bias.force_n);
            }
            if let Some(breach) = guards::force_cap(raw, &self.bias, &self.config.limits) {
                self.back_off(now_s, breach);
            }
        }
        // After a sensor fault only the cap above is still trusted, never the regulation.
        if !self.sensor_ok {
            return None;
        }
        let sample = match self.sensor.check(raw) {
            SampleVerdict::Good(sample) | SampleVerdict::Spike(sample) => sample,
            SampleVerdict::Faulty(fault) => {
                self.sensor_ok = false;
                let reaction = if self.in_contact || matches!(self.phase, Phase::Approaching) {
                    Reaction::Retract
                } else {
                    Reaction::Hold
                };
                self.breach(Breach {
                    code: FaultCode::Sensor,
                    detail: fault.to_string(),
                    reaction,
                });
                return None;
            }
        };
        if let Phase::Taring { .. } = self.phase {
            self.tare_sum += sample.force_n;
            self.tare_torque_sum += sample.torque_n_m;
            self.tare_samples += 1;
        }
        self.torque_y_n_m = sample.torque_n_m.y - self.bias.torque_n_m.y;
        let axial_n = sample.force_n.z - self.bias.force_n.z;
        self.filtered
            .update(axial_n, dt_s, self.config.gains.filter_hz);
        Some(self.filtered.value_n())
    }

    /// The measured arm, whenever it moves on its own (retracting included).
    fn check_arm(&mut self, reading: &RobotReading) {
        if !self.phase.is_active() && !matches!(self.phase, Phase::Retracting { .. }) {
            return;
        }
        let commanded = self.shaper.as_ref().map(|shaper| *shaper.pose());
        if let Some(breach) = guards::arm_state(
            &reading.arm,
            &self.arm,
            &self.config.limits,
            self.bounds().speed_m_per_s,
            commanded.as_ref(),
            self.reaction_for_motion(),
        ) {
            self.breach(breach);
        }
    }

    /// The force's rate in contact, and contact where none is expected (free motion).
    fn check_force(&mut self, now_s: f64, axial_n: f64, raw: &WrenchReading) {
        let rate = self.filtered.rate_n_per_s();
        if self.in_contact
            && let Some(breach) = guards::force_rate(rate, &self.config.limits)
        {
            self.back_off(now_s, breach);
            return;
        }
        let free_motion =
            matches!(self.phase, Phase::Moving { .. } | Phase::Holding) && !self.in_contact;
        if free_motion
            && let Some(breach) =
                guards::unexpected_contact(raw, &self.bias, axial_n, &self.config.limits)
        {
            self.breach(breach);
        }
    }
}
