//! Randomised approaches on real (MakeHuman) bodies, on virtual time: bodies, bed poses,
//! breathing amplitudes and targets vary; every landing must settle at the setpoint within
//! a second, overshoot by at most 0.5 N, hold while the patient breathes, and never exceed
//! the force cap.
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use teleecho_protocol::RobotMode;
use teleecho_slave_core::robot::ControllerConfig;
use teleecho_slave_sim::{BodyParams, Breathing, PatientPose, PatientSource, World, WorldOptions};
use teleecho_tests::robot::Rig;

/// The setpoint every landing asks for, newtons.
const SETPOINT_N: f64 = 5.0;
/// Settling band and time (the acceptance numbers).
const BAND_N: f64 = 0.5;
const SETTLE_S: f64 = 1.0;
/// How long each landing is held while the patient breathes: two or more breaths.
const HOLD_S: f64 = 9.0;
/// While holding, the force stays inside the seed 001 style band [F - f, F + f].
const HOLD_BAND_N: f64 = 1.0;

/// One randomised scenario.
#[derive(Debug)]
struct Scenario {
    body: BodyParams,
    pose: PatientPose,
    breathing: Breathing,
    /// Candidate landing points, tried in order until the arm reaches one: (share of the
    /// way from the xiphoid to the sternal notch (positive) or to the navel (negative),
    /// share of the chest half-width to the patient's left).
    targets: Vec<(f64, f64)>,
}

fn scenario(seed: u64) -> Scenario {
    let mut rng = StdRng::seed_from_u64(seed);
    let body = BodyParams {
        gender: rng.random_range(0.0..=1.0),
        // Adolescents (about 13-17 years) to older adults.
        age: if seed % 4 == 0 {
            rng.random_range(0.22..0.32)
        } else {
            rng.random_range(0.4..0.8)
        },
        muscle: rng.random_range(0.2..0.8),
        weight: rng.random_range(0.2..0.8),
        height: rng.random_range(0.2..0.8),
        proportions: rng.random_range(0.3..0.7),
    };
    let pose = PatientPose {
        x_m: rng.random_range(-0.04..0.04),
        y_m: rng.random_range(-0.08..0.08),
        yaw_rad: rng.random_range(-8f64..8.0).to_radians(),
    };
    let breathing = Breathing::new(
        rng.random_range(12.0..16.0),
        rng.random_range(0.003..0.005),
        rng.random_range(0.010..0.020),
        rng.random_range(0.0..std::f64::consts::TAU),
    )
    .expect("valid breathing");
    let targets = (0..10)
        .map(|_| (rng.random_range(-0.8..0.8), rng.random_range(-0.5..0.6)))
        .collect();
    Scenario {
        body,
        pose,
        breathing,
        targets,
    }
}

/// What one landing did, from ground truth.
#[derive(Debug)]
struct Landing {
    refused_targets: usize,
    settle_s: f64,
    overshoot_n: f64,
    hold_range_n: (f64, f64),
    peak_n: f64,
}

fn land(seed: u64) -> Landing {
    let s = scenario(seed);
    let world = World::build(&WorldOptions {
        patient: PatientSource::Synthesized(s.body),
        pose: s.pose,
        breathing: s.breathing,
        ..WorldOptions::default()
    })
    .expect("world");
    let lm = *world
        .patient
        .landmarks()
        .expect("MakeHuman bodies have landmarks");
    let half_width = (lm.chest_left_m - lm.chest_right_m).norm() / 2.0;
    let left = (lm.chest_left_m - lm.chest_right_m).normalize();
    let mut rig = Rig::from_world(world);
    // A target the arm cannot reach is refused with a reason (tested on its own); here
    // the next candidate is drawn, and the refusals are counted.
    let mut refused = 0;
    let plan = s
        .targets
        .iter()
        .find_map(|&(along, across)| {
            let towards = if along >= 0.0 {
                lm.sternal_notch_m
            } else {
                lm.navel_m
            };
            let on_midline = lm.xiphoid_m + (towards - lm.xiphoid_m) * along.abs();
            let target = on_midline + left * (across * half_width);
            let plan = rig.try_plan_to(1, target.x, target.y, SETPOINT_N).ok();
            refused += usize::from(plan.is_none());
            plan
        })
        .unwrap_or_else(|| panic!("seed {seed} {s:?}: no reachable target"));
    rig.run_plan(plan);
    let touched = rig
        .run_until(30.0, |r| r.controller.mode() == RobotMode::Contact)
        .unwrap_or_else(|| panic!("seed {seed} {s:?}: never touched; events {:?}", rig.events));
    rig.run_for(SETTLE_S + HOLD_S);
    assert!(
        rig.faults().is_empty(),
        "seed {seed}: faults {:?}",
        rig.faults()
    );
    let after: Vec<_> = rig.trace.iter().filter(|r| r.t_s >= touched).collect();
    let last_outside = after
        .iter()
        .rposition(|r| (r.true_axial_n - SETPOINT_N).abs() > BAND_N)
        .map_or(touched, |i| after[i].t_s);
    let settle_s = last_outside - touched;
    let overshoot_n = after
        .iter()
        .filter(|r| r.t_s <= touched + SETTLE_S + 0.5)
        .map(|r| r.true_axial_n - SETPOINT_N)
        .fold(f64::NEG_INFINITY, f64::max);
    let hold: Vec<f64> = after
        .iter()
        .filter(|r| r.t_s >= touched + SETTLE_S)
        .map(|r| r.true_axial_n)
        .collect();
    let hold_range_n = (
        hold.iter().copied().fold(f64::INFINITY, f64::min),
        hold.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    );
    Landing {
        refused_targets: refused,
        settle_s,
        overshoot_n,
        hold_range_n,
        peak_n: rig.peak_force_n(),
    }
}

#[test]
fn twenty_randomised_landings_settle_overshoot_little_and_hold_while_breathing() {
    let cap_n = ControllerConfig::default().limits.force_cap_n;
    let mut report = Vec::new();
    let mut refused = 0;
    for seed in 0..20 {
        let landing = land(seed);
        refused += landing.refused_targets;
        report.push(format!("seed {seed}: {landing:?}"));
        assert!(
            landing.settle_s <= SETTLE_S,
            "seed {seed}: settled after {:.3} s; {landing:?}",
            landing.settle_s
        );
        assert!(
            landing.overshoot_n <= BAND_N,
            "seed {seed}: overshoot {:.3} N; {landing:?}",
            landing.overshoot_n
        );
        let (lo, hi) = landing.hold_range_n;
        assert!(
            lo >= SETPOINT_N - HOLD_BAND_N && hi <= SETPOINT_N + HOLD_BAND_N,
            "seed {seed}: held between {lo:.2} and {hi:.2} N; {landing:?}"
        );
        assert!(
            landing.peak_n < cap_n,
            "seed {seed}: peak {:.2} N",
            landing.peak_n
        );
    }
    // Visible with --nocapture: the figures behind docs/safety.md.
    for line in report {
        eprintln!("{line}");
    }
    eprintln!("{refused} candidate targets were out of the arm's reach and refused");
}
