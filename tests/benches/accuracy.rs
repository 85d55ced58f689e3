//! Exam-target accuracy on bodies outside the training population (prints figures,
//! asserts nothing): for the default patient and the ten unseen bodies of the fit
//! benchmark, the simulated ambulance's cloud (two Kinects, default noise, breathing off),
//! the shipped model acquired and tracked for the exam's settle frames, then every one of
//! the 13 targets through the exam's own path (`TargetGoal::landmark`, then the landing on
//! the live cloud, the fitted surface filling in skin the cameras do not see) and held against the simulator's truth: the landmark's point on the
//! true skin and the true skin normal at the probe face's scale (20 mm radius).
//!
//! Position error splits into along the true normal (depth: fit and cloud) and across it
//! (where on the body: correspondence); the axis error is also given against the true
//! normal where the probe landed ("there": the patch method's own error, without the
//! skin's curvature between the landing and the target). `--breathing` adds each body's
//! breathing motion at chest and belly over one breath, model against truth; `--oracle`
//! each target's error on the true torso's own projection onto the model (the model's
//! floor); `--profile` the fitted vertices' error along the body per 50 mm band;
//! `TELEECHO_DETAIL=NAME|all` each body's error at one target or all;
//! `TELEECHO_BODIES=validation` the validation bodies instead of the reported ones;
//! `--set NAME=VALUE` a fit option (see `fit_options`).
//!
//! `cargo bench -p teleecho-tests --bench accuracy [-- --breathing]`;
//! `TELEECHO_MODEL=FILE` evaluates that model file instead of the shipped one.
#![allow(
    clippy::print_stdout,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    missing_docs,
    reason = "a benchmark binary: it prints and stops on a broken set-up"
)]

use std::collections::BTreeMap;
use std::sync::Arc;
use teleecho_testkit::bodies::unseen_bodies;
use teleecho_testkit::bodies::validation_bodies;
use teleecho_testkit::rig::Rig;
use teleecho_testkit::stats::correlation;
use teleecho_tests::eval::{
    EvalModel, breathing_points, fit_options, fitted_height, height_above, kabsch,
    surface_distances,
};

use nalgebra::Point3;
use teleecho_body::{BodyMesh, BodyParams, Breathing, original_vertex_indices, synthesize};
use teleecho_master_core::fit::{Fit, Tracker};
use teleecho_master_core::plan::{LandingConfig, SurfaceCloud, TargetGoal};
use teleecho_master_core::shape::{TorsoModel, decode, shipped_model};

/// Frames tracked before the targets are landed (the exam's settle frames).
const SETTLE_FRAMES: usize = 15;
/// Radius of the true normal's patch: half the probe face.
const TRUE_NORMAL_RADIUS_M: f64 = 0.02;

/// One target's errors on one body.
#[derive(Debug, Clone, Copy)]
struct TargetError {
    /// Landing point to true point, metres.
    position_m: f64,
    /// Its component along the true normal, metres (signed: + outside the skin).
    depth_m: f64,
    /// Its component across the true normal, metres.
    across_m: f64,
    /// The fitted model's landmark to the true point, metres.
    model_m: f64,
    /// Landing probe axis to the true inward normal, radians.
    axis_rad: f64,
    /// Landing probe axis to the true inward normal where it landed, radians: the patch
    /// method's own error, without the skin's curvature between there and the target.
    axis_at_landing_rad: f64,
    /// The error along the bed's x (the patient's left) and y (towards the head), metres.
    bed_xy_m: [f64; 2],
}

