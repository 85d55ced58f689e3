//! The circular-arc landing planner (Zhang et al. III.D): from the probe's current pose
//! along the unique circle through a middle point above the torso to a point a little out
//! along the landing normal, then straight in along the normal to the entry pose, slower.
//! The ambulance then runs its own force-controlled approach from the entry pose to the
//! skin.
//!
//! The middle point is searched upward (and along the way from start to entry) until the
//! whole arc, checked densely with the probe as a body, clears the obstacles (fitted model
//! and live cloud) by the margin and stays within the arm's reach; the lowest such arc is
//! taken (low arcs keep the wrist comfortable and the path short). Orientation turns from
//! the start rotation to the landing rotation about one fixed axis, in proportion to the
//! arc length travelled (a slerp, monotone in the arc parameter). Each segment is timed by
//! a rest-to-rest trapezoid within the speed, acceleration and angular limits and sampled
//! into waypoints at a fixed period. The finished plan is measured again as the ambulance
//! executes it (straight chords between waypoints) before it is returned.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use teleecho_protocol::{Plan, PlanHash, PlanId, Waypoint};

use super::arc::ArcPath;
use super::clearance::{ObstacleSet, ProbeBody, min_plan_clearance_m};
use super::landing::Landing;
use super::pose::{is_finite, pose_from_isometry};
use super::reach::ReachModel;
use super::refusal::PlanRefusal;
use super::timing::{MotionLimits, unit_profile};

/// Largest clearance the planner measures exactly, metres: beyond it, "clear".
const CLEARANCE_CAP_M: f64 = 0.1;
/// The reach model is asked at least this often along a path, metres / radians.
const REACH_STEP_M: f64 = 0.02;
const REACH_STEP_RAD: f64 = 0.1;
/// How far past the landing point the ambulance lets the probe press, metres (its
/// `max_depth_past_goal_m`): that pose must be reachable too.
const PRESS_DEPTH_M: f64 = 0.025;

/// Settings of the planner. Defaults sit inside the ambulance's robot-loop limits
/// (free motion 0.15 m/s, 0.5 m/s², 0.6 rad/s; clearance 10 mm).
#[derive(Debug, Clone, PartialEq)]
pub struct PlannerConfig {
    /// Least clearance between the probe body and the patient along the free path,
    /// metres, whatever the phase of the breath.
    pub margin_m: f64,
    /// How far the skin may move towards the probe beyond where the cloud frame saw it
    /// (breathing: the belly rises up to 10-20 mm), metres. The path keeps `margin_m +
    /// surface_motion_m` from the observed obstacles.
    pub surface_motion_m: f64,
    /// The probe as a body.
    pub probe: ProbeBody,
    /// Limits on the arc.
    pub arc_limits: MotionLimits,
    /// Limits on the straight approach along the normal (slower).
    pub approach_limits: MotionLimits,
    /// Length of the straight approach along the normal that ends at the entry pose,
    /// metres (0: the arc ends at the entry pose itself). Half and none are tried too
    /// when the arm cannot reach this far out.
    pub approach_lead_m: f64,
    /// Clearance check spacing along the path, metres.
    pub check_step_m: f64,
    /// Clearance check spacing in rotation, radians.
    pub check_step_rad: f64,
    /// Time between waypoints, seconds.
    pub waypoint_period_s: f64,
    /// Step of the middle point's height search, metres.
    pub middle_step_m: f64,
    /// First middle height tried, above the lower of start and arc end, metres. Low
    /// arcs come first: they are shorter and keep the wrist away from its limits (the
    /// probe tilts less far from the arm); the clearance check rejects those that dip
    /// too close to the patient.
    pub middle_min_rise_m: f64,
    /// Highest middle point, robot base z, metres.
    pub middle_max_z_m: f64,
    /// Where between start and arc end (horizontally) middle points are tried, in order.
    pub middle_fractions: Vec<f64>,
    /// Closest entry pose the planner moves to when the landing's own is out of reach,
    /// metres from the landing point along the probe axis (never farther out than the
    /// landing's entry).
    pub min_entry_clearance_m: f64,
    /// Contact force setpoint once landed, newtons.
    pub contact_force_n: f64,
    /// Force band half-width for a scan, newtons.
    pub force_band_n: f64,
    /// Longest plan, seconds (the ambulance's default envelope allows 120 s).
    pub max_duration_s: f64,
    /// Most waypoints (the ambulance checks at most 2000).
    pub max_waypoints: usize,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        PlannerConfig {
            margin_m: 0.015,
            surface_motion_m: 0.015,
            probe: ProbeBody::default(),
            arc_limits: MotionLimits {
                speed_m_per_s: 0.1,
                accel_m_per_s2: 0.3,
                angular_speed_rad_per_s: 0.4,
                angular_accel_rad_per_s2: 0.8,
            },
            approach_limits: MotionLimits {
                speed_m_per_s: 0.02,
                accel_m_per_s2: 0.1,
                angular_speed_rad_per_s: 0.1,
                angular_accel_rad_per_s2: 0.2,
            },
            approach_lead_m: 0.03,
            check_step_m: 0.005,
            check_step_rad: 0.05,
            waypoint_period_s: 0.1,
            middle_step_m: 0.02,
            middle_min_rise_m: 0.0,
            middle_max_z_m: 0.85,
            middle_fractions: vec![0.5, 0.35, 0.65],
            min_entry_clearance_m: 0.04,
            contact_force_n: 5.0,
            force_band_n: 1.0,
            max_duration_s: 110.0,
            max_waypoints: 1900,
        }
    }
}

