//! Where should the simulated ambulance's arm stand? For candidate robot base placements
//! beside the bed, at its head end and diagonal near a shoulder, at heights from 0.1 m
//! below to 0.3 m above the bed top, this counts which of the 13 exam targets the iiwa 7
//! reaches on the default patient and a few bodies of other sizes (prints figures, asserts
//! nothing).
//!
//! A target is each landmark of the shipped model evaluated on the simulator's true mesh
//! (its point, and the skin normal at the probe face's scale, as the exam's truth takes
//! them). Reached means what the console's planner with `IkReach` accepts, minus the
//! obstacle check: from the home pose, the inverse kinematics warm-started step by step
//! along an arc (2 cm / 0.1 rad steps, the middle point over the chord at the higher
//! end's height) to the entry pose 50 mm out along the normal (down to 20 mm), then the
//! goal (probe tip on the skin, probe z along the inward normal, each in-plane rotation of
//! `IN_PLANE_TRIES_DEG`) and the press past it, no joint within the 5 degree margin of its
//! limit at any step. The press is 8 mm (`R8`); `R25` counts the ambulance's current
//! `max_depth_past_goal_m` (25 mm). A target missed that way is tried again from 24 other
//! seeds straight at the goal (`seed`: reachable, but not from home along the path);
//! otherwise the reason is the goal itself (`limit` near a joint limit at every seed, or
//! `out` of reach).
//!
//! Home for a placement is solved, not copied: the probe tip 0.35 m above the bed centre
//! pointing down (or, where that is out of reach, 0.55 m in front of the base towards the
//! bed centre), its array along the patient's left where the arm allows (see
//! `solve_home`), and the probe mounted on the flange as the simulator mounts it there
//! (turned half a turn on the patient's right, `probe_tool_for`). The arm at home is also
//! checked against the cameras: the share of the torso's skin points whose sight line to a
//! camera passes within a link's radius.
//!
//! `cargo run -p teleecho-master --example reach_scan [-- --bodies N]` (about 2 minutes on
//! two cores in the dev profile, which optimises the kinematics crates).
#![allow(
    clippy::print_stdout,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    missing_docs,
    reason = "a measurement binary: it prints and stops on a broken set-up"
)]

use std::f64::consts::PI;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use teleecho_body::{BodyMesh, BodyParams, original_vertex_indices, synthesize};
use teleecho_master_core::plan::{
    ArcPath, BodyFrame, IN_PLANE_TRIES_DEG, orientation_for, probe_rotation,
};
use teleecho_master_core::shape::{ModelLandmark, shipped_model};
use teleecho_robot_model::iiwa::{D_BS_M, D_EW_M, D_SE_M, D_WF_M, JOINT_LIMITS_RAD};
use teleecho_robot_model::probe::PROBE_TIP_OFFSET_M;
use teleecho_robot_model::{Arm, JOINTS};
use teleecho_slave_sim::camera::arm_geometry::LINK_RADIUS_M;
use teleecho_slave_sim::camera::link_points_in_robot_base;
use teleecho_slave_sim::camera::rig::DEFAULT_EYES_IN_BED;
use teleecho_slave_sim::robot::{HOME_RAD, default_bed_from_robot_base, probe_tool_for};

