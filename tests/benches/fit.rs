//! Fit benchmark and evaluation on the simulated ambulance's camera clouds (prints figures,
//! asserts nothing): the model, acquisition on ten bodies outside the training population
//! (anterior RMS to the true skin, pose error), and tracking the breathing default patient
//! frame by frame at the stream's point count (update time median and p99 on one thread,
//! breathing amplitude at chest and belly against the truth).
//!
//! `cargo bench -p teleecho-tests --bench fit` (release profile); `-- --frames N`
//! changes the tracked frame count (default 300, 10 s of stream); `-- --dump DIR` also
//! writes each tracked frame's cloud and the tracker's ICP source for it (the previous
//! fit's shape and pose) for the Open3D reference (`bench/open3d/run.sh`), and times a
//! rigid-only tracker on the same clouds. `-- --voxel-mm V --precision-mm P` fits clouds
//! streamed at those settings, the positions through the Draco codec: the settings the
//! uplink budget chooses (`teleecho-slave bench budget` prints them for each budget). The
//! default is 10 mm voxels, unquantised.
#![allow(
    clippy::print_stdout,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::disallowed_methods,
    clippy::panic,
    missing_docs,
    reason = "a benchmark binary: it prints, stops on a broken set-up, and reads the clock"
)]

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;
use teleecho_testkit::bodies::unseen_bodies;
use teleecho_testkit::rig::Rig;
use teleecho_testkit::stats::correlation;
use teleecho_testkit::stats::median_p99;
use teleecho_tests::eval::{
    EvalModel, breathing_points, eval_model, fit_errors, fit_options, fitted_height, height_above,
};

use nalgebra::Isometry3;

use teleecho_body::{BodyParams, Breathing, synthesize};
use teleecho_master_core::fit::{
    FitOptions, InitialGuess, TrackMode, Tracker, fit_cloud, vertex_normals,
};

fn main() {
    let frames: usize = std::env::args()
        .skip_while(|a| a != "--frames")
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(300);
    let start = Instant::now();
    let eval = eval_model();
    println!(
        "model: {} ({} points, {} modes, {:.1} % of the variance) in {:.2} s",
        eval.source,
        eval.model.n_points(),
        eval.model.n_modes(),
        eval.model.explained_share() * 100.0,
        start.elapsed().as_secs_f64()
    );
    let only: Option<usize> = std::env::args()
        .skip_while(|a| a != "--only")
        .nth(1)
        .and_then(|s| s.parse().ok());
    acquisition(&eval, only);
    if only.is_none() {
        tracking(&eval, frames);
    }
}

/// A number given as `--name VALUE`.
fn arg(name: &str) -> Option<f64> {
    std::env::args()
        .skip_while(|a| a != name)
        .nth(1)
        .and_then(|s| s.parse().ok())
}

/// A rig streaming at the settings the command line asks for.
fn rig(body: teleecho_body::BodyMesh, breathing: Breathing, seed: u64) -> Rig {
    let voxel_m = arg("--voxel-mm").map_or(0.010, |mm| mm * 1e-3);
    let precision_m = arg("--precision-mm").map(|mm| mm * 1e-3);
    Rig::new(body, breathing, seed).with_stream_settings(voxel_m, precision_m)
}

