//! Fit benchmark and evaluation on the simulated ambulance's camera clouds (prints figures,
//! asserts nothing): the model, acquisition on ten bodies outside the training population
//! (anterior RMS to the true skin, pose error), and tracking the breathing default patient
//! frame by frame at the stream's point count (update time median and p99 on one thread,
//! breathing amplitude at chest and belly against the truth).
//!
//! `cargo bench -p teleecho-master-core --bench fit` (release profile); `-- --frames N`
//! changes the tracked frame count (default 300, 10 s of stream).
#![allow(
    clippy::print_stdout,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::disallowed_methods,
    clippy::panic,
    missing_docs,
    reason = "a benchmark binary: it prints, stops on a broken set-up, and reads the clock"
)]

mod support;

use std::sync::Arc;
use std::time::Instant;

use support::{
    EvalModel, Rig, breathing_points, eval_model, fit_errors, fitted_height, median_p99,
    unseen_bodies,
};
use teleecho_master_core::fit::{FitOptions, InitialGuess, Tracker, fit_cloud};
use teleecho_slave_sim::{BodyParams, Breathing, synthesize};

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

/// `FitOptions::default()` with `--set name=value` overrides (for tuning runs).
fn options() -> FitOptions {
    let mut o = FitOptions::default();
    let args: Vec<String> = std::env::args().collect();
    for w in args.windows(2).filter(|w| w[0] == "--set") {
        let Some((name, value)) = w[1].split_once('=') else {
            continue;
        };
        let v: f64 = value.parse().unwrap();
        match name {
            "prior_sigma_m" => o.shape.prior_sigma_m = v,
            "max_shoot_m" => o.shape.max_shoot_m = v,
            "shape_iterations" => o.acquire_shape_iterations = v as usize,
            "refine_gate_m" => o.refine_gate_m = v,
            "min_up_normal" => o.icp.min_up_normal = v,
            "track_rigid" => o.track_rigid_iterations = v as usize,
            "track_shape" => o.track_shape_iterations = v as usize,
            "stride" => o.icp.stride = v as usize,
            "offsets" => o.offsets.enabled = v != 0.0,
            "smoothing" => o.offsets.smoothing = v,
            _ => panic!("unknown option {name}"),
        }
    }
    o
}

fn acquisition(eval: &EvalModel, only: Option<usize>) {
    let options = options();
    let (mut rms, mut rot, mut acquire_ms) = (Vec::new(), Vec::new(), Vec::new());
    for (i, (label, body)) in unseen_bodies().into_iter().enumerate() {
        if only.is_some_and(|o| o != i) {
            continue;
        }
        let mut rig = Rig::new(body, Breathing::off(), 100 + i as u64);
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
        median_p99(&mut acquire_ms).0
    );
}

fn tracking(eval: &EvalModel, frames: usize) {
    let body = synthesize(&BodyParams::default()).unwrap();
    let mut rig = Rig::new(body, Breathing::default(), 7);
    let points = breathing_points(&rig.surface_in_bed(0.0));
    let mut tracker = Tracker::new(Arc::new(eval.model.clone()), options()).unwrap();
    let mut update_ms = Vec::new();
    let mut cloud_points = Vec::new();
    let mut heights = vec![(Vec::new(), Vec::new()); points.len()];
    let mut rms = Vec::new();
    let mut untrusted = 0;
    for k in 0..frames {
        let t_s = k as f64 / 30.0;
        let cloud = rig.cloud(t_s);
        cloud_points.push(cloud.len() as f64);
        let t = Instant::now();
        let fit = tracker.update(&cloud).cloned();
        let ms = t.elapsed().as_secs_f64() * 1e3;
        let Ok(fit) = fit else {
            untrusted += 1;
            continue;
        };
        if k > 0 {
            update_ms.push(ms);
        } else {
            println!("track: acquired in {ms:.1} ms");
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
            true_z.push(support::height_above(&truth.vertices_m, tri, *xy).unwrap_or(f64::NAN));
            fit_z
                .push(fitted_height(eval, &fit, &rig.robot_base_from_bed, *xy).unwrap_or(f64::NAN));
        }
    }
    let (p50, p99) = median_p99(&mut update_ms);
    let (pts, _) = median_p99(&mut cloud_points);
    let mean_rms = rms.iter().sum::<f64>() / rms.len().max(1) as f64;
    println!(
        "track {frames} frames ({:.1} s of stream, {pts:.0} points per cloud): update {p50:.2} ms median, {p99:.2} ms p99 \
         wall clock (one thread); anterior RMS {mean_rms:.2} mm mean; {untrusted} frames untrustworthy",
        frames as f64 / 30.0
    );
    for ((name, _), (true_z, fit_z)) in points.iter().zip(&heights) {
        let amp = |v: &[f64]| {
            let f: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
            f.iter().copied().fold(f64::NEG_INFINITY, f64::max)
                - f.iter().copied().fold(f64::INFINITY, f64::min)
        };
        let lag_corr = support::correlation(true_z, fit_z);
        println!(
            "breathing at the {name}: true peak-to-peak {:.1} mm, model {:.1} mm, correlation {lag_corr:.2}",
            amp(true_z) * 1e3,
            amp(fit_z) * 1e3
        );
    }
}
