//! The seam between the robot loop and an arm: what a real driver (Franka through
//! libfranka-rs, KUKA through FRI) and the simulator both implement.
//!
//! The loop reads one [`RobotReading`] at the start of every tick and sends one
//! [`CartesianCommand`] at its end. The arm is expected to run Cartesian impedance control
//! on its own side (as the KUKA LWR of Zhang et al. does): the command is the rest pose of
//! a spring with the given stiffness, so a probe pressed into tissue meets a compliant arm.

use nalgebra::{Isometry3, Vector3};

pub use teleecho_robot_model::JOINTS;

/// What the arm measured at the start of a tick.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmSample {
    /// Probe tip pose from forward kinematics of the measured joints and the tool transform.
    pub robot_base_from_probe_tip: Isometry3<f64>,
    /// Probe tip linear velocity in the robot base frame, m/s.
    pub tip_velocity_m_per_s: Vector3<f64>,
    /// Joint angles, radians, base to flange.
    pub joint_positions_rad: [f64; JOINTS],
    /// Joint velocities, rad/s.
    pub joint_velocities_rad_per_s: [f64; JOINTS],
}

/// A force/torque sample at the probe tip, in the `probe_tip` frame: `force_n.z` is the
/// force along the probe axis, positive when the probe presses into the patient.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WrenchReading {
    /// Force the probe exerts, newtons.
    pub force_n: Vector3<f64>,
    /// Torque about the probe tip, newton metres.
    pub torque_n_m: Vector3<f64>,
}

impl WrenchReading {
    /// No load.
    pub const ZERO: WrenchReading = WrenchReading {
        force_n: Vector3::new(0.0, 0.0, 0.0),
        torque_n_m: Vector3::new(0.0, 0.0, 0.0),
    };

    /// Whether every component is a finite number.
    pub fn is_finite(&self) -> bool {
        self.force_n
            .iter()
            .chain(self.torque_n_m.iter())
            .all(|v| v.is_finite())
    }
}

/// One tick's measurements.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotReading {
    /// The arm's state.
    pub arm: ArmSample,
    /// The F/T sensor's sample, as read (it may be invalid: the controller checks it).
    pub wrench: WrenchReading,
}

/// Cartesian impedance gains the arm should apply about the commanded pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stiffness {
    /// Translational stiffness, N/m.
    pub translational_n_per_m: f64,
    /// Rotational stiffness, N m/rad.
    pub rotational_n_m_per_rad: f64,
}

/// What the loop asks of the arm for the next tick.
#[derive(Debug, Clone, PartialEq)]
pub struct CartesianCommand {
    /// The rest pose of the impedance spring, probe tip in the robot base frame.
    pub robot_base_from_probe_tip: Isometry3<f64>,
    /// Spring gains about that pose.
    pub stiffness: Stiffness,
}

/// Why a driver could not read or command the arm.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DriverError {
    /// The arm did not answer within its cycle.
    #[error("the arm missed its cycle: {0}")]
    Timeout(String),
    /// The arm refused the command (its own protective stop, a reflex, a limit).
    #[error("the arm refused the command: {0}")]
    Refused(String),
    /// The connection to the arm is gone.
    #[error("the arm is disconnected: {0}")]
    Disconnected(String),
}

/// A robot arm with a probe on a 6-axis F/T sensor, driven at the loop's rate.
pub trait RobotDriver {
    /// Reads the arm and the F/T sensor at the start of a tick.
    fn read(&mut self) -> Result<RobotReading, DriverError>;
    /// Sends the tick's command. The simulator integrates one control period here.
    fn command(&mut self, command: &CartesianCommand) -> Result<(), DriverError>;
}
