//! The phases' motion: where each phase wants the probe this tick (the plan's free path,
//! the tare at the entry pose, the approach, contact and scan depths, the retraction) and
//! the setpoint shaper that moves the command there within the mode's bounds, the
//! workspace box and the clearance above the patient.

use nalgebra::{Isometry3, Point3, Vector3};

use crate::robot::driver::CartesianCommand;
use crate::robot::force::ForceLoop;
use crate::robot::guards;
use crate::robot::pose::{along_axis, pose_error, probe_axis};
use crate::robot::shaper::MotionBounds;

use super::{Controller, Phase};

impl Controller {
    /// Each phase's desired pose and velocity this tick, and the phase changes its
    /// progress makes (the entry pose reached, the tare done, the first touch, the
    /// retraction's end); then the shaper moves the command towards them.
    pub(super) fn advance(
        &mut self,
        now_s: f64,
        dt_s: f64,
        measured: &Isometry3<f64>,
        force_n: Option<f64>,
    ) {
        let mut desired = self.hold.unwrap_or(*measured);
        let mut velocity = Vector3::zeros();
        // The force loop's depth rate this tick, in contact.
        let mut axial_rate = None;
        match self.phase {
            Phase::Idle | Phase::Holding | Phase::Fault | Phase::EStop => {}
            Phase::Moving { started_s } => {
                if let Some(running) = &self.running {
                    let t_s = now_s - started_s;
                    let (pose, v) = running.checked.sample(t_s);
                    desired = pose;
                    velocity = v;
                    let entry = running.checked.entry;
                    let (dp, dr) = pose_error(measured, &entry);
                    let limits = &self.config.limits;
                    if t_s >= running.checked.duration_s
                        && dp <= limits.reach_tolerance_m
                        && dr <= limits.reach_tolerance_rad
                    {
                        self.begin_tare(now_s);
                    } else if let Some(breach) = guards::entry_overdue(
                        t_s,
                        running.checked.duration_s,
                        self.config.reach_timeout_s,
                        dp,
                        dr,
                    ) {
                        self.breach(breach);
                    }
                }
            }
            Phase::Taring { started_s } => {
                if let Some(entry) = self.entry {
                    desired = entry;
                }
                if now_s - started_s >= self.config.tare_s {
                    self.finish_tare();
                }
            }
            Phase::Approaching => {
                let speed = self.config.limits.approach_speed_m_per_s;
                self.depth_m += speed * dt_s;
                if let Some(entry) = self.entry {
                    desired = along_axis(&entry, self.depth_m);
                    velocity = probe_axis(&entry) * speed;
                }
                if force_n.is_some_and(|f| f >= self.config.touch_n) {
                    self.in_contact = true;
                    self.depth_m = self.measured_depth(measured);
                    // The commanded pose leads the compliant arm by its lag; carrying that
                    // lead and the approach speed into contact would overshoot. Restart the
                    // command at the touching pose, at rest.
                    if let (Some(entry), Some(shaper)) = (self.entry, self.shaper.as_mut()) {
                        shaper.jump_to(along_axis(&entry, self.depth_m));
                    }
                    let start_n = force_n.unwrap_or(0.0);
                    let target_n = self.running.as_ref().map_or(0.0, |r| r.checked.force_n);
                    self.force_loop = Some(ForceLoop::new(self.config.gains, start_n, target_n));
                    self.set_phase(Phase::Contact);
                }
                self.check_depth();
            }
            Phase::Contact => {
                let rate = self.regulate(force_n, dt_s);
                axial_rate = Some(rate);
                self.depth_m += rate * dt_s;
                if let Some(entry) = self.entry {
                    desired = along_axis(&entry, self.depth_m);
                    velocity = probe_axis(&entry) * rate;
                }
                self.watch_landing(now_s, force_n);
                self.check_depth();
            }
            Phase::Scanning => {
                let rate = self.regulate(force_n, dt_s);
                axial_rate = Some(rate);
                self.depth_m += rate * dt_s;
                if let Some((pose, lateral)) = self.scan_step(force_n, dt_s) {
                    desired = along_axis(&pose, self.depth_m);
                    velocity = lateral + probe_axis(&pose) * rate;
                    self.entry = Some(pose);
                }
                self.check_depth();
            }
            Phase::Retracting { then_fault } => {
                let speed = self.config.limits.retract_speed_m_per_s;
                self.depth_m = (self.depth_m - speed * dt_s).max(0.0);
                if let Some(entry) = self.entry {
                    desired = along_axis(&entry, self.depth_m);
                    if self.depth_m > 0.0 {
                        velocity = -probe_axis(&entry) * speed;
                    }
                    // Contact stiffness stays until the probe is back at the entry pose: the
                    // rest pose leads a pressed arm, and a stiffer spring would press harder.
                    let (dp, _) = pose_error(measured, &entry);
                    if self.depth_m <= 0.0 && dp <= self.config.limits.reach_tolerance_m {
                        self.in_contact = false;
                        self.hold = Some(entry);
                        self.end_plan();
                        self.set_phase(if then_fault {
                            Phase::Fault
                        } else {
                            Phase::Holding
                        });
                    }
                }
            }
        }
        self.shape(&desired, &velocity, dt_s);
        if let Some(rate) = axial_rate {
            self.follow_shaper(rate);
        }
    }

