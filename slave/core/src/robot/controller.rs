//! The 1 kHz robot controller (sans-IO): `step(now, reading) -> command` over the modes of
//! docs/safety.md, with every limit enforced at every tick whatever the plan says.
//!
//! Flow of one approved plan (Ma et al. and Zhang et al.): **Moving** along the plan's free
//! path to the entry pose above the goal; the entry pose counts as reached within 2 mm and
//! 0.03 rad (Ma et al.'s isContact); a short tare of the F/T sensor; **Approaching**
//! straight along the goal's probe axis; on first touch **Contact**, where a PI force loop
//! on the probe axis regulates the force to the plan's setpoint; then the probe stays in
//! contact until the operator aborts or retracts. **Retracting** lifts back to the entry
//! pose and **Holding** keeps still.

use std::collections::VecDeque;
use std::sync::Arc;

use nalgebra::{Isometry3, Point3, Vector3};
use teleecho_protocol::{FaultCode, PlanId, RobotMode};

use super::driver::{CartesianCommand, RobotReading, Stiffness, WrenchReading};
use super::events::ControllerEvent;
use super::force::{FilteredForce, ForceGains, ForceLoop};
use super::guards::{self, Breach, Reaction};
use super::kinematics::Arm;
use super::limits::RobotLimits;
use super::plan_check::{CheckedPlan, check_plan};
use super::pose::{along_axis, pose_error, probe_axis};
use super::sensor::{SampleVerdict, SensorCheck, SensorLimits};
use super::shaper::{MotionBounds, Shaper};
use super::surface::SurfaceView;
use crate::exec::{ApprovedPlan, ExecRequest};

/// Everything the controller is tuned with.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerConfig {
    /// The limits held at every tick.
    pub limits: RobotLimits,
    /// F/T plausibility thresholds.
    pub sensor: SensorLimits,
    /// Force loop gains.
    pub gains: ForceGains,
    /// Nominal tick period, seconds (1 kHz).
    pub period_s: f64,
    /// Impedance in free motion: stiff, for accurate paths.
    pub free_stiffness: Stiffness,
    /// Impedance in contact: compliant, so the tissue meets a soft arm.
    pub contact_stiffness: Stiffness,
    /// Filtered axial force that counts as touching the skin, newtons.
    pub touch_n: f64,
    /// How long the sensor is averaged at the entry pose to remove its bias, seconds.
    pub tare_s: f64,
    /// Force within this of the setpoint for `settle_s` counts as landed, newtons.
    pub settle_band_n: f64,
    /// See `settle_band_n`, seconds.
    pub settle_s: f64,
    /// How long past the plan's end the entry pose may take to reach, seconds.
    pub reach_timeout_s: f64,
    /// Distance lifted along the probe axis by a retraction that has no entry pose (after
    /// a restart), metres.
    pub retract_distance_m: f64,
    /// Distance jumped back along the probe axis when the force cap is breached, metres.
    pub back_off_m: f64,
    /// While scanning, the probe tilts about its y axis towards the end of the face that
    /// presses harder (Yang et al.'s fine adjustment) at this rate per N m of torque, rad/s.
    pub scan_tilt_gain_rad_per_s_per_n_m: f64,
    /// Fastest tilt while scanning, rad/s (Yang et al. adjust by at most 0.2 degrees a step).
    pub scan_tilt_rate_rad_per_s: f64,
    /// Largest total tilt a scan may add, radians.
    pub scan_max_tilt_rad: f64,
    /// Torque below which the face counts as evenly pressed, N m (above the sensor noise).
    pub scan_tilt_deadband_n_m: f64,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        ControllerConfig {
            limits: RobotLimits::default(),
            sensor: SensorLimits::default(),
            gains: ForceGains::default(),
            period_s: 0.001,
            free_stiffness: Stiffness {
                translational_n_per_m: 3000.0,
                rotational_n_m_per_rad: 200.0,
            },
            contact_stiffness: Stiffness {
                translational_n_per_m: 1000.0,
                rotational_n_m_per_rad: 100.0,
            },
            touch_n: 0.5,
            tare_s: 0.1,
            settle_band_n: 0.5,
            settle_s: 0.2,
            reach_timeout_s: 5.0,
            retract_distance_m: 0.03,
            back_off_m: 0.005,
            scan_tilt_gain_rad_per_s_per_n_m: 1.0,
            scan_tilt_rate_rad_per_s: 2f64.to_radians(),
            scan_max_tilt_rad: 10f64.to_radians(),
            scan_tilt_deadband_n_m: 0.004,
        }
    }
}

/// The phase inside a mode; `RobotMode` is what the outside sees.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    Idle,
    Holding,
    Moving { started_s: f64 },
    Taring { started_s: f64 },
    Approaching,
    Contact,
    Scanning,
    Retracting { then_fault: bool },
    Fault,
    EStop,
}