/// Entry pose distances tried, out along the normal, metres: 50 mm down to 20 mm.
const ENTRY_M: [f64; 7] = [0.05, 0.045, 0.04, 0.035, 0.03, 0.025, 0.02];
/// Straight approach lengths before the entry pose, metres (the planner's 30, 15, 0 mm).
const LEAD_M: [f64; 3] = [0.03, 0.015, 0.0];
/// Press past the goal the scan requires, metres.
const PRESS_M: f64 = 0.008;
/// The ambulance's `max_depth_past_goal_m` today, metres (counted apart).
const PRESS_AMBULANCE_M: f64 = 0.025;
/// The planner's reach query spacing along a path.
const REACH_STEP_M: f64 = 0.02;
const REACH_STEP_RAD: f64 = 0.1;
/// Home: the probe tip this high above the bed centre, metres.
const HOME_HEIGHT_M: f64 = 0.35;
/// Fallback home: this far in front of the base, horizontally, metres.
const HOME_REACH_M: f64 = 0.55;
/// Radius of the true normal's patch (half the probe face), metres.
const NORMAL_RADIUS_M: f64 = 0.02;
/// Seeds of the multi-start check.
const SEEDS: usize = 24;
/// The bed: half its width (bed x) and length (bed y) and its thickness, metres.
const BED_HALF_WIDTH_M: f64 = 0.45;
const BED_HALF_LENGTH_M: f64 = 1.0;
const BED_THICKNESS_M: f64 = 0.5;
/// Where the placements face: the torso centre on the bed's centre line (bed frame).
const FACE_AT: [f64; 2] = [0.0, 0.2];

/// One candidate robot base placement.
#[derive(Clone)]
struct Placement {
    label: String,
    bed_from_robot_base: Isometry3<f64>,
}

impl Placement {
    /// At `(x, y, z)` in the bed frame, its x axis facing [`FACE_AT`].
    fn facing(kind: &str, x: f64, y: f64, z: f64) -> Placement {
        let yaw = (FACE_AT[1] - y).atan2(FACE_AT[0] - x);
        Placement {
            label: format!(
                "{kind} ({x:+.2},{y:+.2},{z:+.2}) yaw {:+4.0}",
                yaw.to_degrees()
            ),
            bed_from_robot_base: Isometry3::from_parts(
                Translation3::new(x, y, z),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
            ),
        }
    }
}

/// The candidates: the current placement first, then beside the bed (both sides), at the
/// head end and diagonal near a shoulder.
fn placements() -> Vec<Placement> {
    let current = default_bed_from_robot_base();
    let (t, yaw) = (
        current.translation.vector,
        current.rotation.euler_angles().2,
    );
    let mut out = vec![Placement {
        label: format!(
            "CURRENT ({:+.2},{:+.2},{:+.2}) yaw {:+4.0}",
            t.x,
            t.y,
            t.z,
            yaw.to_degrees()
        ),
        bed_from_robot_base: current,
    }];
    let heights = [-0.1, 0.0, 0.1, 0.2, 0.3];
    for side in [1.0, -1.0] {
        let kind = if side > 0.0 { "left " } else { "right" };
        for x in [0.45, 0.55, 0.65, 0.75] {
            for y in [-0.3, -0.15, 0.0, 0.15, 0.3, 0.45] {
                for z in heights {
                    out.push(Placement::facing(kind, side * x, y, z));
                }
            }
        }
    }
    // Lower than the heights above: does a lower cart help the near flank?
    for x in [0.55, 0.75] {
        for y in [0.0, 0.3] {
            for z in [-0.3, -0.2] {
                out.push(Placement::facing("low  ", x, y, z));
            }
        }
    }
    for (x, y) in [(0.0, 1.05), (0.0, 1.2), (0.3, 1.05), (-0.3, 1.05)] {
        for z in heights {
            out.push(Placement::facing("head ", x, y, z));
        }
    }
    for (x, y) in [(0.5, 0.7), (0.6, 0.9), (-0.5, 0.7), (-0.6, 0.9)] {
        for z in heights {
            out.push(Placement::facing("diag ", x, y, z));
        }
    }
    out
}

/// The bodies: the default patient and four of other sizes.
fn bodies() -> Vec<(&'static str, BodyMesh)> {
    let p = |gender, age, muscle, weight, height| BodyParams {
        gender,
        age,
        muscle,
        weight,
        height,
        proportions: 0.5,
    };
    [
        ("default", BodyParams::default()),
        ("small woman", p(0.0, 0.5, 0.3, 0.3, 0.1)),
        ("large man", p(1.0, 0.6, 0.6, 0.9, 0.8)),
        ("tall thin man", p(1.0, 0.4, 0.5, 0.2, 1.0)),
        ("heavy short woman", p(0.0, 0.7, 0.3, 1.0, 0.3)),
    ]
    .into_iter()
    .map(|(name, params)| (name, synthesize(&params).unwrap()))
    .collect()
}

