//! The robot loop's limits: every number the controller holds the arm to, whatever a plan
//! says. docs/safety.md lists each with its default, its reaction and its test.

use crate::envelope::{Envelope, MAX_FORCE_CAP_N};

/// Limits enforced at every tick. Built from the plan [`Envelope`] so the up-front plan
/// check and the loop agree on the shared numbers.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotLimits {
    /// Hard cap on the sensed contact force (norm), newtons; at most [`MAX_FORCE_CAP_N`].
    pub force_cap_n: f64,
    /// Above this share of the cap the controller stops pressing further in.
    pub force_soft_share: f64,
    /// Fastest change of the sensed axial force, N/s (filtered). Faster means an impact.
    pub force_rate_limit_n_per_s: f64,
    /// A force above this in free motion is an unexpected contact (an obstacle), newtons.
    pub free_contact_force_n: f64,
    /// Commanded probe speed in free motion, m/s.
    pub free_speed_m_per_s: f64,
    /// Commanded probe acceleration in free motion, m/s^2.
    pub free_accel_m_per_s2: f64,
    /// Commanded angular speed in free motion, rad/s.
    pub free_angular_speed_rad_per_s: f64,
    /// Commanded speed along the probe axis while approaching or in contact, m/s.
    pub contact_axial_speed_m_per_s: f64,
    /// Commanded speed across the skin while in contact (Yang et al.: 6.5 mm/s), m/s.
    pub contact_speed_m_per_s: f64,
    /// Commanded acceleration in contact, m/s^2.
    pub contact_accel_m_per_s2: f64,
    /// Commanded angular speed in contact, rad/s.
    pub contact_angular_speed_rad_per_s: f64,
    /// Speed of the straight approach from the entry pose towards the skin, m/s.
    pub approach_speed_m_per_s: f64,
    /// Speed of a retraction back to the entry pose, m/s.
    pub retract_speed_m_per_s: f64,
    /// A measured speed this many times the mode's commanded limit is a fault.
    pub measured_speed_factor: f64,
    /// Largest distance between the commanded and the measured probe tip, metres: an arm
    /// that does not follow (its own protective stop, an obstacle) stops the command.
    pub max_tracking_error_m: f64,
    /// Lower corner of the workspace box, robot base frame, metres.
    pub workspace_min_m: [f64; 3],
    /// Upper corner of the workspace box, robot base frame, metres.
    pub workspace_max_m: [f64; 3],
    /// Least clearance between the probe (its footprint) and the slave's own view of the
    /// patient surface in free motion, metres. Waived only along the approach axis.
    pub min_clearance_m: f64,
    /// Radius of the approach corridor around the goal's axis, metres: the only place the
    /// probe may come closer to the patient than `min_clearance_m`.
    pub approach_corridor_m: f64,
    /// How far past the planned landing point the probe may press along its axis, metres.
    pub max_depth_past_goal_m: f64,
    /// Distance kept from every joint limit, radians.
    pub joint_margin_rad: f64,
    /// Longest approval-to-motion plan duration, seconds.
    pub max_plan_duration_s: f64,
    /// Silence from the network side after which the loop acts as if the link were lost.
    pub watchdog_timeout_s: f64,
    /// A gap between ticks longer than this counts as a missed deadline, seconds.
    pub overrun_gap_s: f64,
    /// This many missed deadlines in a row stop the arm. Between ticks the arm holds its
    /// last rest pose on its own impedance controller, so a short gap is harmless; a long
    /// one means the loop lost control of the timing (20 ms: where Franka's and KUKA FRI's
    /// own communication watchdogs stop the arm too).
    pub overruns_in_row_fault: u32,
    /// isContact (Ma et al.): position tolerance for reaching the entry pose, metres.
    pub reach_tolerance_m: f64,
    /// isContact (Ma et al.): orientation tolerance for reaching the entry pose, radians.
    pub reach_tolerance_rad: f64,
}

impl RobotLimits {
    /// The loop's limits for a plan envelope; the other numbers take their defaults.
    pub fn from_envelope(envelope: &Envelope) -> RobotLimits {
        RobotLimits {
            force_cap_n: envelope.force_cap_n.min(MAX_FORCE_CAP_N),
            free_speed_m_per_s: envelope.max_free_speed_m_per_s,
            workspace_min_m: envelope.workspace_min_m,
            workspace_max_m: envelope.workspace_max_m,
            max_plan_duration_s: envelope.max_duration_s,
            ..RobotLimits::default()
        }
    }

    /// Whether a robot-base point lies inside the workspace box.
    pub fn in_workspace(&self, point_m: &nalgebra::Point3<f64>) -> bool {
        (0..3).all(|i| {
            let lo = self.workspace_min_m.get(i).copied().unwrap_or(f64::NAN);
            let hi = self.workspace_max_m.get(i).copied().unwrap_or(f64::NAN);
            (lo..=hi).contains(&point_m[i])
        })
    }
}

impl Default for RobotLimits {
    fn default() -> Self {
        let envelope = Envelope::default();
        RobotLimits {
            force_cap_n: envelope.force_cap_n,
            force_soft_share: 0.8,
            force_rate_limit_n_per_s: 200.0,
            free_contact_force_n: 3.0,
            free_speed_m_per_s: envelope.max_free_speed_m_per_s,
            free_accel_m_per_s2: 0.5,
            free_angular_speed_rad_per_s: 0.6,
            contact_axial_speed_m_per_s: 0.03,
            contact_speed_m_per_s: 0.0065,
            contact_accel_m_per_s2: 0.5,
            contact_angular_speed_rad_per_s: 0.1,
            approach_speed_m_per_s: 0.01,
            retract_speed_m_per_s: 0.02,
            measured_speed_factor: 2.0,
            max_tracking_error_m: 0.03,
            workspace_min_m: envelope.workspace_min_m,
            workspace_max_m: envelope.workspace_max_m,
            min_clearance_m: 0.01,
            approach_corridor_m: 0.01,
            max_depth_past_goal_m: 0.025,
            joint_margin_rad: 5f64.to_radians(),
            max_plan_duration_s: envelope.max_duration_s,
            watchdog_timeout_s: 0.25,
            overrun_gap_s: 0.0025,
            overruns_in_row_fault: 20,
            reach_tolerance_m: 0.002,
            reach_tolerance_rad: 0.03,
        }
    }
}