fn main() {
    // `TELEECHO_MODEL=FILE` evaluates another model file (e.g. a `model build --out`).
    let torso = match std::env::var_os("TELEECHO_MODEL") {
        Some(path) => decode(&std::fs::read(&path).unwrap()).unwrap(),
        None => shipped_model().unwrap(),
    };
    println!(
        "model: {} points, {} modes ({:.1} % of the variance)",
        torso.model.n_points(),
        torso.model.n_modes(),
        torso.model.explained_share() * 100.0
    );
    let originals = original_vertex_indices().unwrap();
    assert!(
        originals.iter().enumerate().all(|(k, &o)| o as usize == k),
        "body vertices are not MakeHuman's original numbering: the truth below needs it"
    );
    let breathing = std::env::args().any(|a| a == "--breathing");
    let mut bodies = vec![(
        "default".to_string(),
        synthesize(&BodyParams::default()).unwrap(),
    )];
    // `TELEECHO_BODIES=validation`: the bodies settings are chosen on, instead.
    if std::env::var("TELEECHO_BODIES").is_ok_and(|b| b == "validation") {
        bodies = validation_bodies();
    } else {
        bodies.extend(unseen_bodies());
    }

    let mut per_target: BTreeMap<String, Vec<TargetError>> = BTreeMap::new();
    let mut refusals = Vec::new();
    // `--oracle`: each target's floor per body, metres.
    let mut oracle: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    println!(
        "{:<8} {:>10} {:>8} {:>8} {:>8} {:>8} {:>8}  (means over the targets, mm and degrees)",
        "body", "anterior", "pos", "across", "left", "head", "axis"
    );
    for (i, (label, body)) in bodies.iter().enumerate() {
        let mut rig = Rig::new(body.clone(), Breathing::off(), 300 + i as u64);
        let (fit, cloud) = settle(&torso, &mut rig);
        let truth = true_in_robot_base(&rig, 0.0);
        // As the exam plans: the fitted surface answers where the cameras see no skin.
        let fitted = fit.shape_in_robot_base(&torso.model).unwrap();
        let surface =
            SurfaceCloud::new(&cloud, 0.02).with_hidden_fill(&fitted, &torso.model.triangles);
        let mut errors = Vec::new();
        for landmark in &torso.landmarks {
            let landing = TargetGoal::landmark(&fit, &torso, landmark).and_then(|goal| {
                goal.landing(&surface, 0.0, &LandingConfig::default())
                    .map(|l| (goal, l))
            });
            let (goal, landing) = match landing {
                Ok(ok) => ok,
                Err(refusal) => {
                    refusals.push(format!("{label} {}: {refusal}", landmark.name));
                    continue;
                }
            };
            let point = landmark
                .position_on_original_mesh(&truth.vertices_m)
                .unwrap();
            let [a, b, c] = landmark
                .triangle_original
                .map(|o| truth.vertices_m[o as usize]);
            let reference = (b - a).cross(&(c - a));
            let normal = truth
                .outward_normal_near(&point, &reference, TRUE_NORMAL_RADIUS_M)
                .unwrap();
            let d = landing.surface_point_m - point;
            let depth = d.dot(&normal);
            let normal_at_landing = truth
                .outward_normal_near(&landing.surface_point_m, &normal, TRUE_NORMAL_RADIUS_M)
                .unwrap_or(normal);
            let e = TargetError {
                position_m: d.norm(),
                depth_m: depth,
                across_m: (d - normal * depth).norm(),
                model_m: (goal.point_m - point).norm(),
                axis_rad: landing.outward_normal.angle(&normal),
                axis_at_landing_rad: landing.outward_normal.angle(&normal_at_landing),
                bed_xy_m: {
                    let d_bed = rig.robot_base_from_bed.rotation.inverse() * d;
                    [d_bed.x, d_bed.y]
                },
            };
            if std::env::var("TELEECHO_DETAIL").is_ok_and(|d| d == landmark.name || d == "all") {
                println!(
                    "  {} on body {i}: {:.1} mm (left {:.1}, head {:.1}), depth {:.1}, model {:.1} mm, axis {:.1} deg",
                    landmark.name,
                    e.position_m * 1e3,
                    e.bed_xy_m[0] * 1e3,
                    e.bed_xy_m[1] * 1e3,
                    e.depth_m * 1e3,
                    e.model_m * 1e3,
                    e.axis_rad.to_degrees()
                );
            }
            errors.push(e);
            per_target.entry(landmark.name.clone()).or_default().push(e);
        }
        if std::env::args().any(|a| a == "--profile") {
            // Vertex-wise error along the body, per 50 mm band of the true position (bed y).
            let fitted = fit.shape_in_robot_base(&torso.model).unwrap();
            let mut bands: BTreeMap<i64, (f64, f64, usize)> = BTreeMap::new();
            let to_bed = rig.robot_base_from_bed.inverse();
            for (p, &o) in fitted.iter().zip(&torso.original_index) {
                let t = to_bed * truth.vertices_m[o as usize];
                let d = to_bed * *p - t;
                let e = bands.entry((t.y / 0.05).floor() as i64).or_default();
                e.0 += d.y;
                e.1 += d.z;
                e.2 += 1;
            }
            let row: Vec<String> = bands
                .iter()
                .map(|(k, (dy, dz, n))| {
                    format!(
                        "{}:{:+.0}/{:+.0}",
                        k * 50,
                        dy / *n as f64 * 1e3,
                        dz / *n as f64 * 1e3
                    )
                })
                .collect();
            println!("  y band mm: dy/dz mm {}", row.join(" "));
        }
        if std::env::args().any(|a| a == "--oracle") {
            let floor = oracle_m(&torso, &truth);
            println!(
                "  oracle (true torso projected on the model): {:.1} mm mean",
                floor.iter().sum::<f64>() / floor.len().max(1) as f64 * 1e3
            );
            for (landmark, e) in torso.landmarks.iter().zip(floor) {
                oracle.entry(landmark.name.clone()).or_default().push(e);
            }
        }
        let mean = |f: fn(&TargetError) -> f64| {
            errors.iter().map(f).sum::<f64>() / errors.len().max(1) as f64
        };
        println!(
            "{:<8} {:>7.2} mm {:>8.1} {:>8.1} {:>8.1} {:>8.1} {:>8.1}   {}{}",
            if i == 0 {
                "default".to_string()
            } else {
                format!("body{}", i - 1)
            },
            anterior_rms_m(&torso, &fit, &truth) * 1e3,
            mean(|e| e.position_m) * 1e3,
            mean(|e| e.across_m) * 1e3,
            mean(|e| e.bed_xy_m[0]) * 1e3,
            mean(|e| e.bed_xy_m[1]) * 1e3,
            mean(|e| e.axis_rad).to_degrees(),
            if fit.quality.trustworthy {
                ""
            } else {
                "NOT trustworthy "
            },
            label.split_once(' ').map_or("", |(_, rest)| rest),
        );
    }

    println!();
    println!(
        "{:<18} {:>3} {:>14} {:>12} {:>12} {:>12} {:>14} {:>14}",
        "target", "n", "position mm", "across mm", "depth mm", "model mm", "axis deg", "there deg"
    );
    let mut all = Vec::new();
    for (name, errors) in &per_target {
        all.extend_from_slice(errors);
        print_row(name, errors);
    }
    print_row("all targets", &all);
    if !oracle.is_empty() {
        println!("\noracle per target (the model's floor, mean ± sd over the bodies):");
        let mut all = Vec::new();
        for (name, floor) in &oracle {
            all.extend_from_slice(floor);
            println!("{name:<24} {}", mean_sd_mm(floor));
        }
        println!("{:<24} {}", "all targets", mean_sd_mm(&all));
    }
    if !refusals.is_empty() {
        println!("\nno landing ({}):", refusals.len());
        for r in &refusals {
            println!("  {r}");
        }
    }
    if breathing {
        breathing_table(&torso, &bodies);
    }
}

