//! The loop's own check of an approved plan before its first tick: against the limits, the
//! arm's reach and joint limits, where the probe is now, and the slave's own view of the
//! patient. The console's planner is not trusted to have done any of this.

use nalgebra::{Isometry3, Point3, Vector3};
use teleecho_protocol::{Plan, PlanId};

use super::driver::ArmSample;
use super::guards::{arm_sample_finite, in_corridor};
use super::limits::RobotLimits;
use super::pose::{isometry_from_pose, pose_error, probe_axis};
use super::surface::SurfaceView;
use crate::envelope::Envelope;
use teleecho_robot_model::Arm;

/// Path samples are checked at least this densely, metres.
const CHECK_STEP_M: f64 = 0.005;
/// Inverse kinematics is checked at least this densely along the path, metres and
/// radians (each solve is seeded with the previous one, so it follows one arm posture).
const IK_STEP_M: f64 = 0.02;
const IK_STEP_RAD: f64 = 0.1;
/// Most waypoints (and scan points) the loop will check and run: bounds the check's cost
/// inside the 1 kHz loop (a few milliseconds at this size).
pub const MAX_PLAN_POINTS: usize = 2000;
/// The plan must start this close to where the probe is, metres / radians.
const START_TOLERANCE_M: f64 = 0.01;
const START_TOLERANCE_RAD: f64 = 0.1;
/// The entry pose must lie this far above the goal along its axis, metres.
const ENTRY_HEIGHT_MIN_M: f64 = 0.005;
const ENTRY_HEIGHT_MAX_M: f64 = 0.15;
/// The goal must lie this close to the slave's view of the skin, metres.
const GOAL_SURFACE_TOLERANCE_M: f64 = 0.02;
/// The goal's probe axis must point into the patient within this angle of the inward
/// surface normal, radians (60 degrees).
const GOAL_NORMAL_TOLERANCE_RAD: f64 = std::f64::consts::FRAC_PI_3;

/// A plan that passed the check, converted for execution.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckedPlan {
    /// The plan's id.
    pub plan_id: PlanId,
    /// Timed poses of the free path, seconds from start.
    pub waypoints: Vec<(f64, Isometry3<f64>)>,
    /// The last waypoint: the entry pose above the goal.
    pub entry: Isometry3<f64>,
    /// The landing pose on the skin.
    pub goal: Isometry3<f64>,
    /// Distance from the entry pose down to the goal along the probe axis, metres.
    pub entry_height_m: f64,
    /// Contact force setpoint, newtons.
    pub force_n: f64,
    /// Time of the last waypoint, seconds.
    pub duration_s: f64,
    /// The scan after landing: (seconds from its start, offset across the skin along the
    /// goal's x and y axes, metres). Empty: land and hold.
    pub scan: Vec<(f64, [f64; 2])>,
    /// Half-width of the force band the scan keeps, newtons.
    pub force_band_n: f64,
}

impl CheckedPlan {
    /// The scan offset and its rate at `t_s` into the scan (held at the ends), metres and
    /// m/s along the goal's x and y axes.
    pub fn scan_sample(&self, t_s: f64) -> ([f64; 2], [f64; 2]) {
        let Some(&(_, first)) = self.scan.first() else {
            return ([0.0; 2], [0.0; 2]);
        };
        if t_s <= 0.0 {
            return (first, [0.0; 2]);
        }
        for pair in self.scan.windows(2) {
            let [(ta, a), (tb, b)] = pair else { continue };
            if t_s <= *tb {
                let s = (t_s - ta) / (tb - ta);
                let rate = [(b[0] - a[0]) / (tb - ta), (b[1] - a[1]) / (tb - ta)];
                return ([a[0] + (b[0] - a[0]) * s, a[1] + (b[1] - a[1]) * s], rate);
            }
        }
        (self.scan.last().map_or([0.0; 2], |&(_, p)| p), [0.0; 2])
    }

    /// When the scan ends, seconds from its start (0 without a scan).
    pub fn scan_duration_s(&self) -> f64 {
        self.scan.last().map_or(0.0, |&(t, _)| t)
    }