/// A target on a body: its landmark, true point and outward unit normal, bed frame.
struct Target<'a> {
    landmark: &'a ModelLandmark,
    point_in_bed: Point3<f64>,
    outward_in_bed: Vector3<f64>,
}

fn targets<'a>(landmarks: &'a [ModelLandmark], body: &BodyMesh) -> Vec<Option<Target<'a>>> {
    landmarks
        .iter()
        .map(|landmark| {
            let point_in_bed = landmark.position_on_original_mesh(&body.vertices_m).ok()?;
            let [a, b, c] = landmark
                .triangle_original
                .map(|i| body.vertices_m[i as usize]);
            let reference = (b - a).cross(&(c - a));
            let outward_in_bed =
                body.outward_normal_near(&point_in_bed, &reference, NORMAL_RADIUS_M)?;
            Some(Target {
                landmark,
                point_in_bed,
                outward_in_bed,
            })
        })
        .collect()
}

/// `IkReach`: each solve seeded with the last accepted one.
struct Walker<'a> {
    arm: &'a Arm,
    q: [f64; JOINTS],
}

impl Walker<'_> {
    fn reaches(&mut self, pose: &Isometry3<f64>) -> bool {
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
fn along_axis(goal: &Isometry3<f64>, distance_m: f64) -> Isometry3<f64> {
    let mut pose = *goal;
    pose.translation.vector += goal.rotation * Vector3::z() * distance_m;
    pose
}

/// Walks from `home_q` (probe at `start`) along the arc and the approach to the entry
/// `entry_m` out, then to the goal. The goal's joints, or `None` if a step fails.
fn walk(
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
fn presses(arm: &Arm, goal_q: &[f64; JOINTS], goal: &Isometry3<f64>, depth_m: f64) -> bool {
    Walker { arm, q: *goal_q }.reaches(&along_axis(goal, depth_m))
}

/// How a target came out at one placement.
#[derive(Clone, Copy, PartialEq)]
enum Outcome {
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
    fn code(&self) -> String {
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
struct XorShift(u64);

impl XorShift {
    fn symmetric(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let unit = (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64;
        2.0 * unit - 1.0
    }
}

/// The goal poses of a target at each in-plane rotation, robot base frame.
fn goals(target: &Target<'_>, robot_base_from_bed: &Isometry3<f64>) -> Vec<Isometry3<f64>> {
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

fn evaluate(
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

/// Degrees left to each joint's limit.
fn margins_deg(q: &[f64; JOINTS]) -> [f64; JOINTS] {
    std::array::from_fn(|j| (JOINT_LIMITS_RAD[j] - q[j].abs()).to_degrees())
}

/// The home pose for a placement: which home, its joints, or `None` if none is valid.
///
/// The probe points down with its array along the patient's left (bed +x), the protocol's
/// default in-plane orientation (`ProbeOrientation::Across`), so a landing starts without
/// a half turn about the probe axis, which would sweep joint 7 towards its ±175° stop; only
/// where no such home is valid is the array turned the other way. Each is solved from
/// seeds in the arm's usual elbow-up shape and its mirror through the base axis (joint 1
/// turned half a turn, joints 2, 4 and 6 negated), keeping the one with the widest least
/// joint margin.
fn solve_home(
    arm: &Arm,
    robot_base_from_bed: &Isometry3<f64>,
) -> Option<(&'static str, [f64; JOINTS])> {
    let over_centre = robot_base_from_bed * Point3::new(0.0, 0.0, HOME_HEIGHT_M);
    let towards = Vector3::new(over_centre.x, over_centre.y, 0.0)
        .try_normalize(1e-9)
        .unwrap_or(Vector3::x());
    let in_front = Point3::from(towards * HOME_REACH_M + Vector3::z() * over_centre.z);
    let patients_left = robot_base_from_bed.rotation * Vector3::x();
    let wrap = |a: f64| (a + PI).rem_euclid(2.0 * PI) - PI;
    for (which, point) in [("centre", over_centre), ("front ", in_front)] {
        let a1 = point.y.atan2(point.x);
        let flips = [0.0, PI].map(|flip| {
            // Probe z down, probe x along `towards` (or against it).
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a1 + flip)
                * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI)
        });
        let (along_left, against_left): (Vec<_>, Vec<_>) = flips
            .into_iter()
            .partition(|rotation| (rotation * Vector3::x()).dot(&patients_left) >= 0.0);
        for rotations in [along_left, against_left] {
            let mut best: Option<([f64; JOINTS], f64)> = None;
            for rotation in rotations {
                let pose = Isometry3::from_parts(Translation3::from(point.coords), rotation);
                for [q2, q4, q6] in [
                    [HOME_RAD[1], HOME_RAD[3], HOME_RAD[5]],
                    [0.475, -1.506, 1.161],
                    [0.8, -1.2, 1.0],
                ] {
                    for seed in [
                        [a1, q2, 0.0, q4, 0.0, q6, 0.0],
                        [wrap(a1 + PI), -q2, 0.0, -q4, 0.0, -q6, 0.0],
                    ] {
                        let Ok(solution) = arm.solve_probe_tip(&pose, &seed) else {
                            continue;
                        };
                        if arm.near_limit(&solution.q).is_some() {
                            continue;
                        }
                        let least = margins_deg(&solution.q)
                            .into_iter()
                            .fold(f64::INFINITY, f64::min);
                        if best.is_none_or(|(_, b)| least > b) {
                            best = Some((solution.q, least));
                        }
                    }
                }
            }
            if let Some((q, _)) = best {
                return Some((which, q));
            }
        }
    }
    None
}

/// The closest distance between segments `p0-p1` and `q0-q1`.
fn segment_distance(p0: &Point3<f64>, p1: &Point3<f64>, q0: &Point3<f64>, q1: &Point3<f64>) -> f64 {
    let (d1, d2, r) = (p1 - p0, q1 - q0, p0 - q0);
    let (a, e, f) = (d1.dot(&d1), d2.dot(&d2), d2.dot(&r));
    let (c, b) = (d1.dot(&r), d1.dot(&d2));
    let denom = a * e - b * b;
    let mut s = if denom > 1e-12 {
        ((b * f - c * e) / denom).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let mut t = if e > 1e-12 { (b * s + f) / e } else { 0.0 };
    if t < 0.0 {
        t = 0.0;
        s = if a > 1e-12 {
            (-c / a).clamp(0.0, 1.0)
        } else {
            0.0
        };
    } else if t > 1.0 {
        t = 1.0;
        s = if a > 1e-12 {
            ((b - c) / a).clamp(0.0, 1.0)
        } else {
            0.0
        };
    }
    ((p0 + d1 * s) - (q0 + d2 * t)).norm()
}

/// Shares of `skin_in_bed` the arm at `q` hides from camera 0, camera 1 and both.
fn hidden_shares(
    q: &[f64; JOINTS],
    bed_from_robot_base: &Isometry3<f64>,
    skin_in_bed: &[Point3<f64>],
) -> [f64; 3] {
    let links = link_points_in_robot_base(q).map(|p| bed_from_robot_base * p);
    let hidden_from = |eye: &Point3<f64>, point: &Point3<f64>| {
        links
            .windows(2)
            .any(|w| segment_distance(eye, point, &w[0], &w[1]) < LINK_RADIUS_M)
    };
    let eyes = DEFAULT_EYES_IN_BED.map(Point3::from);
    let mut counts = [0usize; 3];
    for point in skin_in_bed {
        let h = [hidden_from(&eyes[0], point), hidden_from(&eyes[1], point)];
        counts[0] += usize::from(h[0]);
        counts[1] += usize::from(h[1]);
        counts[2] += usize::from(h[0] && h[1]);
    }
    counts.map(|c| c as f64 / skin_in_bed.len().max(1) as f64)
}

/// Whether a link of the arm at `q` (shoulder to flange, as capsules of the links' radius)
/// reaches into the bed.
fn hits_bed(q: &[f64; JOINTS], bed_from_robot_base: &Isometry3<f64>) -> bool {
    let links = link_points_in_robot_base(q).map(|p| bed_from_robot_base * p);
    let half = Vector3::new(BED_HALF_WIDTH_M, BED_HALF_LENGTH_M, BED_THICKNESS_M / 2.0);
    let centre = Vector3::new(0.0, 0.0, -BED_THICKNESS_M / 2.0);
    links.windows(2).skip(1).any(|w| {
        (0..=20).any(|k| {
            let p = w[0] + (w[1] - w[0]) * (f64::from(k) / 20.0);
            let d = p.coords - centre;
            let outside = Vector3::new(
                (d.x.abs() - half.x).max(0.0),
                (d.y.abs() - half.y).max(0.0),
                (d.z.abs() - half.z).max(0.0),
            );
            outside.norm() < LINK_RADIUS_M
        })
    })
}

/// Everything measured at one placement.
struct Row {
    index: usize,
    home: Option<(&'static str, [f64; JOINTS])>,
    /// Per body, per target.
    outcomes: Vec<Vec<Outcome>>,
    hidden: [f64; 3],
    bed_hits: usize,
}

impl Row {
    fn count(&self, pred: impl Fn(&Outcome) -> bool) -> usize {
        self.outcomes.iter().flatten().filter(|o| pred(o)).count()
    }

    fn reached(&self) -> usize {
        self.count(|o| matches!(o, Outcome::Path { .. }))
    }

    fn per_target(&self, target: usize) -> usize {
        self.outcomes
            .iter()
            .filter(|b| matches!(b[target], Outcome::Path { .. }))
            .count()
    }

    /// Least margin of joint `j` over the reached goals, degrees.
    fn least_margin_deg(&self, j: usize) -> f64 {
        self.outcomes
            .iter()
            .flatten()
            .filter_map(|o| match o {
                Outcome::Path { q, .. } => Some(margins_deg(q)[j]),
                _ => None,
            })
            .fold(f64::NAN, f64::min)
    }
}

fn scan(
    index: usize,
    placement: &Placement,
    arm: &Arm,
    bodies: &[Vec<Option<Target<'_>>>],
    skin_in_bed: &[Point3<f64>],
) -> Row {
    let robot_base_from_bed = placement.bed_from_robot_base.inverse();
    let arm = &Arm {
        flange_from_probe_tip: probe_tool_for(&placement.bed_from_robot_base),
        ..*arm
    };
    let home = solve_home(arm, &robot_base_from_bed);
    let Some((_, home_q)) = home else {
        return Row {
            index,
            home,
            outcomes: Vec::new(),
            hidden: [f64::NAN; 3],
            bed_hits: 0,
        };
    };
    let mut rng = XorShift(0x9E37_79B9_7F4A_7C15 ^ index as u64);
    let soft = arm.soft_limits_rad();
    let mut seeds = vec![home_q];
    seeds.extend((1..SEEDS).map(|_| std::array::from_fn(|j| 0.9 * soft[j] * rng.symmetric())));
    let outcomes: Vec<Vec<Outcome>> = bodies
        .iter()
        .map(|targets| {
            targets
                .iter()
                .map(|t| match t {
                    Some(t) => evaluate(arm, &home_q, t, &robot_base_from_bed, &seeds),
                    None => Outcome::NoTruth,
                })
                .collect()
        })
        .collect();
    // A landing with a link in the bed is no landing.
    let outcomes: Vec<Vec<Outcome>> = outcomes
        .into_iter()
        .map(|body| {
            body.into_iter()
                .map(|o| match o {
                    Outcome::Path { q, .. } if hits_bed(&q, &placement.bed_from_robot_base) => {
                        Outcome::Bed
                    }
                    other => other,
                })
                .collect()
        })
        .collect();
    let bed_hits = outcomes
        .iter()
        .flatten()
        .filter(|o| **o == Outcome::Bed)
        .count();
    Row {
        index,
        home,
        outcomes,
        hidden: hidden_shares(&home_q, &placement.bed_from_robot_base, skin_in_bed),
        bed_hits,
    }
}

fn fmt_q(q: &[f64; JOINTS]) -> String {
    let parts: Vec<String> = q.iter().map(|v| format!("{v:.3}")).collect();
    format!("[{}]", parts.join(", "))
}

fn main() {
    let body_limit = std::env::args()
        .skip_while(|a| a != "--bodies")
        .nth(1)
        .and_then(|n| n.parse::<usize>().ok())
        .unwrap_or(usize::MAX);
    let torso = shipped_model().unwrap();
    let originals = original_vertex_indices().unwrap();
    assert!(
        originals.iter().enumerate().all(|(k, &o)| o as usize == k),
        "body vertices are not MakeHuman's original numbering: the truth needs it"
    );
    let arm = Arm::default();
    let bodies: Vec<_> = bodies().into_iter().take(body_limit).collect();
    let targets: Vec<Vec<Option<Target<'_>>>> = bodies
        .iter()
        .map(|(_, body)| targets(&torso.landmarks, body))
        .collect();
    // The default body's front and flanks within the cameras' region of interest.
    let skin_in_bed: Vec<Point3<f64>> = bodies[0]
        .1
        .vertices_m
        .iter()
        .step_by(7)
        .filter(|p| p.x.abs() < 0.4 && (-0.25..0.75).contains(&p.y) && p.z > 0.05)
        .copied()
        .collect();
    let placements = placements();
    println!(
        "{} placements, {} bodies ({}), {} targets, {} skin points for the cameras",
        placements.len(),
        bodies.len(),
        bodies
            .iter()
            .map(|(n, _)| *n)
            .collect::<Vec<_>>()
            .join(", "),
        torso.landmarks.len(),
        skin_in_bed.len()
    );
    // Sanity: the current home re-solved against HOME_RAD.
    let current = default_bed_from_robot_base().inverse();
    let mounted = Arm {
        flange_from_probe_tip: probe_tool_for(&default_bed_from_robot_base()),
        ..arm
    };
    if let Some((which, q)) = solve_home(&mounted, &current) {
        println!(
            "current home re-solved ({which}): {} (HOME_RAD {})",
            fmt_q(&q),
            fmt_q(&HOME_RAD)
        );
    }
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut rows: Vec<Row> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                let (placements, targets, skin, arm) = (&placements, &targets, &skin_in_bed, &arm);
                std::thread::Builder::new()
                    .name(format!("reach-scan-{t}"))
                    .spawn_scoped(scope, move || {
                        (t..placements.len())
                            .step_by(threads)
                            .map(|i| scan(i, &placements[i], arm, targets, skin))
                            .collect::<Vec<_>>()
                    })
                    .unwrap()
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap())
            .collect()
    });
    rows.sort_by_key(|r| r.index);
    let possible = bodies.len() * torso.landmarks.len();
    println!(
        "\n{:<38} {:>6} {:>4} {:>4} {:>4} {:>5} {:>5} {:>5} {:>14}  home    per target     home joints (rad)",
        "placement (bed x,y,z m)",
        "R8",
        "R25",
        "seed",
        "bed",
        "A2°",
        "A4°",
        "A6°",
        "hid% c0/c1/both"
    );
    for row in &rows {
        print_row(row, &placements[row.index], possible);
    }
    // The best, and the current one, per target.
    let mut ranked: Vec<&Row> = rows.iter().filter(|r| r.home.is_some()).collect();
    ranked.sort_by(|a, b| {
        b.reached()
            .cmp(&a.reached())
            .then(a.bed_hits.cmp(&b.bed_hits))
            .then(a.hidden[2].total_cmp(&b.hidden[2]))
    });
    println!("\ntargets reached from home (of {} bodies):", bodies.len());
    let names: Vec<String> = torso.landmarks.iter().map(|l| short(&l.name)).collect();
    println!(
        "{:<38} {}  R8",
        "placement",
        names.iter().map(|n| format!("{n:>5}")).collect::<String>()
    );
    let current_row = &rows[0];
    for row in ranked
        .iter()
        .take(10)
        .copied()
        .chain(std::iter::once(current_row))
    {
        let counts: String = (0..names.len())
            .map(|t| format!("{:>5}", row.per_target(t)))
            .collect();
        println!(
            "{:<38} {counts}  {}",
            placements[row.index].label,
            row.reached()
        );
    }
    for row in ranked
        .iter()
        .take(5)
        .copied()
        .chain(std::iter::once(current_row))
    {
        println!("\n{}:", placements[row.index].label);
        if let Some((which, q)) = row.home {
            println!("  home ({which}) {}", fmt_q(&q));
        }
        for ((name, _), outcomes) in bodies.iter().zip(&row.outcomes) {
            let codes: String = outcomes
                .iter()
                .map(|o| format!("{:>5}", o.code()))
                .collect();
            println!("  {name:<18} {codes}");
        }
    }
    println!(
        "\ncolumns: {}",
        torso
            .landmarks
            .iter()
            .map(|l| format!("{}={}", short(&l.name), l.name))
            .collect::<Vec<_>>()
            .join(" ")
    );
    println!(
        "codes: ok = reached from home along the path with the 25 mm press, ok8 = with the 8 mm press only, seed = only from another seed, A<n> = the goal needs joint n inside its 5 degree band, ent = goal solutions exist but entry or press fails, far = wrist centre beyond the arm's reach, lim = within reach but beyond the joint limits, rot = no probe orientation, bed = reached but a link is in the bed"
    );
}

fn print_row(row: &Row, placement: &Placement, possible: usize) {
    let Some((which, home_q)) = &row.home else {
        println!("{:<38} no valid home", placement.label);
        return;
    };
    println!(
        "{:<38} {:>3}/{:<2} {:>4} {:>4} {:>4} {:>5.0} {:>5.0} {:>5.0} {:>14}  {which}  {}  {}",
        placement.label,
        row.reached(),
        possible,
        row.count(|o| matches!(
            o,
            Outcome::Path {
                press_ambulance: true,
                ..
            }
        )),
        row.count(|o| matches!(o, Outcome::Seed)),
        row.bed_hits,
        row.least_margin_deg(1),
        row.least_margin_deg(3),
        row.least_margin_deg(5),
        format!(
            "{:.0}/{:.0}/{:.0}",
            row.hidden[0] * 100.0,
            row.hidden[1] * 100.0,
            row.hidden[2] * 100.0
        ),
        (0..row.outcomes.first().map_or(0, Vec::len))
            .map(|t| row.per_target(t).to_string())
            .collect::<String>(),
        fmt_q(home_q),
    );
}

/// A five-letter column name for a target.
fn short(name: &str) -> String {
    let s = name
        .replace("fast_", "f")
        .replace("lung_upper_blue_", "ub")
        .replace("lung_lower_blue_", "lb")
        .replace("lung_plaps_", "pl")
        .replace("cardiac_", "c")
        .replace("subxiphoid", "sx")
        .replace("suprapubic", "sp")
        .replace("left", "L")
        .replace("right", "R");
    s.chars().take(5).collect()
}