/// The fit after the exam's settle frames, and the last frame's cloud.
fn settle(torso: &TorsoModel, rig: &mut Rig) -> (Fit, Vec<Point3<f64>>) {
    let mut tracker = Tracker::new(Arc::new(torso.model.clone()), fit_options()).unwrap();
    let mut last = None;
    for k in 0..SETTLE_FRAMES {
        let cloud = rig.cloud(k as f64 / 30.0);
        let fit = tracker.update(&cloud).unwrap().clone();
        last = Some((fit, cloud));
    }
    let (fit, cloud) = last.unwrap();
    let points = cloud
        .iter()
        .map(|p| Point3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])))
        .collect();
    (fit, points)
}

/// `values` (metres) as "mean ± sd" in millimetres.
fn mean_sd_mm(values: &[f64]) -> String {
    let n = values.len().max(1) as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    format!("{:.1} ± {:.1} mm", mean * 1e3, var.sqrt() * 1e3)
}

/// The best the model can do: the true torso's points rigidly aligned onto the mean
/// (Kabsch), projected onto the modes, clamped at 3 sd; each landmark's error, metres.
fn oracle_m(torso: &TorsoModel, truth: &BodyMesh) -> Vec<f64> {
    let true_torso: Vec<Point3<f64>> = torso
        .original_index
        .iter()
        .map(|&o| truth.vertices_m[o as usize])
        .collect();
    let robot_base_from_model = kabsch(&torso.model.mean_m, &true_torso);
    let in_model: Vec<Point3<f64>> = true_torso
        .iter()
        .map(|p| robot_base_from_model.inverse() * p)
        .collect();
    let mut params = torso.model.project(&in_model).unwrap();
    torso.model.clamp(&mut params, 3.0);
    let shape = torso.model.synthesize(&params).unwrap();
    torso
        .landmarks
        .iter()
        .map(|landmark| {
            let p = robot_base_from_model
                * landmark
                    .position_on_model(&torso.original_index, &shape)
                    .unwrap();
            (p - landmark
                .position_on_original_mesh(&truth.vertices_m)
                .unwrap())
            .norm()
        })
        .collect()
}

/// The true skin at `t_s` in the robot base frame.
fn true_in_robot_base(rig: &Rig, t_s: f64) -> BodyMesh {
    let mut mesh = rig.surface_in_bed(t_s);
    for v in &mut mesh.vertices_m {
        *v = rig.robot_base_from_bed * *v;
    }
    mesh
}