    /// The pose and velocity the plan asks for at `t_s` (held at the ends).
    pub fn sample(&self, t_s: f64) -> (Isometry3<f64>, Vector3<f64>) {
        let Some(&(first_t, first)) = self.waypoints.first() else {
            return (self.entry, Vector3::zeros());
        };
        if t_s <= first_t {
            return (first, Vector3::zeros());
        }
        for pair in self.waypoints.windows(2) {
            let (&(ta, a), &(tb, b)) = match pair {
                [a, b] => (a, b),
                _ => continue,
            };
            if t_s <= tb {
                let s = (t_s - ta) / (tb - ta);
                let velocity = (b.translation.vector - a.translation.vector) / (tb - ta);
                return (a.lerp_slerp(&b, s), velocity);
            }
        }
        (self.entry, Vector3::zeros())
    }
}

/// Why the loop refuses a plan. Sent to the console as the refusal's detail.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanRefusal {
    /// The plan envelope (force, workspace, speed, duration).
    #[error("{0}")]
    Envelope(#[from] crate::envelope::EnvelopeViolation),
    /// The plan does not start where the probe is.
    #[error("plan starts {distance_mm:.1} mm / {angle_rad:.3} rad from the probe's pose")]
    Start {
        /// Distance, millimetres.
        distance_mm: f64,
        /// Angle, radians.
        angle_rad: f64,
    },
    /// The last waypoint is not an entry pose above the goal along its axis.
    #[error(
        "plan must end on the goal's axis {min_mm:.0}-{max_mm:.0} mm above it, aligned: {detail}"
    )]
    Entry {
        /// What is wrong.
        detail: String,
        /// Lowest entry height, mm.
        min_mm: f64,
        /// Highest entry height, mm.
        max_mm: f64,
    },
    /// More points than the loop checks.
    #[error("plan has {points} points, at most {max}")]
    TooLong {
        /// How many.
        points: usize,
        /// The limit.
        max: usize,
    },
    /// The setpoint is above the force the loop lets the probe press to (the soft limit).
    #[error("contact force {requested_n:.1} N is above the {max_n:.1} N the loop presses to")]
    Setpoint {
        /// Requested.
        requested_n: f64,
        /// The soft limit.
        max_n: f64,
    },
    /// A segment turns faster than the free-motion limit allows.
    #[error("segment {segment} turns at {rate_rad_per_s:.2} rad/s, above {limit_rad_per_s} rad/s")]
    AngularSpeed {
        /// Index of the segment's first waypoint.
        segment: usize,
        /// Its angular speed.
        rate_rad_per_s: f64,
        /// The limit.
        limit_rad_per_s: f64,
    },
    /// A segment accelerates harder than the free-motion limit allows.
    #[error("waypoint {index} needs {accel_m_per_s2:.2} m/s^2, above {limit_m_per_s2} m/s^2")]
    Acceleration {
        /// Waypoint index.
        index: usize,
        /// Needed acceleration.
        accel_m_per_s2: f64,
        /// The limit.
        limit_m_per_s2: f64,
    },
    /// No view of the patient, so clearance cannot be checked.
    #[error("no view of the patient surface yet")]
    NoSurface,
    /// The path passes too close to (or through) the patient.
    #[error(
        "path at {at_s:.2} s passes {clearance_mm:.1} mm from the patient (minimum {min_mm:.0} mm)"
    )]
    Clearance {
        /// Plan time of the offending sample, seconds.
        at_s: f64,
        /// Clearance there, millimetres (negative: inside the patient).
        clearance_mm: f64,
        /// The minimum, millimetres.
        min_mm: f64,
    },
    /// The goal is not on the skin as the slave sees it.
    #[error("goal is {offset_mm:.1} mm from the patient surface the ambulance sees")]
    GoalOffSurface {
        /// Signed distance above the surface, millimetres.
        offset_mm: f64,
    },
    /// The goal's probe axis does not point into the patient.
    #[error("goal probe axis is {angle_deg:.0} deg from the inward surface normal")]
    GoalNormal {
        /// Angle, degrees.
        angle_deg: f64,
    },
    /// The scan moves across the skin faster than the contact limit (Yang et al.:
    /// 6.5 mm/s), strays too far from the landing point, or leaves the patient.
    #[error("scan: {detail}")]
    Scan {
        /// What is wrong.
        detail: String,
    },
    /// The arm cannot reach a path pose within its joint limits and margin.
    #[error("arm cannot reach the path at {at_s:.2} s: {detail}")]
    Reach {
        /// Plan time, seconds.
        at_s: f64,
        /// The kinematics' reason.
        detail: String,
    },
}

