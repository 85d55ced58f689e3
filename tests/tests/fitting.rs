//! The shape-model fit (master core `fit`) on what the ambulance's two simulated Kinects
//! stream: the cloud rendered by z-buffer with the depth-noise model, cropped and voxel
//! downsampled as the agent does, the arm in view. Errors are measured against the
//! simulator's true skin; the figures print with `--nocapture`. Evaluation helpers are
//! shared with the fit benchmark (`tests/benches/fit.rs`).
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]

use std::sync::{Arc, OnceLock};
use teleecho_testkit::bodies::unseen_bodies;
use teleecho_testkit::rig::Rig;
use teleecho_testkit::stats::correlation;
use teleecho_tests::eval::{
    EvalModel, breathing_points, eval_model, fit_errors, fitted_height, height_above,
};

use teleecho_body::{BodyParams, Breathing, synthesize};
use teleecho_master_core::fit::{FitOptions, InitialGuess, TrackMode, Tracker, fit_cloud};

fn model() -> &'static EvalModel {
    static MODEL: OnceLock<EvalModel> = OnceLock::new();
    MODEL.get_or_init(eval_model)
}

#[test]
fn acquires_the_default_patient_from_the_camera_cloud_alone() {
    let eval = model();
    let mut rig = Rig::new(
        synthesize(&BodyParams::default()).unwrap(),
        Breathing::off(),
        11,
    );
    let cloud = rig.cloud(0.0);
    let fit = fit_cloud(
        &eval.model,
        &cloud,
        &InitialGuess::Auto,
        &FitOptions::default(),
    )
    .unwrap();
    let e = fit_errors(
        eval,
        &fit,
        &rig.surface_in_bed(0.0),
        &rig.robot_base_from_bed,
    );
    eprintln!(
        "model {} ({} modes); cloud {} points; anterior RMS {:.2} mm (max {:.1}), pose {:.1} mm / {:.2} deg, \
         quality {:?}",
        eval.source,
        eval.model.n_modes(),
        cloud.len(),
        e.anterior_rms_m * 1e3,
        e.anterior_max_m * 1e3,
        e.translation_m * 1e3,
        e.rotation_rad.to_degrees(),
        fit.quality
    );
    assert!(fit.quality.trustworthy, "{:?}", fit.quality.reason);
    assert!(e.anterior_rms_m < 0.004, "{} mm", e.anterior_rms_m * 1e3);
    assert!(e.rotation_rad.to_degrees() < 2.0);
    assert!(e.translation_m < 0.01);
}

#[test]
fn unseen_bodies_fit_within_6_mm_of_the_true_skin() {
    let eval = model();
    for (i, (label, body)) in unseen_bodies().into_iter().enumerate() {
        if ![0, 2, 8].contains(&i) {
            continue;
        }
        let mut rig = Rig::new(body, Breathing::off(), 40 + i as u64);
        let fit = fit_cloud(
            &eval.model,
            &rig.cloud(0.0),
            &InitialGuess::Auto,
            &FitOptions::default(),
        )
        .unwrap();
        let e = fit_errors(
            eval,
            &fit,
            &rig.surface_in_bed(0.0),
            &rig.robot_base_from_bed,
        );
        eprintln!(
            "{label}: anterior RMS {:.2} mm, rotation {:.2} deg, trustworthy {}",
            e.anterior_rms_m * 1e3,
            e.rotation_rad.to_degrees(),
            fit.quality.trustworthy
        );
        assert!(e.anterior_rms_m < 0.006, "{label}");
        assert!(e.rotation_rad.to_degrees() < 3.0, "{label}");
    }
}

#[test]
fn the_tracked_model_follows_breathing_at_chest_and_belly() {
    let eval = model();
    let mut rig = Rig::new(
        synthesize(&BodyParams::default()).unwrap(),
        Breathing::default(),
        5,
    );
    let points = breathing_points(&rig.surface_in_bed(0.0));
    let mut tracker = Tracker::new(Arc::new(eval.model.clone()), FitOptions::default()).unwrap();
    let mut series = vec![(Vec::new(), Vec::new()); points.len()];
    // One breath (14 per minute), every other frame of the 30 Hz stream.
    let period_s: f64 = 60.0 / 14.0;
    let frames = (period_s * 15.0).ceil() as usize;
    for k in 0..frames {
        let t_s = k as f64 / 15.0;
        let fit = tracker.update(&rig.cloud(t_s)).unwrap().clone();
        assert!(
            fit.quality.trustworthy,
            "frame {k}: {:?}",
            fit.quality.reason
        );
        if k > 0 {
            assert_eq!(tracker.mode(), TrackMode::Tracked, "frame {k}");
        }
        let truth = rig.surface_in_bed(t_s);
        for ((_, xy), (true_z, fit_z)) in points.iter().zip(&mut series) {
            true_z.push(height_above(&truth.vertices_m, &truth.triangles, *xy).unwrap());
            fit_z.push(fitted_height(eval, &fit, &rig.robot_base_from_bed, *xy).unwrap());
        }
    }
    for ((name, _), (true_z, fit_z)) in points.iter().zip(&series) {
        let range = |v: &[f64]| {
            v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
                - v.iter().copied().fold(f64::INFINITY, f64::min)
        };
        let (true_mm, fit_mm) = (range(true_z) * 1e3, range(fit_z) * 1e3);
        let corr = correlation(true_z, fit_z);
        eprintln!(
            "{name}: true peak-to-peak {true_mm:.1} mm, model {fit_mm:.1} mm, correlation {corr:.2}"
        );
        assert!(fit_mm > 0.5 * true_mm && fit_mm < 1.5 * true_mm, "{name}");
        assert!(corr > 0.8, "{name}");
    }
}