    /// Moves the commanded pose towards `desired` within the mode's bounds, the box and,
    /// in free motion, the clearance above the patient.
    fn shape(&mut self, desired: &Isometry3<f64>, velocity: &Vector3<f64>, dt_s: f64) {
        let bounds = self.bounds();
        let limits = self.config.limits.clone();
        let free = matches!(
            self.phase,
            Phase::Moving { .. } | Phase::Holding | Phase::Idle
        ) && !self.in_contact;
        // Targets of moves are clamped to the box; a hold stays where it is (clamping it
        // would move an arm parked outside the box without any approval).
        let moving = self.phase.is_active() || matches!(self.phase, Phase::Retracting { .. });
        let clamped = if moving {
            guards::clamp_to_box(desired, &limits)
        } else {
            *desired
        };
        let Some(shaper) = self.shaper.as_mut() else {
            return;
        };
        let before = *shaper.pose();
        shaper.step(&clamped, velocity, bounds, dt_s);
        if !free {
            return;
        }
        // Clearance above the slave's own view of the patient, except inside the approach
        // corridor of the running plan.
        let point = Point3::from(shaper.pose().translation.vector);
        let Some(surface) = &self.surface else {
            return;
        };
        if let Some(breach) = guards::clearance(surface, &point, self.entry.as_ref(), &limits) {
            shaper.jump_to(before);
            if matches!(self.phase, Phase::Moving { .. }) {
                self.breach(breach);
            }
        }
    }

    /// The command for the arm: the shaped pose, with the impedance of the phase.
    pub(super) fn command(&self) -> CartesianCommand {
        let stiffness =
            if self.in_contact || matches!(self.phase, Phase::Approaching | Phase::Contact) {
                self.config.contact_stiffness
            } else {
                self.config.free_stiffness
            };
        let pose = self
            .shaper
            .as_ref()
            .map(|s| *s.pose())
            .or(self.hold)
            .unwrap_or_else(Isometry3::identity);
        CartesianCommand {
            robot_base_from_probe_tip: pose,
            stiffness,
        }
    }

    /// The speed, acceleration and angular speed bounds of the current mode.
    pub(super) fn bounds(&self) -> MotionBounds {
        let l = &self.config.limits;
        if self.in_contact
            || matches!(
                self.phase,
                Phase::Approaching | Phase::Contact | Phase::Scanning
            )
        {
            MotionBounds {
                speed_m_per_s: l.contact_axial_speed_m_per_s,
                accel_m_per_s2: l.contact_accel_m_per_s2,
                angular_speed_rad_per_s: l.contact_angular_speed_rad_per_s,
            }
        } else if matches!(self.phase, Phase::Retracting { .. }) {
            MotionBounds {
                speed_m_per_s: l.retract_speed_m_per_s,
                accel_m_per_s2: l.contact_accel_m_per_s2,
                angular_speed_rad_per_s: l.contact_angular_speed_rad_per_s,
            }
        } else {
            MotionBounds {
                speed_m_per_s: l.free_speed_m_per_s,
                accel_m_per_s2: l.free_accel_m_per_s2,
                angular_speed_rad_per_s: l.free_angular_speed_rad_per_s,
            }
        }
    }
}