/// Checks `plan` against everything the loop knows. See the module docs.
pub fn check_plan(
    plan: &Plan,
    limits: &RobotLimits,
    arm: &Arm,
    surface: Option<&SurfaceView>,
    now: &ArmSample,
) -> Result<CheckedPlan, PlanRefusal> {
    let envelope = Envelope {
        workspace_min_m: limits.workspace_min_m,
        workspace_max_m: limits.workspace_max_m,
        force_cap_n: limits.force_cap_n,
        max_free_speed_m_per_s: limits.free_speed_m_per_s,
        max_duration_s: limits.max_plan_duration_s,
    };
    envelope.check(plan)?;
    if plan.waypoints.len() > MAX_PLAN_POINTS || plan.scan.len() > MAX_PLAN_POINTS {
        return Err(PlanRefusal::TooLong {
            points: plan.waypoints.len().max(plan.scan.len()),
            max: MAX_PLAN_POINTS,
        });
    }
    let soft_cap_n = limits.force_cap_n * limits.force_soft_share;
    if plan.contact_force_n > soft_cap_n {
        return Err(PlanRefusal::Setpoint {
            requested_n: plan.contact_force_n,
            max_n: soft_cap_n,
        });
    }
    if !arm_sample_finite(now) {
        return Err(PlanRefusal::Start {
            distance_mm: f64::NAN,
            angle_rad: f64::NAN,
        });
    }
    let waypoints: Vec<(f64, Isometry3<f64>)> = plan
        .waypoints
        .iter()
        .map(|w| {
            (
                w.time_from_start_s,
                isometry_from_pose(&w.robot_base_from_probe_tip),
            )
        })
        .collect();
    let (Some(&(_, start)), Some(&(duration_s, entry))) = (waypoints.first(), waypoints.last())
    else {
        return Err(PlanRefusal::Entry {
            detail: "no waypoints".into(),
            min_mm: ENTRY_HEIGHT_MIN_M * 1e3,
            max_mm: ENTRY_HEIGHT_MAX_M * 1e3,
        });
    };
    let goal = isometry_from_pose(&plan.robot_base_from_goal);
    let (distance_m, angle_rad) = pose_error(&start, &now.robot_base_from_probe_tip);
    if distance_m > START_TOLERANCE_M || angle_rad > START_TOLERANCE_RAD {
        return Err(PlanRefusal::Start {
            distance_mm: distance_m * 1e3,
            angle_rad,
        });
    }
    let entry_height_m = check_entry(&entry, &goal, limits)?;
    check_acceleration(&waypoints, limits)?;
    for (segment, pair) in waypoints.windows(2).enumerate() {
        let [(ta, a), (tb, b)] = pair else { continue };
        let rate_rad_per_s = a.rotation.angle_to(&b.rotation) / (tb - ta);
        if rate_rad_per_s > limits.free_angular_speed_rad_per_s * 1.01 {
            return Err(PlanRefusal::AngularSpeed {
                segment,
                rate_rad_per_s,
                limit_rad_per_s: limits.free_angular_speed_rad_per_s,
            });
        }
    }
    let surface = surface.ok_or(PlanRefusal::NoSurface)?;
    check_goal(&goal, surface)?;
    let checked = CheckedPlan {
        plan_id: plan.plan_id,
        waypoints,
        entry,
        goal,
        entry_height_m,
        force_n: plan.contact_force_n,
        duration_s,
        scan: plan
            .scan
            .iter()
            .map(|p| (p.time_from_start_s, p.offset_m))
            .collect(),
        force_band_n: plan.force_band_n,
    };
    let seed = check_path(&checked, limits, arm, surface, now)?;
    check_scan(&checked, limits, arm, surface, &seed)?;
    Ok(checked)
}