fn acquisition(eval: &EvalModel, only: Option<usize>) {
    let options = fit_options();
    let (mut rms, mut rot, mut acquire_ms) = (Vec::new(), Vec::new(), Vec::new());
    for (i, (label, body)) in unseen_bodies().into_iter().enumerate() {
        if only.is_some_and(|o| o != i) {
            continue;
        }
        let mut rig = rig(body, Breathing::off(), 100 + i as u64);
        let cloud = rig.cloud(0.0);
        let guess = if std::env::args().any(|a| a == "--truth") {
            let mean = teleecho_master_core::fit::Fit {
                robot_base_from_model: Default::default(),
                params: vec![0.0; eval.model.n_modes()],
                offsets_m: Vec::new(),
                quality: fit_cloud(&eval.model, &cloud, &InitialGuess::Auto, &options)
                    .unwrap()
                    .quality,
            };
            let e = fit_errors(
                eval,
                &mean,
                &rig.surface_in_bed(0.0),
                &rig.robot_base_from_bed,
            );
            InitialGuess::Pose(e.reference)
        } else {
            InitialGuess::Auto
        };
        let t = Instant::now();
        let fit = fit_cloud(&eval.model, &cloud, &guess, &options);
        let ms = t.elapsed().as_secs_f64() * 1e3;
        match fit {
            Ok(fit) => {
                let e = fit_errors(
                    eval,
                    &fit,
                    &rig.surface_in_bed(0.0),
                    &rig.robot_base_from_bed,
                );
                println!(
                    "acquire {label}: {} points, {ms:.1} ms, anterior RMS {:.2} mm (max {:.1}), pose {:.1} mm / {:.2} deg about {:.2?}, \
                     residual {:.2} mm, inliers {:.0} %, max |l| {:.2} sd, offsets {:.2} mm RMS, trustworthy {} {}",
                    cloud.len(),
                    e.anterior_rms_m * 1e3,
                    e.anterior_max_m * 1e3,
                    e.translation_m * 1e3,
                    e.rotation_rad.to_degrees(),
                    e.rotation_axis.as_slice(),
                    fit.quality.rms_m * 1e3,
                    fit.quality.inlier_share * 100.0,
                    fit.quality.max_param_sd,
                    fit.quality.offset_rms_m * 1e3,
                    fit.quality.trustworthy,
                    fit.quality
                        .reason
                        .map(|r| r.to_string())
                        .unwrap_or_default()
                );
                rms.push(e.anterior_rms_m * 1e3);
                rot.push(e.rotation_rad.to_degrees());
                acquire_ms.push(ms);
            }
            Err(e) => println!("acquire {label}: FAILED {e}"),
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let sd = |v: &[f64]| {
        let m = mean(v);
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len().max(2) - 1) as f64).sqrt()
    };
    println!(
        "acquisition over {} bodies: anterior RMS {:.2} ± {:.2} mm (worst {:.2}), rotation {:.2} ± {:.2} deg, time median {:.0} ms",
        rms.len(),
        mean(&rms),
        sd(&rms),
        rms.iter().copied().fold(0.0, f64::max),
        mean(&rot),
        sd(&rot),
        median_p99(&acquire_ms).0
    );
}

