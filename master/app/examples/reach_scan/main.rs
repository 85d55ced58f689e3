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

mod home;
mod scan;
mod scene;
mod walk;

use home::*;
use scan::*;
use scene::*;
use walk::*;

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