impl Phase {
    fn mode(self) -> RobotMode {
        match self {
            Phase::Idle => RobotMode::Idle,
            Phase::Holding => RobotMode::Holding,
            Phase::Moving { .. } | Phase::Taring { .. } => RobotMode::Moving,
            Phase::Approaching => RobotMode::Approaching,
            Phase::Contact => RobotMode::Contact,
            Phase::Scanning => RobotMode::Scanning,
            Phase::Retracting { .. } => RobotMode::Retracting,
            Phase::Fault => RobotMode::Fault,
            Phase::EStop => RobotMode::EStop,
        }
    }

    /// Phases in which the arm moves on its own towards or on the patient.
    fn is_active(self) -> bool {
        matches!(
            self,
            Phase::Moving { .. }
                | Phase::Taring { .. }
                | Phase::Approaching
                | Phase::Contact
                | Phase::Scanning
        )
    }
}

/// A snapshot for telemetry and tests.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerStatus {
    /// The mode.
    pub mode: RobotMode,
    /// The plan running, if any.
    pub active_plan: Option<PlanId>,
    /// Filtered axial force after tare, newtons.
    pub axial_force_n: f64,
    /// The force setpoint in contact, newtons (0 elsewhere).
    pub setpoint_n: f64,
    /// Whether the controller believes the probe touches the patient.
    pub in_contact: bool,
    /// Whether the link to the commanding console is considered lost.
    pub link_lost: bool,
    /// Torque about the probe's y axis: how unevenly the face presses, N m.
    pub torque_y_n_m: f64,
}

#[derive(Debug, Clone)]
struct Running {
    checked: CheckedPlan,
    landed: bool,
}

/// The robot loop's controller. See the module docs.
#[derive(Debug, Clone)]
pub struct Controller {
    config: ControllerConfig,
    arm: Arm,
    surface: Option<Arc<SurfaceView>>,
    phase: Phase,
    shaper: Option<Shaper>,
    /// The desired pose in hold-like phases.
    hold: Option<Isometry3<f64>>,
    /// Pose the probe retracts to and the axis it moves along in approach and contact.
    entry: Option<Isometry3<f64>>,
    /// Commanded depth along the entry pose's axis, metres.
    depth_m: f64,
    running: Option<Running>,
    force_loop: Option<ForceLoop>,
    filtered: FilteredForce,
    sensor: SensorCheck,
    sensor_ok: bool,
    bias: WrenchReading,
    tare_sum: Vector3<f64>,
    tare_torque_sum: Vector3<f64>,
    tare_samples: u32,
    in_contact: bool,
    settled_since_s: Option<f64>,
    link_lost: bool,
    last_link_pulse_s: Option<f64>,
    last_step_s: Option<f64>,
    late_in_row: u32,
    last_reading: Option<RobotReading>,
    last_back_off_s: f64,
    /// The latest finite force the probe exerts, tared, robot base frame, newtons.
    force_in_base_n: Vector3<f64>,
    /// Torque about the probe's y axis from the latest good sample, N m.
    torque_y_n_m: f64,
    /// How far along its timeline the scan is, seconds (it pauses out of the force band).
    scan_time_s: f64,
    /// Tilt the scan added about the probe's y axis, radians.
    scan_tilt_rad: f64,
    /// Where the scan started: the entry pose above the landing point.
    scan_origin: Option<Isometry3<f64>>,
    /// Deepest commanded depth below the entry pose allowed in approach and contact,
    /// metres; kept after the plan ends (a hold in contact).
    max_depth_m: Option<f64>,
    /// The loop's own watchdog tripped (the core task's pulses stopped); fresh pulses
    /// clear it.
    watchdog_tripped: bool,
    /// Requests handled since the controller was made (see
    /// [`ControllerEvent::ModeChanged::requests_handled`]).
    requests_handled: u64,
    events: VecDeque<ControllerEvent>,
}

impl Controller {
    /// A controller in Idle. It commands nothing until its first step, which holds the arm
    /// where it is: after a restart nothing moves until a new approval.
    pub fn new(config: ControllerConfig, arm: Arm) -> Controller {
        let sensor = SensorCheck::new(config.sensor);
        Controller {
            config,
            arm,
            surface: None,
            phase: Phase::Idle,
            shaper: None,
            hold: None,
            entry: None,
            depth_m: 0.0,
            running: None,
            force_loop: None,
            filtered: FilteredForce::new(),
            sensor,
            sensor_ok: true,
            bias: WrenchReading::ZERO,
            tare_sum: Vector3::zeros(),
            tare_torque_sum: Vector3::zeros(),
            tare_samples: 0,
            in_contact: false,
            settled_since_s: None,
            link_lost: false,
            last_link_pulse_s: None,
            last_step_s: None,
            late_in_row: 0,
            last_reading: None,
            last_back_off_s: f64::NEG_INFINITY,
            force_in_base_n: Vector3::zeros(),
            torque_y_n_m: 0.0,
            scan_time_s: 0.0,
            scan_tilt_rad: 0.0,
            scan_origin: None,
            max_depth_m: None,
            watchdog_tripped: false,
            requests_handled: 0,
            events: VecDeque::new(),
        }
    }