/// CPU time this thread has run, nanoseconds (`/proc/thread-self/schedstat`), if readable.
fn thread_cpu_ns() -> Option<u64> {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

/// The process's thread count (`/proc/self/status`), if readable.
fn process_threads() -> Option<usize> {
    std::fs::read_to_string("/proc/self/status")
        .ok()?
        .lines()
        .find_map(|l| l.strip_prefix("Threads:"))?
        .trim()
        .parse()
        .ok()
}

/// One tracked frame as the Open3D reference needs it.
struct DumpFrame {
    frame: usize,
    cloud: Vec<[f32; 3]>,
    /// The ICP source: the previous fit's shape (model frame, metres)...
    source_m: Vec<[f64; 3]>,
    /// ...its front vertices (the ones our ICP pairs: normal z >= min_up_normal at the pose)...
    front: Vec<u8>,
    /// ...and the previous `robot_base_from_model`.
    pose_before: Isometry3<f64>,
    /// Our `robot_base_from_model` after the update.
    pose_after: Isometry3<f64>,
    update_ms: f64,
}

fn tracking(eval: &EvalModel, frames: usize) {
    let dump: Option<PathBuf> = std::env::args()
        .skip_while(|a| a != "--dump")
        .nth(1)
        .map(PathBuf::from);
    let body = synthesize(&BodyParams::default()).unwrap();
    let mut rig = rig(body, Breathing::default(), 7);
    let points = breathing_points(&rig.surface_in_bed(0.0));
    let options = fit_options();
    let mut tracker = Tracker::new(Arc::new(eval.model.clone()), options.clone()).unwrap();
    let mut update_ms = Vec::new();
    let (mut update_cpu_ns, mut update_wall_ns) = (0u64, 0u64);
    let mut cloud_points = Vec::new();
    let mut heights = vec![(Vec::new(), Vec::new()); points.len()];
    let mut rms = Vec::new();
    let mut untrusted = 0;
    let mut clouds = Vec::new();
    let mut dumped = Vec::new();
    for k in 0..frames {
        let t_s = k as f64 / 30.0;
        let cloud = rig.cloud(t_s);
        cloud_points.push(cloud.len() as f64);
        let previous = dump.as_ref().and_then(|_| tracker.last().cloned());
        let cpu = thread_cpu_ns();
        let t = Instant::now();
        let fit = tracker.update(&cloud).cloned();
        let elapsed = t.elapsed();
        let cpu = cpu.zip(thread_cpu_ns()).map(|(a, b)| b - a);
        let ms = elapsed.as_secs_f64() * 1e3;
        let Ok(fit) = fit else {
            untrusted += 1;
            continue;
        };
        if k > 0 {
            update_ms.push(ms);
            if let Some(cpu) = cpu {
                update_cpu_ns += cpu;
                update_wall_ns += elapsed.as_nanos() as u64;
            }
        } else {
            println!("track: acquired in {ms:.1} ms");
        }
        if let Some(previous) = previous.filter(|_| tracker.mode() == TrackMode::Tracked) {
            let shape = previous.shape_in_model(&eval.model).unwrap();
            let normals = vertex_normals(&shape, &eval.model.triangles);
            let pose = previous.robot_base_from_model;
            dumped.push(DumpFrame {
                frame: k,
                cloud: cloud.clone(),
                source_m: shape.iter().map(|p| [p.x, p.y, p.z]).collect(),
                front: normals
                    .iter()
                    .map(|n| u8::from((pose.rotation * n).z >= options.icp.min_up_normal))
                    .collect(),
                pose_before: pose,
                pose_after: fit.robot_base_from_model,
                update_ms: ms,
            });
        }
        if dump.is_some() {
            clouds.push(cloud);
        }
        if !fit.quality.trustworthy {
            untrusted += 1;
        }
        let truth = rig.surface_in_bed(t_s);
        if k % 10 == 0 {
            rms.push(fit_errors(eval, &fit, &truth, &rig.robot_base_from_bed).anterior_rms_m * 1e3);
        }
        for ((_, xy), (true_z, fit_z)) in points.iter().zip(&mut heights) {
            let tri = &truth.triangles;
            true_z.push(height_above(&truth.vertices_m, tri, *xy).unwrap_or(f64::NAN));
            fit_z
                .push(fitted_height(eval, &fit, &rig.robot_base_from_bed, *xy).unwrap_or(f64::NAN));
        }
    }
    let (p50, p99) = median_p99(&update_ms);
    let (pts, _) = median_p99(&cloud_points);
    let mean_rms = rms.iter().sum::<f64>() / rms.len().max(1) as f64;
    println!(
        "track {frames} frames ({:.1} s of stream, {pts:.0} points per cloud): update {p50:.2} ms median, {p99:.2} ms p99 \
         wall clock (one thread); anterior RMS {mean_rms:.2} mm mean; {untrusted} frames untrustworthy",
        frames as f64 / 30.0
    );
    let cpu_share = (update_wall_ns > 0).then(|| update_cpu_ns as f64 / update_wall_ns as f64);
    println!(
        "track: process threads {}; the updates' thread CPU time is {} of their wall time (the rest: waiting for a core)",
        process_threads().map_or("?".into(), |n| n.to_string()),
        cpu_share.map_or("?".into(), |s| format!("{:.0} %", s * 100.0)),
    );
    for ((name, _), (true_z, fit_z)) in points.iter().zip(&heights) {
        let amp = |v: &[f64]| {
            let f: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
            f.iter().copied().fold(f64::NEG_INFINITY, f64::max)
                - f.iter().copied().fold(f64::INFINITY, f64::min)
        };
        let lag_corr = correlation(true_z, fit_z);
        println!(
            "breathing at the {name}: true peak-to-peak {:.1} mm, model {:.1} mm, correlation {lag_corr:.2}",
            amp(true_z) * 1e3,
            amp(fit_z) * 1e3
        );
    }
    if let Some(dir) = dump {
        let rigid = rigid_only(eval, &options, &clouds);
        write_dump(&dir, eval, &options, &dumped, (p50, p99), rigid);
    }
}

/// Our tracker with the per-frame shape update and local offsets off (cloud preparation,
/// the rigid ICP iterations and the quality pass: the part Open3D's ICP compares with),
/// over the same clouds; median and p99 of the tracked frames' update time, ms.
fn rigid_only(eval: &EvalModel, options: &FitOptions, clouds: &[Vec<[f32; 3]>]) -> (f64, f64) {
    let mut options = options.clone();
    options.track_shape_iterations = 0;
    options.offsets.enabled = false;
    let mut tracker = Tracker::new(Arc::new(eval.model.clone()), options).unwrap();
    let mut ms = Vec::new();
    for cloud in clouds {
        let t = Instant::now();
        let ok = tracker.update(cloud).is_ok();
        let elapsed = t.elapsed().as_secs_f64() * 1e3;
        if ok && tracker.mode() == TrackMode::Tracked {
            ms.push(elapsed);
        }
    }
    let (p50, p99) = median_p99(&ms);
    println!(
        "track rigid only (no shape update, no offsets; same clouds): update {p50:.2} ms median, {p99:.2} ms p99 over {} tracked frames",
        ms.len()
    );
    (p50, p99)
}

/// Writes `data` (raw little-endian values, C order) as a NumPy `.npy` file (format 1.0).
fn write_npy(path: &Path, descr: &str, shape: &[usize], data: &[u8]) {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let dims = if dims.len() == 1 {
        format!("{},", dims[0])
    } else {
        dims.join(", ")
    };
    let mut header = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': ({dims}), }}");
    // Magic (6) + version (2) + length (2) + header + '\n', padded to a multiple of 64.
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut bytes = Vec::with_capacity(10 + header.len() + data.len());
    bytes.extend_from_slice(b"\x93NUMPY\x01\x00");
    bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
    bytes.extend_from_slice(header.as_bytes());
    bytes.extend_from_slice(data);
    std::fs::write(path, bytes).unwrap();
}

fn f64_bytes(values: impl IntoIterator<Item = f64>) -> Vec<u8> {
    values.into_iter().flat_map(f64::to_le_bytes).collect()
}

/// `pose` as a row-major 4x4 matrix.
fn matrix(pose: &Isometry3<f64>) -> impl Iterator<Item = f64> {
    let m = pose.to_homogeneous();
    (0..16).map(move |i| m[(i / 4, i % 4)])
}

/// The dump directory: `index.json` (options, frame numbers, our figures), per frame
/// `cloud_NNNN.npy` (N x 3 f32, robot base frame, metres), and stacked over the frames
/// `source.npy` (F x P x 3 f64, model frame), `front.npy` (F x P u8), `pose_before.npy`
/// and `pose_after.npy` (F x 4 x 4 f64, `robot_base_from_model`), `ours_ms.npy` (F f64).
fn write_dump(
    dir: &Path,
    eval: &EvalModel,
    options: &FitOptions,
    frames: &[DumpFrame],
    ours: (f64, f64),
    rigid: (f64, f64),
) {
    std::fs::create_dir_all(dir).unwrap();
    let n = frames.len();
    let p = eval.model.n_points();
    let mut index = Vec::new();
    for f in frames {
        let name = format!("cloud_{:04}.npy", f.frame);
        let data: Vec<u8> = f
            .cloud
            .iter()
            .flatten()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        write_npy(&dir.join(&name), "<f4", &[f.cloud.len(), 3], &data);
        index.push(serde_json::json!({
            "frame": f.frame,
            "cloud": name,
            "points": f.cloud.len(),
            "front_vertices": f.front.iter().filter(|&&b| b == 1).count(),
        }));
    }
    let source = f64_bytes(
        frames
            .iter()
            .flat_map(|f| f.source_m.iter().flatten().copied()),
    );
    write_npy(&dir.join("source.npy"), "<f8", &[n, p, 3], &source);
    let front: Vec<u8> = frames
        .iter()
        .flat_map(|f| f.front.iter().copied())
        .collect();
    write_npy(&dir.join("front.npy"), "|u1", &[n, p], &front);
    let before = f64_bytes(frames.iter().flat_map(|f| matrix(&f.pose_before)));
    write_npy(&dir.join("pose_before.npy"), "<f8", &[n, 4, 4], &before);
    let after = f64_bytes(frames.iter().flat_map(|f| matrix(&f.pose_after)));
    write_npy(&dir.join("pose_after.npy"), "<f8", &[n, 4, 4], &after);
    let ms = f64_bytes(frames.iter().map(|f| f.update_ms));
    write_npy(&dir.join("ours_ms.npy"), "<f8", &[n], &ms);
    let json = serde_json::json!({
        "frames": index,
        "model_points": p,
        "voxel_m": 0.010,
        "tracker": {
            "rigid_iterations": options.track_rigid_iterations,
            "shape_iterations": options.track_shape_iterations,
            "offsets": options.offsets.enabled,
            "gate_m": options.refine_gate_m,
            "normal_radius_m": options.cloud.normal_radius_m,
            "min_neighbours": options.cloud.min_neighbours,
            "min_up_normal": options.icp.min_up_normal,
            "max_normal_angle_deg": options.icp.max_normal_angle_rad.to_degrees(),
            "max_step_rad": options.icp.max_step_rad,
        },
        "ours": {
            "update_median_ms": ours.0,
            "update_p99_ms": ours.1,
            "rigid_only_median_ms": rigid.0,
            "rigid_only_p99_ms": rigid.1,
        },
    });
    std::fs::write(
        dir.join("index.json"),
        serde_json::to_string_pretty(&json).unwrap(),
    )
    .unwrap();
    println!("dump: {n} tracked frames written to {}", dir.display());
}
