//! The limits the 1 kHz controller holds at every tick, as verdicts: each guard looks at
//! one tick's measurements against the [`RobotLimits`] and says whether a limit is broken,
//! with the fault to report and the [`Reaction`] it calls for. The controller decides when
//! a guard applies (which phases) and carries the reaction out; docs/safety.md lists every
//! limit with its default, its reaction and its test.
//!
//! The plan check takes its predicates from here too (a finite arm sample, the approach
//! corridor), so the loop and the up-front check judge a pose alike.

use nalgebra::{Isometry3, Point3};
use teleecho_protocol::FaultCode;

use super::driver::{ArmSample, WrenchReading};
use super::limits::RobotLimits;
use super::pose::probe_axis;
use super::surface::SurfaceView;
use teleecho_robot_model::Arm;

/// What a breach makes the controller do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reaction {
    /// Stop where the probe is (decelerating within the limits) and hold.
    Hold,
    /// Lift back along the probe axis to the entry pose, then hold in Fault.
    Retract,
    /// Jump the commanded pose back along the probe axis at once, then retract.
    BackOff,
}

/// A broken limit: the fault to report and what to do about it.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Breach {
    /// The fault reported to every session.
    pub(crate) code: FaultCode,
    /// What was seen, for the operator.
    pub(crate) detail: String,
    /// What the controller does about it.
    pub(crate) reaction: Reaction,
}

impl Breach {
    fn new(code: FaultCode, detail: String, reaction: Reaction) -> Breach {
        Breach {
            code,
            detail,
            reaction,
        }
    }
}

/// Whether every number of an arm sample is finite (a driver may report garbage).
pub(crate) fn arm_sample_finite(arm: &ArmSample) -> bool {
    let pose = &arm.robot_base_from_probe_tip;
    pose.translation.vector.iter().all(|v| v.is_finite())
        && pose.rotation.coords.iter().all(|v| v.is_finite())
        && arm.tip_velocity_m_per_s.iter().all(|v| v.is_finite())
        && arm.joint_positions_rad.iter().all(|v| v.is_finite())
        && arm.joint_velocities_rad_per_s.iter().all(|v| v.is_finite())
}

/// Whether `point` lies in the cylinder of `radius_m` around the entry pose's probe axis,
/// on the patient's side of the entry pose or just above it.
pub fn in_corridor(entry: &Isometry3<f64>, point: &Point3<f64>, radius_m: f64) -> bool {
    let axis = probe_axis(entry);
    let offset = point.coords - entry.translation.vector;
    let along_m = axis.dot(&offset);
    let across_m = (offset - axis * along_m).norm();
    across_m <= radius_m && along_m >= -radius_m
}

/// `pose` with its position clamped into the workspace box (the orientation kept).
pub(crate) fn clamp_to_box(pose: &Isometry3<f64>, limits: &RobotLimits) -> Isometry3<f64> {
    let mut clamped = *pose;
    for i in 0..3 {
        let lo = limits.workspace_min_m.get(i).copied().unwrap_or(0.0);
        let hi = limits.workspace_max_m.get(i).copied().unwrap_or(0.0);
        let v = clamped.translation.vector[i];
        clamped.translation.vector[i] = v.clamp(lo, hi.max(lo));
    }
    clamped
}

/// Whether the network side has been silent past the loop's own watchdog at `now_s`
/// (never heard counts as silent).
pub(crate) fn link_silent(last_pulse_s: Option<f64>, now_s: f64, limits: &RobotLimits) -> bool {
    last_pulse_s.is_none_or(|pulse| now_s - pulse > limits.watchdog_timeout_s)
}

/// Missed control ticks: a gap of `dt_s` on a loop of `period_s` that is the
/// `late_in_row`-th late tick in a row. A single long gap counts every tick it swallowed.
pub(crate) fn overrun(
    dt_s: f64,
    period_s: f64,
    late_in_row: u32,
    limits: &RobotLimits,
    reaction: Reaction,
) -> Option<Breach> {
    let missed = ((dt_s / period_s).round() as u32).saturating_sub(1);
    let missed = missed.max(late_in_row);
    (missed >= limits.overruns_in_row_fault).then(|| {
        let detail = format!(
            "{missed} control ticks missed in a row (last gap {:.1} ms)",
            dt_s * 1e3
        );
        Breach::new(FaultCode::ControllerOverrun, detail, reaction)
    })
}

/// The force cap on one finite raw sample, before any filtering (less the tare's `bias`):
/// a force spike above the cap backs off too. Better one needless lift than one late one.
pub(crate) fn force_cap(
    raw: &WrenchReading,
    bias: &WrenchReading,
    limits: &RobotLimits,
) -> Option<Breach> {
    let total_n = (raw.force_n - bias.force_n).norm();
    (total_n > limits.force_cap_n).then(|| {
        let detail = format!(
            "sensed force {total_n:.1} N above the {:.1} N cap",
            limits.force_cap_n
        );
        Breach::new(FaultCode::ForceLimit, detail, Reaction::BackOff)
    })
}

/// The filtered force's rate of change in contact: faster than the limit means an impact.
pub(crate) fn force_rate(rate_n_per_s: f64, limits: &RobotLimits) -> Option<Breach> {
    (rate_n_per_s.abs() > limits.force_rate_limit_n_per_s).then(|| {
        let detail = format!(
            "force changed at {rate_n_per_s:.0} N/s, above {:.0} N/s",
            limits.force_rate_limit_n_per_s
        );
        Breach::new(FaultCode::ForceLimit, detail, Reaction::BackOff)
    })
}