/// What the operator sees before approving a plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanSummary {
    /// Path length of the free motion (arc and straight approach), metres.
    pub length_m: f64,
    /// Duration of the free motion, seconds (the ambulance's own approach to the skin and
    /// the contact come after).
    pub duration_s: f64,
    /// Least clearance of the probe body along the executed path, metres (capped at 0.1).
    pub min_clearance_m: f64,
    /// The arc's middle point, robot base frame, metres.
    pub middle_m: Point3<f64>,
    /// The arc's radius, metres (infinite for a straight path).
    pub radius_m: f64,
    /// Number of waypoints.
    pub waypoints: usize,
    /// The hash an approval of this plan names (of the plan exactly as returned: change
    /// its label or id and the hash changes).
    pub hash: PlanHash,
}

/// A plan ready to propose, with its summary and the landing it ends at.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedLanding {
    /// The plan for the ambulance.
    pub plan: Plan,
    /// What the operator approves.
    pub summary: PlanSummary,
    /// The landing it ends at.
    pub landing: Landing,
}

/// A candidate path before timing: the arc and the straight approach.
struct Candidate {
    arc: ArcPath,
    middle: Point3<f64>,
    start_rotation: UnitQuaternion<f64>,
    turn: Option<(nalgebra::Unit<Vector3<f64>>, f64)>,
    arc_end: Point3<f64>,
    entry: Isometry3<f64>,
    goal: Isometry3<f64>,
}

impl Candidate {
    fn rotation_at(&self, fraction: f64) -> UnitQuaternion<f64> {
        match self.turn {
            Some((axis, angle)) => {
                self.start_rotation * UnitQuaternion::from_axis_angle(&axis, angle * fraction)
            }
            None => self.start_rotation,
        }
    }

    fn turn_rad(&self) -> f64 {
        self.turn.map_or(0.0, |(_, a)| a)
    }

    fn arc_pose(&self, fraction: f64) -> Isometry3<f64> {
        let p = self.arc.point_at(self.arc.length_m() * fraction);
        Isometry3::from_parts(Translation3::from(p.coords), self.rotation_at(fraction))
    }

    fn approach_pose(&self, fraction: f64) -> Isometry3<f64> {
        let e = Point3::from(self.entry.translation.vector);
        let p = self.arc_end + (e - self.arc_end) * fraction;
        Isometry3::from_parts(Translation3::from(p.coords), self.entry.rotation)
    }
}