fn check_entry(
    entry: &Isometry3<f64>,
    goal: &Isometry3<f64>,
    limits: &RobotLimits,
) -> Result<f64, PlanRefusal> {
    let refuse = |detail: String| PlanRefusal::Entry {
        detail,
        min_mm: ENTRY_HEIGHT_MIN_M * 1e3,
        max_mm: ENTRY_HEIGHT_MAX_M * 1e3,
    };
    let axis = probe_axis(goal);
    let offset = goal.translation.vector - entry.translation.vector;
    let height_m = axis.dot(&offset);
    let lateral_m = (offset - axis * height_m).norm();
    if lateral_m > limits.reach_tolerance_m {
        return Err(refuse(format!("{:.1} mm off the axis", lateral_m * 1e3)));
    }
    if !(ENTRY_HEIGHT_MIN_M..=ENTRY_HEIGHT_MAX_M).contains(&height_m) {
        return Err(refuse(format!("{:.1} mm above the goal", height_m * 1e3)));
    }
    let angle_rad = entry.rotation.angle_to(&goal.rotation);
    if angle_rad > limits.reach_tolerance_rad {
        return Err(refuse(format!("turned {angle_rad:.3} rad from the goal")));
    }
    Ok(height_m)
}

fn check_acceleration(
    waypoints: &[(f64, Isometry3<f64>)],
    limits: &RobotLimits,
) -> Result<(), PlanRefusal> {
    // Finite differences between consecutive segment velocities; the shaper also bounds
    // the commanded acceleration, so this only refuses plans that could not be followed.
    let limit_m_per_s2 = limits.free_accel_m_per_s2 * 2.0;
    let velocity = |a: &(f64, Isometry3<f64>), b: &(f64, Isometry3<f64>)| {
        (b.1.translation.vector - a.1.translation.vector) / (b.0 - a.0)
    };
    for (index, triple) in waypoints.windows(3).enumerate() {
        if let [a, b, c] = triple {
            let dv = velocity(b, c) - velocity(a, b);
            let dt = (c.0 - a.0) / 2.0;
            let accel_m_per_s2 = dv.norm() / dt;
            if accel_m_per_s2 > limit_m_per_s2 {
                return Err(PlanRefusal::Acceleration {
                    index: index + 1,
                    accel_m_per_s2,
                    limit_m_per_s2,
                });
            }
        }
    }
    Ok(())
}

fn check_goal(goal: &Isometry3<f64>, surface: &SurfaceView) -> Result<(), PlanRefusal> {
    let point = Point3::from(goal.translation.vector);
    let Some((surface_point, outward_normal)) = surface.surface_point_below(&point) else {
        return Err(PlanRefusal::GoalOffSurface {
            offset_mm: f64::INFINITY,
        });
    };
    let offset_m = (point - surface_point).dot(&outward_normal);
    if offset_m.abs() > GOAL_SURFACE_TOLERANCE_M {
        return Err(PlanRefusal::GoalOffSurface {
            offset_mm: offset_m * 1e3,
        });
    }
    let angle_rad = probe_axis(goal).angle(&-outward_normal);
    if angle_rad > GOAL_NORMAL_TOLERANCE_RAD {
        return Err(PlanRefusal::GoalNormal {
            angle_deg: angle_rad.to_degrees(),
        });
    }
    Ok(())
}

/// Checks the free path and the approach; returns the joint angles at the goal.
fn check_path(
    plan: &CheckedPlan,
    limits: &RobotLimits,
    arm: &Arm,
    surface: &SurfaceView,
    now: &ArmSample,
) -> Result<[f64; 7], PlanRefusal> {
    let mut seed = now.joint_positions_rad;
    let mut since_ik_m = f64::INFINITY;
    let mut since_ik_rad = 0.0;
    for pair in plan.waypoints.windows(2) {
        let [(ta, a), (tb, b)] = pair else { continue };
        let length_m = (b.translation.vector - a.translation.vector).norm();
        let angle_rad = a.rotation.angle_to(&b.rotation);
        let steps = ((length_m / CHECK_STEP_M).max(angle_rad / 0.05).ceil() as usize).max(1);
        for i in 0..=steps {
            let s = i as f64 / steps as f64;
            let pose = a.lerp_slerp(b, s);
            let at_s = ta + (tb - ta) * s;
            check_clearance(plan, &pose, at_s, limits, surface)?;
            since_ik_m += length_m / steps as f64;
            since_ik_rad += angle_rad / steps as f64;
            if since_ik_m >= IK_STEP_M
                || since_ik_rad >= IK_STEP_RAD
                || (i == steps && pair_is_last(plan, tb))
            {
                since_ik_m = 0.0;
                since_ik_rad = 0.0;
                seed = reach(arm, &pose, &seed, at_s)?;
            }
        }
    }
    // The approach: from the entry pose down to the goal and past it by the depth limit.
    let depth_m = plan.entry_height_m + limits.max_depth_past_goal_m;
    let deepest = super::pose::along_axis(&plan.entry, depth_m);
    let at_goal = reach(arm, &plan.goal, &seed, plan.duration_s)?;
    reach(arm, &deepest, &seed, plan.duration_s)?;
    Ok(at_goal)
}

