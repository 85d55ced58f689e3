//! Randomised approaches on real (MakeHuman) bodies, on virtual time: bodies, bed poses,
//! breathing amplitudes and targets vary; every landing must settle at the setpoint within
//! a second, overshoot by at most 0.5 N, hold while the patient breathes, and never exceed
//! the force cap. The scenarios and the measurement are in `teleecho_tests::approach`.
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]

use teleecho_slave_sim::SimRobotConfig;
use teleecho_tests::approach::land;

#[test]
fn twenty_randomised_landings_settle_overshoot_little_and_hold_while_breathing() {
    let mut report = Vec::new();
    let mut refused = 0;
    for seed in 0..20 {
        let landing = land(seed, SimRobotConfig::default());
        refused += landing.refused_targets;
        report.push(format!("seed {seed}: {landing:?}"));
        landing.assert_accepted(seed);
    }
    // Visible with --nocapture: the figures behind docs/safety.md.
    for line in report {
        eprintln!("{line}");
    }
    eprintln!("{refused} candidate targets were out of the arm's reach and refused");
}
