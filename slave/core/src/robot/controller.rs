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
//!
//! This file holds the controller's state and what the outside reads of it; its work is in
//! one module each (all `impl Controller`):
//!
//! - `requests`: what the supervisor's requests do, and starting a plan;
//! - `tick`: one tick, from the clock and the measurements through every limit check
//!   (the verdicts themselves are [`super::guards`]) to the command;
//! - `motion`: each phase's setpoint, the setpoint shaper and the command sent;
//! - `contact`: the tare, the force loop, the landing and the scan;
//! - `reactions`: what a breach, a lost link or an e-stop does (hold, retract, back off),
//!   and the phase changes they report.

mod config;
mod contact;
mod motion;
mod reactions;
mod requests;
mod tick;

use std::collections::VecDeque;
use std::sync::Arc;

use nalgebra::{Isometry3, Vector3};
use teleecho_protocol::{PlanId, RobotMode};

pub use config::ControllerConfig;

use super::driver::{RobotReading, WrenchReading};
use super::events::ControllerEvent;
use super::force::{FilteredForce, ForceLoop};
use super::plan_check::CheckedPlan;
use super::sensor::SensorCheck;
use super::shaper::Shaper;
use super::surface::SurfaceView;
use teleecho_robot_model::Arm;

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
}