/// Plans a landing from `start` (the probe's current pose, robot base frame) to `landing`,
/// avoiding `obstacles`, within `reach`. See the module docs.
pub fn plan_landing(
    plan_id: PlanId,
    label: &str,
    start: &Isometry3<f64>,
    landing: &Landing,
    obstacles: &ObstacleSet,
    reach: &mut dyn ReachModel,
    config: &PlannerConfig,
) -> Result<PlannedLanding, PlanRefusal> {
    check_config(config)?;
    if !is_finite(start) {
        return Err(PlanRefusal::InvalidInput("the start pose is not finite"));
    }
    let goal = landing.robot_base_from_goal;
    let entry = landing.robot_base_from_entry;
    if !(is_finite(&goal) && is_finite(&entry)) {
        return Err(PlanRefusal::InvalidInput("the landing is not finite"));
    }
    // The straight approach runs back along the probe axis (the normal, or a tilted
    // prior's axis), where the ambulance expects the entry pose.
    let lead_dir = -(goal.rotation * Vector3::z());
    let entry_distance = (entry.translation.vector - goal.translation.vector).norm();
    let required = config.margin_m + config.surface_motion_m;
    let unreachable = |what: &'static str, pose: &Isometry3<f64>| PlanRefusal::Unreachable {
        what,
        x_m: pose.translation.x,
        y_m: pose.translation.y,
        z_m: pose.translation.z,
    };
    // The landing itself: is it reachable straight from the arm's posture now? A
    // warm-started solver may still get there along a path, so this only names the
    // refusal if no candidate reaches.
    reach.restart();
    let goal_reached_directly = reach.reaches(&goal) && reach.reaches(&entry);
    let entry_clearance = obstacles.probe_clearance_m(&config.probe, &entry, CLEARANCE_CAP_M);
    if entry_clearance < required {
        return Err(PlanRefusal::EntryBlocked {
            clearance_mm: entry_clearance * 1e3,
            required_mm: required * 1e3,
        });
    }
    let start_rotation = start.rotation;
    let delta = start_rotation.inverse() * entry.rotation;
    let turn = delta.axis_angle();
    let start_point = Point3::from(start.translation.vector);
    let mut best_clearance = f64::NEG_INFINITY;
    let mut last_unreachable = None;
    // Entry poses from the landing's out to `min_entry_clearance_m`, 5 mm apart (at the
    // edge of the reach a closer entry keeps the wrist nearer the shoulder), each with a
    // long straight approach first and shorter ones after.
    let mut entries = vec![entry_distance];
    while let Some(&last) = entries.last() {
        let next = last - 0.005;
        if next < config.min_entry_clearance_m - 1e-9 || entries.len() >= 30 {
            break;
        }
        entries.push(next);
    }
    let mut leads = vec![config.approach_lead_m];
    if config.approach_lead_m > 0.0 {
        leads.extend([config.approach_lead_m / 2.0, 0.0]);
    }
    let tries = entries
        .iter()
        .flat_map(|&e| leads.iter().map(move |&l| (e, l)));
    for (entry_m, lead) in tries {
        let mut entry = goal;
        entry.translation.vector += lead_dir * entry_m;
        if entry_m < entry_distance
            && obstacles.probe_clearance_m(&config.probe, &entry, CLEARANCE_CAP_M) < required
        {
            continue;
        }
        let arc_end = Point3::from(entry.translation.vector + lead_dir * lead);
        let base_z = start_point.z.min(arc_end.z) + config.middle_min_rise_m;
        let heights = ((config.middle_max_z_m - base_z) / config.middle_step_m).floor();
        let heights = if heights.is_finite() && heights >= 0.0 {
            heights as usize
        } else {
            0
        };
        // Already over the arc's end: no arc to search, only the straight approach.
        let (heights, fractions) = if (arc_end - start_point).norm() < 1e-3 {
            (0, vec![0.0])
        } else {
            (heights, config.middle_fractions.clone())
        };
        for k in 0..=heights {
            let z = (base_z + k as f64 * config.middle_step_m).min(config.middle_max_z_m);
            for &fraction in &fractions {
                let flat = start_point + (arc_end - start_point) * fraction;
                let middle = if fractions.len() == 1 && fraction == 0.0 {
                    start_point
                } else {
                    Point3::new(flat.x, flat.y, z)
                };
                let candidate = Candidate {
                    arc: ArcPath::through(start_point, middle, arc_end),
                    middle,
                    start_rotation,
                    turn,
                    arc_end,
                    entry,
                    goal,
                };
                match check_candidate(&candidate, obstacles, reach, config) {
                    Check::Clear => {
                        let mut used = *landing;
                        used.robot_base_from_entry = entry;
                        let planned =
                            time_and_verify(plan_id, label, &candidate, &used, obstacles, config)?;
                        if planned.summary.min_clearance_m >= required {
                            return Ok(planned);
                        }
                        best_clearance = best_clearance.max(planned.summary.min_clearance_m);
                    }
                    Check::Blocked(clearance) => best_clearance = best_clearance.max(clearance),
                    Check::Unreachable(pose) => last_unreachable = Some(pose),
                }
            }
        }
    }
    if best_clearance == f64::NEG_INFINITY {
        if !goal_reached_directly {
            return Err(unreachable("goal", &goal));
        }
        if let Some(pose) = last_unreachable {
            return Err(unreachable("path", &pose));
        }
    }
    Err(PlanRefusal::NoClearArc {
        min_clearance_mm: best_clearance * 1e3,
        required_mm: required * 1e3,
    })
}

