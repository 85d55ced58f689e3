//! Reach along the planner's path: the warm-started inverse kinematics walk, the press,
//! the multi-start check, and how a target came out.

use super::*;

/// `IkReach`: each solve seeded with the last accepted one.
pub(crate) struct Walker<'a> {
    pub(crate) arm: &'a Arm,
    pub(crate) q: [f64; JOINTS],
}

impl Walker<'_> {
    pub(crate) fn reaches(&mut self, pose: &Isometry3<f64>) -> bool {
        match self.arm.solve_probe_tip(pose, &self.q) {
            Ok(solution) if self.arm.near_limit(&solution.q).is_none() => {
                self.q = solution.q;
                true
            }
            _ => false,
        }
    }
}

/// The pose `distance_m` along the probe axis (positive: into the patient).
pub(crate) fn along_axis(goal: &Isometry3<f64>, distance_m: f64) -> Isometry3<f64> {
    let mut pose = *goal;
    pose.translation.vector += goal.rotation * Vector3::z() * distance_m;
    pose
}

/// Walks from `home_q` (probe at `start`) along the arc and the approach to the entry
/// `entry_m` out, then to the goal. The goal's joints, or `None` if a step fails.
pub(crate) fn walk(
    arm: &Arm,
    home_q: &[f64; JOINTS],
    start: &Isometry3<f64>,
    goal: &Isometry3<f64>,
    entry_m: f64,
    lead_m: f64,
) -> Option<[f64; JOINTS]> {
    let entry = along_axis(goal, -entry_m);
    let arc_end = Point3::from(along_axis(goal, -entry_m - lead_m).translation.vector);
    let start_point = Point3::from(start.translation.vector);
    let mut middle = nalgebra::center(&start_point, &arc_end);
    middle.z = start_point.z.max(arc_end.z);
    let arc = ArcPath::through(start_point, middle, arc_end);
    let turn = (start.rotation.inverse() * entry.rotation).axis_angle();
    let rotation_at = |f: f64| match turn {
        Some((axis, angle)) => start.rotation * UnitQuaternion::from_axis_angle(&axis, angle * f),
        None => start.rotation,
    };
    let mut walker = Walker { arm, q: *home_q };
    let length = arc.length_m();
    let steps = (length / REACH_STEP_M)
        .max(turn.map_or(0.0, |(_, a)| a) / REACH_STEP_RAD)
        .ceil()
        .max(1.0) as usize;
    for i in 0..=steps {
        let f = i as f64 / steps as f64;
        let pose = Isometry3::from_parts(
            Translation3::from(arc.point_at(length * f).coords),
            rotation_at(f),
        );
        if !walker.reaches(&pose) {
            return None;
        }
    }
    let lead_steps = (lead_m / REACH_STEP_M).ceil().max(1.0) as usize;
    for i in 1..=lead_steps {
        let f = i as f64 / lead_steps as f64;
        if !walker.reaches(&along_axis(goal, -entry_m - lead_m * (1.0 - f))) {
            return None;
        }
    }
    walker.reaches(goal).then_some(walker.q)
}

/// Whether the press `depth_m` past the goal is reached from the goal's joints.
pub(crate) fn presses(
    arm: &Arm,
    goal_q: &[f64; JOINTS],
    goal: &Isometry3<f64>,
    depth_m: f64,
) -> bool {
    Walker { arm, q: *goal_q }.reaches(&along_axis(goal, depth_m))
}

/// How a target came out at one placement.
#[derive(Clone, Copy, PartialEq)]
pub(crate) enum Outcome {
    /// Reached from home along the path; whether the 25 mm press is too; goal joints.
    Path {
        press_ambulance: bool,
        q: [f64; JOINTS],
    },
    /// Reached from some other seed, not from home.
    Seed,
    /// Goal solutions exist but each has this joint near its limit (or its entry or press
    /// fails: joint 7).
    Limit(usize),
    /// No seed reaches the goal; `far`: the wrist centre would be beyond the arm's reach
    /// from the shoulder (else the joint limits or the orientation stop it).
    Out { far: bool },
    /// No in-plane rotation gives a probe orientation (normal along the body's left).
    NoRotation,
    /// Reached, but a link of the arm (base column aside) is inside the bed.
    Bed,
    /// The target has no truth on this body.
    NoTruth,
}