/// A force in free motion (less the tare's `bias`) above the free-contact limit: an
/// obstacle the plan did not expect. `axial_n` is the filtered axial force, for the report.
pub(crate) fn unexpected_contact(
    raw: &WrenchReading,
    bias: &WrenchReading,
    axial_n: f64,
    limits: &RobotLimits,
) -> Option<Breach> {
    let total_n = (raw.force_n - bias.force_n).norm();
    (total_n > limits.free_contact_force_n).then(|| {
        let detail =
            format!("unexpected contact: {total_n:.1} N in free motion (axial {axial_n:.1} N)");
        Breach::new(FaultCode::ForceLimit, detail, Reaction::BackOff)
    })
}

/// The measured arm while it moves on its own, in this order: a finite state, the joint
/// limits, the workspace box, the measured speed against the mode's commanded bound
/// (`mode_speed_m_per_s`), and how far the arm lags behind its `commanded` pose.
/// `motion_reaction` is what speed and tracking breaches call for in this phase.
pub(crate) fn arm_state(
    arm: &ArmSample,
    model: &Arm,
    limits: &RobotLimits,
    mode_speed_m_per_s: f64,
    commanded: Option<&Isometry3<f64>>,
    motion_reaction: Reaction,
) -> Option<Breach> {
    let tip = Point3::from(arm.robot_base_from_probe_tip.translation.vector);
    let joints_finite = arm.joint_positions_rad.iter().all(|q| q.is_finite());
    if !joints_finite || !tip.coords.iter().all(|v| v.is_finite()) {
        return Some(Breach::new(
            FaultCode::Sensor,
            "arm state is not finite".into(),
            Reaction::Hold,
        ));
    }
    if let Some((joint, distance_rad)) = model.near_limit(&arm.joint_positions_rad) {
        let detail = format!(
            "joint {} within {:.1} deg of its limit",
            joint + 1,
            distance_rad.to_degrees()
        );
        return Some(Breach::new(FaultCode::JointLimit, detail, Reaction::Hold));
    }
    if !limits.in_workspace(&tip) {
        return Some(Breach::new(
            FaultCode::Workspace,
            format!(
                "probe at {:?} m left the workspace box",
                tip.coords.as_slice()
            ),
            Reaction::Hold,
        ));
    }
    let bound = mode_speed_m_per_s * limits.measured_speed_factor;
    let speed = arm.tip_velocity_m_per_s.norm();
    if speed > bound.max(0.01) {
        let detail = format!("probe moved at {speed:.3} m/s, above {bound:.3} m/s");
        return Some(Breach::new(FaultCode::SpeedLimit, detail, motion_reaction));
    }
    // The arm must follow its command: if it does not (its own protective stop, a
    // refused command, an obstacle holding it) the command must not run away from it.
    if let Some(commanded) = commanded {
        let lag_m = (commanded.translation.vector - tip.coords).norm();
        let limit_m = limits.max_tracking_error_m;
        if lag_m > limit_m {
            let detail = format!(
                "the arm is {:.0} mm behind its command (at most {:.0} mm)",
                lag_m * 1e3,
                limit_m * 1e3
            );
            return Some(Breach::new(FaultCode::SpeedLimit, detail, motion_reaction));
        }
    }
    None
}

/// The entry pose still not reached `timeout_s` after the plan's end (`t_s` into a plan of
/// `duration_s`), `distance_m` and `angle_rad` away from it.
pub(crate) fn entry_overdue(
    t_s: f64,
    duration_s: f64,
    timeout_s: f64,
    distance_m: f64,
    angle_rad: f64,
) -> Option<Breach> {
    (t_s > duration_s + timeout_s).then(|| {
        let detail = format!(
            "entry pose not reached ({:.1} mm, {:.3} rad off)",
            distance_m * 1e3,
            angle_rad
        );
        Breach::new(FaultCode::Workspace, detail, Reaction::Hold)
    })
}

/// In approach or contact, the commanded depth below the entry pose past `max_depth_m`
/// (the planned landing point plus the limit): no tissue there means the view of the
/// patient was wrong.
pub(crate) fn past_goal(depth_m: f64, max_depth_m: f64, limits: &RobotLimits) -> Option<Breach> {
    (depth_m > max_depth_m).then(|| {
        let detail = format!(
            "no expected contact force {:.0} mm past the planned landing point",
            limits.max_depth_past_goal_m * 1e3
        );
        Breach::new(FaultCode::Workspace, detail, Reaction::Retract)
    })
}

/// The commanded probe `point` too close to the slave's own view of the patient, outside
/// the approach corridor around the running plan's `entry` pose.
pub(crate) fn clearance(
    surface: &SurfaceView,
    point: &Point3<f64>,
    entry: Option<&Isometry3<f64>>,
    limits: &RobotLimits,
) -> Option<Breach> {
    let clearance_m = surface.clearance_m(point);
    let in_corridor =
        entry.is_some_and(|entry| in_corridor(entry, point, limits.approach_corridor_m));
    (clearance_m < limits.min_clearance_m && !in_corridor).then(|| {
        let detail = format!(
            "commanded probe would pass {:.1} mm from the patient (minimum {:.0} mm)",
            clearance_m * 1e3,
            limits.min_clearance_m * 1e3
        );
        Breach::new(FaultCode::Workspace, detail, Reaction::Hold)
    })
}