enum Check {
    Clear,
    /// The least clearance found before the check stopped, metres.
    Blocked(f64),
    Unreachable(Isometry3<f64>),
}

/// Dense clearance and reach along a candidate's arc and approach.
fn check_candidate(
    candidate: &Candidate,
    obstacles: &ObstacleSet,
    reach: &mut dyn ReachModel,
    config: &PlannerConfig,
) -> Check {
    let length = candidate.arc.length_m();
    if !length.is_finite() {
        return Check::Blocked(f64::NEG_INFINITY);
    }
    let lead = (Point3::from(candidate.entry.translation.vector) - candidate.arc_end).norm();
    let segments: [(f64, f64, bool); 2] =
        [(length, candidate.turn_rad(), true), (lead, 0.0, false)];
    // Reach first (cheap, and decisive for an unreachable goal), then clearance.
    reach.restart();
    for (seg_length, angle, is_arc) in segments {
        let steps = (seg_length / REACH_STEP_M)
            .max(angle / REACH_STEP_RAD)
            .ceil()
            .clamp(1.0, 1e5) as usize;
        for i in 0..=steps {
            let f = i as f64 / steps as f64;
            let pose = if is_arc {
                candidate.arc_pose(f)
            } else {
                candidate.approach_pose(f)
            };
            if !reach.reaches(&pose) {
                return Check::Unreachable(pose);
            }
        }
    }
    // From the entry pose the ambulance approaches the goal and may press past it.
    let goal = candidate.goal;
    for depth_m in [0.0, PRESS_DEPTH_M] {
        let mut pose = goal;
        pose.translation.vector += goal.rotation * Vector3::z() * depth_m;
        if !reach.reaches(&pose) {
            return Check::Unreachable(pose);
        }
    }
    // Only "clear by the margin or not" matters here: a low cap keeps the queries short.
    let required = config.margin_m + config.surface_motion_m;
    let cap = required + 0.01;
    let mut least = cap;
    for (seg_length, angle, is_arc) in segments {
        let steps = (seg_length / config.check_step_m)
            .max(angle / config.check_step_rad)
            .ceil()
            .clamp(1.0, 1e5) as usize;
        for i in 0..=steps {
            let f = i as f64 / steps as f64;
            let pose = if is_arc {
                candidate.arc_pose(f)
            } else {
                candidate.approach_pose(f)
            };
            let clearance = obstacles.probe_clearance_m(&config.probe, &pose, cap);
            least = least.min(clearance);
            if clearance < required {
                return Check::Blocked(least);
            }
        }
    }
    Check::Clear
}