impl Outcome {
    pub(crate) fn code(&self) -> String {
        match self {
            Outcome::Path {
                press_ambulance: true,
                ..
            } => "ok".into(),
            Outcome::Path { .. } => "ok8".into(),
            Outcome::Seed => "seed".into(),
            Outcome::Limit(7) => "ent".into(),
            Outcome::Limit(j) => format!("A{}", j + 1),
            Outcome::Out { far: true } => "far".into(),
            Outcome::Out { far: false } => "lim".into(),
            Outcome::NoRotation => "rot".into(),
            Outcome::Bed => "bed".into(),
            Outcome::NoTruth => "-".into(),
        }
    }
}

/// xorshift64*: deterministic seeds.
pub(crate) struct XorShift(pub(crate) u64);

impl XorShift {
    pub(crate) fn symmetric(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let unit = (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64;
        2.0 * unit - 1.0
    }
}

/// The goal poses of a target at each in-plane rotation, robot base frame.
pub(crate) fn goals(
    target: &Target<'_>,
    robot_base_from_bed: &Isometry3<f64>,
) -> Vec<Isometry3<f64>> {
    let body = BodyFrame::from_bed(robot_base_from_bed);
    let point = robot_base_from_bed * target.point_in_bed;
    let inward = -(robot_base_from_bed * target.outward_in_bed);
    IN_PLANE_TRIES_DEG
        .iter()
        .filter_map(|deg| {
            let orientation = orientation_for(target.landmark, deg.to_radians());
            let rotation = probe_rotation(&inward, &body, &orientation).ok()?;
            Some(Isometry3::from_parts(
                Translation3::from(point.coords),
                rotation,
            ))
        })
        .collect()
}

pub(crate) fn evaluate(
    arm: &Arm,
    home_q: &[f64; JOINTS],
    target: &Target<'_>,
    robot_base_from_bed: &Isometry3<f64>,
    seeds: &[[f64; JOINTS]],
) -> Outcome {
    let start = arm.robot_base_from_probe_tip(home_q);
    let goals = goals(target, robot_base_from_bed);
    if goals.is_empty() {
        return Outcome::NoRotation;
    }
    let mut found = None;
    'search: for goal in &goals {
        for entry_m in ENTRY_M {
            for lead_m in LEAD_M {
                let Some(q) = walk(arm, home_q, &start, goal, entry_m, lead_m) else {
                    continue;
                };
                if !presses(arm, &q, goal, PRESS_M) {
                    continue;
                }
                let press_ambulance = presses(arm, &q, goal, PRESS_AMBULANCE_M);
                if found.is_none() || press_ambulance {
                    found = Some(Outcome::Path { press_ambulance, q });
                }
                if press_ambulance {
                    break 'search;
                }
            }
        }
    }
    if let Some(outcome) = found {
        return outcome;
    }
    // Multi-start straight at the goal: seed-dependent, or the goal itself?
    let mut limit_counts = [0usize; JOINTS + 1];
    for goal in &goals {
        for seed in seeds {
            let Ok(solution) = arm.solve_probe_tip(goal, seed) else {
                continue;
            };
            if let Some((joint, _)) = arm.near_limit(&solution.q) {
                limit_counts[joint] += 1;
                continue;
            }
            let mut from_goal = Walker { arm, q: solution.q };
            let entry = ENTRY_M.iter().any(|&e| {
                from_goal.q = solution.q;
                from_goal.reaches(&along_axis(goal, -e))
            });
            if entry && presses(arm, &solution.q, goal, PRESS_M) {
                return Outcome::Seed;
            }
            limit_counts[JOINTS] += 1;
        }
    }
    if let Some(j) = (0..=JOINTS).max_by_key(|&j| limit_counts[j])
        && limit_counts[j] > 0
    {
        return Outcome::Limit(j);
    }
    // Inside the data-sheet limits but not their 5 degree band: which joint needs the band?
    let bare = Arm {
        joint_margin_rad: 0.0,
        ..*arm
    };
    for goal in &goals {
        for seed in seeds {
            let near = bare
                .solve_probe_tip(goal, seed)
                .ok()
                .and_then(|solution| arm.near_limit(&solution.q));
            if let Some((joint, _)) = near {
                return Outcome::Limit(joint);
            }
        }
    }
    let shoulder = Point3::new(0.0, 0.0, D_BS_M);
    let wrist_reach_m = goals
        .iter()
        .map(|goal| {
            let wrist = along_axis(goal, -(PROBE_TIP_OFFSET_M + D_WF_M))
                .translation
                .vector;
            (Point3::from(wrist) - shoulder).norm()
        })
        .fold(f64::INFINITY, f64::min);
    Outcome::Out {
        far: wrist_reach_m > D_SE_M + D_EW_M,
    }
}
