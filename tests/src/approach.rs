//! The randomised landings of `tests/robot_approach.rs` as a library, so a scenario can be
//! replayed at another robot placement: a seeded body, bed pose, breathing pattern and
//! candidate targets; a landing on the first target the arm reaches, settled and held
//! while the patient breathes; the figures the settling and holding limits below are
//! checked against.

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use teleecho_body::{BodyParams, Breathing, PatientPose};
use teleecho_protocol::RobotMode;
use teleecho_slave_core::robot::ControllerConfig;
use teleecho_slave_sim::{PatientSource, SimRobotConfig, World, WorldOptions};

use crate::robot::Rig;

/// The setpoint every landing asks for, newtons.
pub const SETPOINT_N: f64 = 5.0;
/// Settling band, newtons: the force has settled once it stays within this of the
/// setpoint, and it may overshoot the setpoint by at most this.
pub const BAND_N: f64 = 0.5;
/// Settling time, seconds.
pub const SETTLE_S: f64 = 1.0;
/// How long each landing is held while the patient breathes: two or more breaths.
pub const HOLD_S: f64 = 9.0;
/// While holding, the force stays inside a band [F - f, F + f], as in Yang et al.
pub const HOLD_BAND_N: f64 = 1.0;

/// One randomised scenario.
#[derive(Debug)]
pub struct Scenario {
    /// The patient's body.
    pub body: BodyParams,
    /// Where it lies on the bed.
    pub pose: PatientPose,
    /// How it breathes.
    pub breathing: Breathing,
    /// Candidate landing points, tried in order until the arm reaches one: (share of the
    /// way from the xiphoid to the sternal notch (positive) or to the navel (negative),
    /// share of the chest half-width to the patient's left).
    pub targets: Vec<(f64, f64)>,
}

/// The scenario of `seed`.
pub fn scenario(seed: u64) -> Scenario {
    let mut rng = StdRng::seed_from_u64(seed);
    let body = BodyParams {
        gender: rng.random_range(0.0..=1.0),
        // Adolescents (about 13-17 years) to older adults.
        age: if seed.is_multiple_of(4) {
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
pub struct Landing {
    /// Candidate targets the arm could not reach before one it could.
    pub refused_targets: usize,
    /// From touch to the last sample outside the settling band, seconds.
    pub settle_s: f64,
    /// Largest force above the setpoint in the first 1.5 s after touch, newtons.
    pub overshoot_n: f64,
    /// Least and largest force while holding (after the settling time), newtons.
    pub hold_range_n: (f64, f64),
    /// Largest force norm of the whole run, newtons.
    pub peak_n: f64,
}

impl Landing {
    /// Panics, naming `seed`, unless the landing meets the limits above: settled
    /// within [`SETTLE_S`], overshoot at most [`BAND_N`], held within [`HOLD_BAND_N`] of
    /// the setpoint, never at the force cap.
    pub fn assert_accepted(&self, seed: u64) {
        let cap_n = ControllerConfig::default().limits.force_cap_n;
        assert!(
            self.settle_s <= SETTLE_S,
            "seed {seed}: settled after {:.3} s; {self:?}",
            self.settle_s
        );
        assert!(
            self.overshoot_n <= BAND_N,
            "seed {seed}: overshoot {:.3} N; {self:?}",
            self.overshoot_n
        );
        let (lo, hi) = self.hold_range_n;
        assert!(
            lo >= SETPOINT_N - HOLD_BAND_N && hi <= SETPOINT_N + HOLD_BAND_N,
            "seed {seed}: held between {lo:.2} and {hi:.2} N; {self:?}"
        );
        assert!(
            self.peak_n < cap_n,
            "seed {seed}: peak {:.2} N",
            self.peak_n
        );
    }
}

/// Lands scenario `seed` with the arm as `robot` says (placement, home) and measures it.
pub fn land(seed: u64, robot: SimRobotConfig) -> Landing {
    let s = scenario(seed);
    let world = World::build(&WorldOptions {
        patient: PatientSource::Synthesized(s.body),
        pose: s.pose,
        breathing: s.breathing,
        robot,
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
