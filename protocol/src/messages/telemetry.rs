//! What the ambulance reports on the control link: robot state, wrench, status and faults.
//! The high-rate streams (wrench >= 100 Hz, probe pose >= 50 Hz) also go out over zenoh in
//! ROS 2 message types; these copies keep the console informed over the one secured link.

use serde::{Deserialize, Serialize};

use crate::types::{PlanId, Pose};
use crate::validate::{self, Validate, ValidationError};

/// The robot's operating mode (the controller's state machine, docs/safety.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "arbitrary", derive(arbitrary::Arbitrary))]
pub enum RobotMode {
    /// Tag 0: no plan, brakes or compliant hold at rest.
    Idle,
    /// Tag 1: free motion along an approved plan towards the entry pose.
    Moving,
    /// Tag 2: straight approach along the surface normal towards contact.
    Approaching,
    /// Tag 3: in contact, regulating force along the probe axis.
    Contact,
    /// Tag 4: in contact, following a scan path inside a force band.
    Scanning,
    /// Tag 5: holding position (after an abort or link loss in free motion, or on request).
    Holding,
    /// Tag 6: lifting off back to the entry pose.
    Retracting,
    /// Tag 7: a limit was breached; waiting for the operator.
    Fault,
    /// Tag 8: emergency stop latched.
    EStop,
}

/// The arm's measured state.
///
/// Layout: `measured_at_us` varint u64, `mode` tag, `robot_base_from_probe_tip` [`Pose`],
/// `joint_positions_rad` 7 f64, `joint_velocities_rad_per_s` 7 f64, `active_plan` option +
/// varint u64.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "arbitrary", derive(arbitrary::Arbitrary))]
pub struct RobotState {
    /// When measured, on the ambulance's link clock (microseconds since its epoch).
    pub measured_at_us: u64,
    /// Current mode.
    pub mode: RobotMode,
    /// Probe tip pose in the robot base frame.
    pub robot_base_from_probe_tip: Pose,
    /// Joint angles, radians, base to flange.
    pub joint_positions_rad: [f64; 7],
    /// Joint velocities, rad/s.
    pub joint_velocities_rad_per_s: [f64; 7],
    /// The plan being executed, if any.
    pub active_plan: Option<PlanId>,
}

/// A force/torque sample at the probe tip, in the probe tip frame.
///
/// Layout: `measured_at_us` varint u64, `force_n` 3 f64, `torque_n_m` 3 f64.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "arbitrary", derive(arbitrary::Arbitrary))]
pub struct WrenchSample {
    /// When measured, on the ambulance's link clock.
    pub measured_at_us: u64,
    /// Force on the probe, newtons, probe tip frame (z along the probe axis, into the patient).
    pub force_n: [f64; 3],
    /// Torque about the probe tip, newton metres.
    pub torque_n_m: [f64; 3],
}

/// The ambulance's session-level state, sent on change and once a second.
///
/// Layout: `at_us` varint u64, `mode` tag, `estop_latched` bool byte, `awaiting_approval`
/// option + varint u64, `active_plan` option + varint u64, `console` option + string.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "arbitrary", derive(arbitrary::Arbitrary))]
pub struct Status {
    /// When, on the ambulance's link clock.
    pub at_us: u64,
    /// Current robot mode.
    pub mode: RobotMode,
    /// Whether an emergency stop is latched.
    pub estop_latched: bool,
    /// The proposed plan waiting for the operator's approval, if any.
    pub awaiting_approval: Option<PlanId>,
    /// The plan being executed, if any.
    pub active_plan: Option<PlanId>,
    /// The identity of the console in command, if one is connected.
    pub console: Option<String>,
}

/// Something went wrong on the ambulance that the operator must know about.
///
/// Layout: `at_us` varint u64, `code` tag ([`FaultCode`]), `detail` string.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "arbitrary", derive(arbitrary::Arbitrary))]
pub struct Fault {
    /// When, on the ambulance's link clock.
    pub at_us: u64,
    /// What kind of fault.
    pub code: FaultCode,
    /// What happened and what the ambulance did about it.
    pub detail: String,
}

/// Fault categories. Tags are fixed: new codes are appended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "arbitrary", derive(arbitrary::Arbitrary))]
pub enum FaultCode {
    /// Tag 0: the commanding console fell silent; the robot held or retracted.
    LinkLost,
    /// Tag 1: contact force exceeded its cap or rate limit.
    ForceLimit,
    /// Tag 2: a Cartesian speed or acceleration limit was hit.
    SpeedLimit,
    /// Tag 3: the probe would leave the workspace box or the clearance above the patient.
    Workspace,
    /// Tag 4: a joint neared its limit.
    JointLimit,
    /// Tag 5: a sensor sample was invalid (NaN, stuck, force spike).
    Sensor,
    /// Tag 6: the control loop missed its deadline.
    ControllerOverrun,
    /// Tag 7: an emergency stop was triggered.
    EStop,
    /// Tag 8: the robot loop refused an approved plan before moving (its own re-check of
    /// limits, reach and clearance against its latest view failed).
    PlanRefused,
}

impl Validate for RobotState {
    fn validate(&self) -> Result<(), ValidationError> {
        validate::pose(
            "robot_state.robot_base_from_probe_tip",
            &self.robot_base_from_probe_tip,
        )?;
        validate::finite("robot_state.joint_positions_rad", &self.joint_positions_rad)?;
        validate::finite(
            "robot_state.joint_velocities_rad_per_s",
            &self.joint_velocities_rad_per_s,
        )
    }
}

impl Validate for WrenchSample {
    fn validate(&self) -> Result<(), ValidationError> {
        validate::finite("wrench.force_n", &self.force_n)?;
        validate::finite("wrench.torque_n_m", &self.torque_n_m)
    }
}

impl Validate for Status {
    fn validate(&self) -> Result<(), ValidationError> {
        match &self.console {
            Some(console) => validate::text("status.console", console),
            None => Ok(()),
        }
    }
}

impl Validate for Fault {
    fn validate(&self) -> Result<(), ValidationError> {
        validate::text("fault.detail", &self.detail)
    }
}