/// Times the candidate, samples the waypoints, builds the plan and measures it.
fn time_and_verify(
    plan_id: PlanId,
    label: &str,
    candidate: &Candidate,
    landing: &Landing,
    obstacles: &ObstacleSet,
    config: &PlannerConfig,
) -> Result<PlannedLanding, PlanRefusal> {
    let arc_length = candidate.arc.length_m();
    let lead = (Point3::from(candidate.entry.translation.vector) - candidate.arc_end).norm();
    let invalid = PlanRefusal::InvalidInput("motion limits must be positive and finite");
    let arc_profile = unit_profile(
        arc_length,
        candidate.arc.radius_m(),
        candidate.turn_rad(),
        &config.arc_limits,
    )
    .ok_or(invalid.clone())?;
    let lead_profile =
        unit_profile(lead, f64::INFINITY, 0.0, &config.approach_limits).ok_or(invalid)?;
    let mut waypoints = Vec::new();
    let mut t0 = 0.0;
    waypoints.push(Waypoint {
        time_from_start_s: 0.0,
        robot_base_from_probe_tip: pose_from_isometry(&candidate.arc_pose(0.0)),
    });
    for (profile, is_arc) in [(arc_profile, true), (lead_profile, false)] {
        let duration = profile.duration_s();
        if duration <= 0.0 {
            continue;
        }
        let n = (duration / config.waypoint_period_s).ceil().max(1.0) as usize;
        if waypoints.len() + n > config.max_waypoints {
            return Err(PlanRefusal::TooLong {
                detail: format!("more than {} waypoints", config.max_waypoints),
            });
        }
        for i in 1..=n {
            let t = duration * i as f64 / n as f64;
            let f = profile.position_at(t);
            let pose = if is_arc {
                candidate.arc_pose(f)
            } else {
                candidate.approach_pose(f)
            };
            waypoints.push(Waypoint {
                time_from_start_s: t0 + t,
                robot_base_from_probe_tip: pose_from_isometry(&pose),
            });
        }
        t0 += duration;
    }
    if waypoints.len() < 2 {
        // Already at the entry pose: a single waypoint cannot time anything; hold there.
        waypoints.push(Waypoint {
            time_from_start_s: config.waypoint_period_s,
            robot_base_from_probe_tip: pose_from_isometry(&candidate.entry),
        });
        t0 = config.waypoint_period_s;
    }
    if t0 > config.max_duration_s {
        return Err(PlanRefusal::TooLong {
            detail: format!("{t0:.1} s, longer than {:.1} s", config.max_duration_s),
        });
    }
    // The last waypoint is the entry pose exactly (the ambulance checks it against the goal).
    if let Some(last) = waypoints.last_mut() {
        last.robot_base_from_probe_tip = pose_from_isometry(&candidate.entry);
    }
    let plan = Plan {
        plan_id,
        label: label.to_owned(),
        waypoints,
        robot_base_from_goal: pose_from_isometry(&landing.robot_base_from_goal),
        contact_force_n: config.contact_force_n,
        max_speed_m_per_s: config.arc_limits.speed_m_per_s,
        scan: Vec::new(),
        force_band_n: config.force_band_n,
    };
    let min_clearance_m = min_plan_clearance_m(
        &plan,
        obstacles,
        &config.probe,
        config.check_step_m,
        CLEARANCE_CAP_M,
    );
    let hash = PlanHash::of(&plan).map_err(|e| PlanRefusal::Hash(e.to_string()))?;
    let summary = PlanSummary {
        length_m: arc_length + lead,
        duration_s: t0,
        min_clearance_m,
        middle_m: candidate.middle,
        radius_m: candidate.arc.radius_m(),
        waypoints: plan.waypoints.len(),
        hash,
    };
    Ok(PlannedLanding {
        plan,
        summary,
        landing: *landing,
    })
}

fn check_config(config: &PlannerConfig) -> Result<(), PlanRefusal> {
    let positive = |v: f64| v.is_finite() && v > 0.0;
    let limits_ok = |l: &MotionLimits| {
        positive(l.speed_m_per_s)
            && positive(l.accel_m_per_s2)
            && positive(l.angular_speed_rad_per_s)
            && positive(l.angular_accel_rad_per_s2)
    };
    let ok = config.margin_m.is_finite()
        && config.margin_m >= 0.0
        && config.surface_motion_m.is_finite()
        && config.surface_motion_m >= 0.0
        && config.probe.is_valid()
        && limits_ok(&config.arc_limits)
        && limits_ok(&config.approach_limits)
        && config.approach_lead_m.is_finite()
        && config.approach_lead_m >= 0.0
        && positive(config.check_step_m)
        && positive(config.check_step_rad)
        && config.waypoint_period_s.is_finite()
        && config.waypoint_period_s >= 0.01
        && config.middle_step_m.is_finite()
        && config.middle_step_m >= 0.001
        && config.middle_min_rise_m.is_finite()
        && config.middle_max_z_m.is_finite()
        && !config.middle_fractions.is_empty()
        && config
            .middle_fractions
            .iter()
            .all(|f| (0.0..=1.0).contains(f))
        && config.min_entry_clearance_m.is_finite()
        && config.min_entry_clearance_m >= 0.005
        && config.contact_force_n.is_finite()
        && config.contact_force_n >= 0.0
        && config.force_band_n.is_finite()
        && config.force_band_n >= 0.0
        && positive(config.max_duration_s)
        && config.max_waypoints >= 2;
    if ok {
        Ok(())
    } else {
        Err(PlanRefusal::InvalidInput(
            "planner configuration out of range",
        ))
    }
}