/// Farthest a scan may stray from its landing point, metres.
const MAX_SCAN_OFFSET_M: f64 = 0.1;

/// The scan: slow enough across the skin, near the landing point, on the patient the slave
/// sees, and reachable all along (IK seeded from the landing posture).
fn check_scan(
    plan: &CheckedPlan,
    limits: &RobotLimits,
    arm: &Arm,
    surface: &SurfaceView,
    seed: &[f64; 7],
) -> Result<(), PlanRefusal> {
    let refuse = |detail: String| PlanRefusal::Scan { detail };
    if plan.scan.is_empty() {
        return Ok(());
    }
    if !(plan.force_band_n > 0.0 && plan.force_band_n < plan.force_n) {
        return Err(refuse(format!(
            "force band {:.2} N must be positive and below the {:.2} N setpoint",
            plan.force_band_n, plan.force_n
        )));
    }
    if plan.scan.first().is_some_and(|&(_, p)| p != [0.0, 0.0]) {
        return Err(refuse(
            "the scan must start at the landing point (offset 0, 0)".into(),
        ));
    }
    let mut seed = *seed;
    for (i, pair) in plan.scan.windows(2).enumerate() {
        let [(ta, a), (tb, b)] = pair else { continue };
        let length_m = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        let speed = length_m / (tb - ta);
        if speed > limits.contact_speed_m_per_s * 1.01 {
            return Err(refuse(format!(
                "segment {i} moves at {:.1} mm/s, above the {:.1} mm/s contact limit",
                speed * 1e3,
                limits.contact_speed_m_per_s * 1e3
            )));
        }
    }
    for &(t_s, offset) in &plan.scan {
        let distance_m = offset[0].hypot(offset[1]);
        if distance_m > MAX_SCAN_OFFSET_M {
            return Err(refuse(format!(
                "point at {t_s:.1} s is {:.0} mm from the landing point (at most {:.0} mm)",
                distance_m * 1e3,
                MAX_SCAN_OFFSET_M * 1e3
            )));
        }
        let mut pose = plan.goal;
        pose.translation.vector += plan.goal.rotation * Vector3::new(offset[0], offset[1], 0.0);
        let point = Point3::from(pose.translation.vector);
        if surface.surface_point_below(&point).is_none() {
            return Err(refuse(format!("point at {t_s:.1} s is off the patient")));
        }
        seed = reach(arm, &pose, &seed, plan.duration_s + t_s)?;
    }
    Ok(())
}

fn pair_is_last(plan: &CheckedPlan, tb: &f64) -> bool {
    (plan.duration_s - tb).abs() < 1e-12
}

fn check_clearance(
    plan: &CheckedPlan,
    pose: &Isometry3<f64>,
    at_s: f64,
    limits: &RobotLimits,
    surface: &SurfaceView,
) -> Result<(), PlanRefusal> {
    let point = Point3::from(pose.translation.vector);
    let clearance_m = surface.clearance_m(&point);
    let corridor = in_corridor(&plan.entry, &point, limits.approach_corridor_m);
    let min_m = if corridor {
        0.0
    } else {
        limits.min_clearance_m
    };
    if clearance_m < min_m {
        return Err(PlanRefusal::Clearance {
            at_s,
            clearance_mm: clearance_m * 1e3,
            min_mm: min_m * 1e3,
        });
    }
    Ok(())
}

fn reach(
    arm: &Arm,
    pose: &Isometry3<f64>,
    seed: &[f64; 7],
    at_s: f64,
) -> Result<[f64; 7], PlanRefusal> {
    let solution = arm
        .solve_probe_tip(pose, seed)
        .map_err(|e| PlanRefusal::Reach {
            at_s,
            detail: e.to_string(),
        })?;
    if let Some((joint, distance_rad)) = arm.near_limit(&solution.q) {
        return Err(PlanRefusal::Reach {
            at_s,
            detail: format!(
                "joint {} would come within {:.1} deg of its limit",
                joint + 1,
                distance_rad.to_degrees()
            ),
        });
    }
    Ok(solution.q)
}