    /// The configuration in use.
    pub fn config(&self) -> &ControllerConfig {
        &self.config
    }

    /// Replaces the slave's own view of the patient surface (from its cameras; in
    /// simulation from the simulated patient). Clearance limits use the newest view.
    pub fn set_surface(&mut self, surface: Arc<SurfaceView>) {
        self.surface = Some(surface);
    }

    /// The current mode.
    pub fn mode(&self) -> RobotMode {
        self.phase.mode()
    }

    /// A snapshot of the controller's state.
    pub fn status(&self) -> ControllerStatus {
        ControllerStatus {
            mode: self.mode(),
            active_plan: self.active_plan(),
            axial_force_n: self.filtered.value_n(),
            setpoint_n: self.force_loop.as_ref().map_or(0.0, ForceLoop::setpoint_n),
            in_contact: self.in_contact,
            link_lost: self.link_lost,
            torque_y_n_m: self.torque_y_n_m,
        }
    }

    /// The plan running, if any.
    pub fn active_plan(&self) -> Option<PlanId> {
        self.running.as_ref().map(|r| r.checked.plan_id)
    }

    /// The next event, oldest first.
    pub fn poll_event(&mut self) -> Option<ControllerEvent> {
        self.events.pop_front()
    }

    /// The network side reports the commanding console alive at `now_s`. Without such
    /// pulses for `watchdog_timeout_s` the loop reacts as to a lost link.
    pub fn link_alive(&mut self, now_s: f64) {
        self.last_link_pulse_s = Some(now_s);
        if self.watchdog_tripped {
            // Only the loop's own watchdog saw the silence; the supervisor never lost the
            // console, so it will send no LinkRestored. Nothing resumes by itself.
            self.watchdog_tripped = false;
            self.link_lost = false;
        }
    }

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
        // The cap is checked on every finite raw sample, before any filtering: a spike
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

    /// Each phase's desired pose and velocity this tick, and the phase changes its
    /// progress makes (the entry pose reached, the tare done, the first touch, the
    /// retraction's end); then the shaper moves the command towards them.
    fn advance(&mut self, now_s: f64, dt_s: f64, measured: &Isometry3<f64>, force_n: Option<f64>) {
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

    /// In contact, the commanded depth is where the shaper put the command, not where the
    /// force loop asked it to be: when the contact speed or acceleration limit holds the
    /// command back, a depth integrated on regardless runs ahead of it, the shaper then
    /// chases it and overshoots, and the force loop rings (see `force`'s module docs).
    fn follow_shaper(&mut self, requested_m_per_s: f64) {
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
    fn regulate(&mut self, force_n: Option<f64>, dt_s: f64) -> f64 {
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
    fn scan_step(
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
    fn command(&self) -> CartesianCommand {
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
    fn bounds(&self) -> MotionBounds {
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

    /// At the entry pose: starts averaging the F/T sensor to remove its bias.
    fn begin_tare(&mut self, now_s: f64) {
        self.tare_sum = Vector3::zeros();
        self.tare_torque_sum = Vector3::zeros();
        self.tare_samples = 0;
        self.set_phase(Phase::Taring { started_s: now_s });
    }

    /// Ends the tare: approaches with the bias removed, or holds if the bias is implausible.
    fn finish_tare(&mut self) {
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
    fn watch_landing(&mut self, now_s: f64, force_n: Option<f64>) {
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

    /// In approach or contact, the probe may not press past the goal by more than the
    /// limit: no tissue there means the view of the patient was wrong.
    fn check_depth(&mut self) {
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
    fn measured_depth(&self, measured: &Isometry3<f64>) -> f64 {
        match self.entry {
            Some(entry) => {
                probe_axis(&entry).dot(&(measured.translation.vector - entry.translation.vector))
            }
            None => 0.0,
        }
    }

    /// What a breach of a motion limit calls for in this phase: retract while pressing
    /// (approaching or in contact), hold in free motion.
    fn reaction_for_motion(&self) -> Reaction {
        if self.in_contact || matches!(self.phase, Phase::Approaching) {
            Reaction::Retract
        } else {
            Reaction::Hold
        }
    }

    /// The link to the commanding console is lost: retract while pressing, hold in free
    /// motion.
    fn on_link_lost(&mut self) {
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
    fn estop(&mut self, reason: &str) {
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
    fn stop_and_hold(&mut self) {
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
    fn begin_retract(&mut self, then_fault: bool) {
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
    fn back_off(&mut self, now_s: f64, breach: Breach) {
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
    fn breach(&mut self, breach: Breach) {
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
    fn end_plan(&mut self) {
        if let Some(running) = self.running.take() {
            self.events.push_back(ControllerEvent::PlanEnded {
                plan_id: running.checked.plan_id,
            });
        }
    }

    /// Enters `phase`, keeping a hold pose for the still phases, and reports a mode change.
    fn set_phase(&mut self, phase: Phase) {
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