/// RMS distance of the fitted surface's front (normal within 60 degrees of up) to the
/// true skin, metres.
fn anterior_rms_m(torso: &TorsoModel, fit: &Fit, truth_in_robot_base: &BodyMesh) -> f64 {
    let fitted = fit.shape_in_robot_base(&torso.model).unwrap();
    let normals = teleecho_master_core::fit::vertex_normals(&fitted, &torso.model.triangles);
    // Up in the robot base frame is the bed's z.
    let front: Vec<Point3<f64>> = fitted
        .iter()
        .zip(&normals)
        .filter(|(_, n)| n.z > 0.5)
        .map(|(p, _)| *p)
        .collect();
    let d = surface_distances(&front, truth_in_robot_base);
    (d.iter().map(|x| x * x).sum::<f64>() / d.len().max(1) as f64).sqrt()
}

fn print_row(name: &str, errors: &[TargetError]) {
    let stat = |f: &dyn Fn(&TargetError) -> f64| {
        let n = errors.len().max(1) as f64;
        let mean = errors.iter().map(f).sum::<f64>() / n;
        let var = errors.iter().map(|e| (f(e) - mean).powi(2)).sum::<f64>() / n;
        (mean, var.sqrt())
    };
    let mm = |(m, s): (f64, f64)| format!("{:.1} ± {:.1}", m * 1e3, s * 1e3);
    let deg = |(m, s): (f64, f64)| format!("{:.1} ± {:.1}", m.to_degrees(), s.to_degrees());
    println!(
        "{:<18} {:>3} {:>14} {:>12} {:>12} {:>12} {:>14} {:>14}",
        name,
        errors.len(),
        mm(stat(&|e| e.position_m)),
        mm(stat(&|e| e.across_m)),
        mm(stat(&|e| e.depth_m)),
        mm(stat(&|e| e.model_m)),
        deg(stat(&|e| e.axis_rad)),
        deg(stat(&|e| e.axis_at_landing_rad)),
    );
}

/// Each body breathing (the simulator's default: 14 per minute, chest 4 mm, belly
/// 15 mm), tracked over one breath at 15 Hz: the model's peak-to-peak motion at chest and
/// belly against the true motion.
fn breathing_table(torso: &TorsoModel, bodies: &[(String, BodyMesh)]) {
    let eval = EvalModel {
        model: torso.model.clone(),
        body_index: torso.original_index.clone(),
        source: "shipped".into(),
    };
    println!("\nbreathing, one breath at 15 Hz (peak-to-peak, mm):");
    println!(
        "{:<8} {:>10} {:>10} {:>6} {:>10} {:>10} {:>6}",
        "body", "chest", "model", "corr", "belly", "model", "corr"
    );
    let period_s: f64 = 60.0 / 14.0;
    let frames = (period_s * 15.0).ceil() as usize;
    let mut ratios = [Vec::new(), Vec::new()];
    for (i, (_, body)) in bodies.iter().enumerate() {
        let mut rig = Rig::new(body.clone(), Breathing::default(), 500 + i as u64);
        let points = breathing_points(&rig.surface_in_bed(0.0));
        let mut tracker = Tracker::new(Arc::new(torso.model.clone()), fit_options()).unwrap();
        let mut series = vec![(Vec::new(), Vec::new()); points.len()];
        for k in 0..frames {
            let t_s = k as f64 / 15.0;
            let fit = tracker.update(&rig.cloud(t_s)).unwrap().clone();
            let truth = rig.surface_in_bed(t_s);
            for ((_, xy), (true_z, fit_z)) in points.iter().zip(&mut series) {
                true_z.push(
                    height_above(&truth.vertices_m, &truth.triangles, *xy).unwrap_or(f64::NAN),
                );
                fit_z.push(
                    fitted_height(&eval, &fit, &rig.robot_base_from_bed, *xy).unwrap_or(f64::NAN),
                );
            }
        }
        let range = |v: &[f64]| {
            let finite = v.iter().copied().filter(|x| x.is_finite());
            finite.clone().fold(f64::NEG_INFINITY, f64::max) - finite.fold(f64::INFINITY, f64::min)
        };
        let mut row = Vec::new();
        for (k, (true_z, fit_z)) in series.iter().enumerate() {
            let (t, f) = (range(true_z) * 1e3, range(fit_z) * 1e3);
            ratios[k].push(f / t);
            row.push(format!(
                "{t:>10.1} {f:>10.1} {:>6.2}",
                correlation(true_z, fit_z)
            ));
        }
        let name = if i == 0 {
            "default".to_string()
        } else {
            format!("body{}", i - 1)
        };
        println!("{name:<8} {}", row.join(" "));
    }
    for (k, name) in ["chest", "belly"].iter().enumerate() {
        let r = &ratios[k];
        let mean = r.iter().sum::<f64>() / r.len() as f64;
        println!(
            "{name}: model / true amplitude {mean:.2} mean over {} bodies",
            r.len()
        );
    }
}
