//! The controller on virtual time against a plant: a scene whose frames cost what a
//! real pipeline's do (9,235 points at 10 mm, about 18 bits a point at a 1 mm step, and
//! not exactly the ladder's model), frame sizes jittering by up to ±10 %, 30 frames a
//! second, telemetry at 0.4 Mbit/s.
#![allow(clippy::unwrap_used, reason = "tests")]

use super::*;

const FRAME_RATE_HZ: f64 = 30.0;
const TELEMETRY_BIT_PER_S: f64 = 0.4e6;

/// Bytes of one frame at `level`: a cost law a little off the ladder's model.
fn true_bytes(ladder: &QualityLadder, level: usize, jitter: f64, scale: f64) -> u64 {
    let l = ladder.level(level);
    let points = 9235.0 * (0.010 / l.voxel_m).powf(2.1) * l.region_width_scale;
    let bits = 7.0 + 3.3 * (l.voxel_m / l.precision_m).max(1.0).log2();
    (points * bits / 8.0 * (1.0 + jitter) * scale) as u64
}

/// A deterministic jitter in [-amplitude, amplitude].
struct Jitter(u64);

impl Jitter {
    fn next(&mut self, amplitude: f64) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0) * amplitude
    }
}

/// What a run sent.
struct Run {
    /// `(time, bytes)` of everything published.
    sent: Vec<(f64, u64)>,
    /// `(time, level)` of every frame offered.
    levels: Vec<(f64, usize)>,
    held: u64,
}

impl Run {
    /// The largest ratio of a 1 s window's bytes to what `budget` allowed over it, for
    /// windows starting in `[from_s, to_s - 1]` on a 10 ms grid.
    fn worst_window(&self, budget: &dyn Fn(f64) -> f64, from_s: f64, to_s: f64) -> f64 {
        let mut worst: f64 = 0.0;
        let mut start = from_s;
        while start + 1.0 <= to_s {
            let bytes: u64 = self
                .sent
                .iter()
                .filter(|(t, _)| *t > start && *t <= start + 1.0)
                .map(|(_, b)| b)
                .sum();
            let allowed_bits: f64 = (0..100)
                .map(|i| budget(start + 0.005 + i as f64 * 0.01))
                .sum::<f64>()
                * 0.01;
            worst = worst.max(bytes as f64 * 8.0 / allowed_bits);
            start += 0.01;
        }
        worst
    }

    /// Level changes among frames offered in `[from_s, to_s)`.
    fn changes(&self, from_s: f64, to_s: f64) -> usize {
        let inside: Vec<usize> = self
            .levels
            .iter()
            .filter(|(t, _)| (from_s..to_s).contains(t))
            .map(|&(_, l)| l)
            .collect();
        inside.windows(2).filter(|w| w[0] != w[1]).count()
    }

    /// The level of the last frame offered before `t_s`.
    fn level_at(&self, t_s: f64) -> usize {
        self.levels
            .iter()
            .take_while(|(t, _)| *t < t_s)
            .last()
            .map_or(0, |&(_, l)| l)
    }

    /// The last level change in `[from_s, to_s)`, seconds after `from_s`.
    fn settled_after(&self, from_s: f64, to_s: f64) -> f64 {
        let mut last = from_s;
        for w in self.levels.windows(2) {
            if w[1].0 >= from_s && w[1].0 < to_s && w[0].1 != w[1].1 {
                last = w[1].0;
            }
        }
        last - from_s
    }
}

/// `seconds` of stream under `budget(t)`, frame sizes scaled by `scale(t)`.
fn run(
    seconds: f64,
    budget: &dyn Fn(f64) -> f64,
    scale: &dyn Fn(f64) -> f64,
    jitter_amplitude: f64,
) -> Run {
    let ladder = QualityLadder::from_top(0.010, 0.001).unwrap();
    let config = BudgetConfig {
        budget_bit_per_s: budget(0.0),
        ..BudgetConfig::default()
    };
    let mut controller = BudgetController::new(config, ladder.clone(), 0.0).unwrap();
    let mut jitter = Jitter(7);
    let mut out = Run {
        sent: Vec::new(),
        levels: Vec::new(),
        held: 0,
    };
    let frames = (seconds * FRAME_RATE_HZ) as usize;
    for k in 0..frames {
        let t = k as f64 / FRAME_RATE_HZ;
        // Telemetry since the last frame, as the agent's counter reports it.
        let telemetry = (TELEMETRY_BIT_PER_S / 8.0 / FRAME_RATE_HZ) as u64;
        controller.record(t, Stream::Telemetry, telemetry);
        out.sent.push((t, telemetry));
        controller.set_budget(t, budget(t)).unwrap();
        let decision = controller.decide(t);
        out.levels.push((t, decision.level));
        let bytes = true_bytes(
            &ladder,
            decision.level,
            jitter.next(jitter_amplitude),
            scale(t),
        );
        if controller.admit(t, bytes) {
            controller.frame_published(t, decision.level, bytes);
            out.sent.push((t, bytes));
        } else {
            out.held += 1;
        }
    }
    out
}

fn step(at_s: f64, before: f64, after: f64) -> impl Fn(f64) -> f64 {
    move |t| if t < at_s { before } else { after }
}

#[test]
fn a_step_from_6_to_2_mbit_adapts_within_2_s_and_never_overruns() {
    let budget = step(20.0, 6e6, 2e6);
    let run = run(40.0, &budget, &|_| 1.0, 0.10);
    let settled_s = run.settled_after(20.0, 40.0);
    assert!(settled_s <= 2.0, "settled {settled_s} s after the step");
    // Every window from the start, straddling the step or not, against what the budget
    // allowed over it; and every window wholly after the step against 2 Mbit/s.
    let worst = run.worst_window(&budget, 0.0, 40.0);
    assert!(worst <= 1.10, "worst window {worst:.3} of the budget");
    let after = run.worst_window(&|_| 2e6, 20.0, 40.0);
    assert!(after <= 1.10, "worst window after the step {after:.3}");
    // It uses the budget: the cloud is not starved at 2 Mbit/s.
    assert!(after > 0.6, "only {after:.2} of the budget used");
    assert!(run.level_at(40.0) > run.level_at(20.0));
    // Nothing held back: the prediction did the work, not the gate.
    assert_eq!(run.held, 0);
}

#[test]
fn quality_comes_back_when_the_budget_rises() {
    let rise = step(20.0, 2e6, 6e6);
    let rose = run(40.0, &rise, &|_| 1.0, 0.10);
    let steady = run(40.0, &|_| 6e6, &|_| 1.0, 0.10);
    let low = rose.level_at(20.0);
    let high = steady.level_at(40.0);
    assert!(low > high, "2 Mbit/s at level {low}, 6 at {high}");
    // Back to the 6 Mbit/s level (or the one next to it: the way up asks for room to
    // spare) within the hold and a little more, and no overrun on the way up.
    let back = rose.level_at(25.0);
    assert!(back <= high + 1 && back + 3 < low, "level {back} at 25 s");
    assert!(rose.worst_window(&rise, 0.0, 40.0) <= 1.10);
}

#[test]
fn it_does_not_hunt_between_levels() {
    // Budgets all along a range, jitter of ±10 %: after settling, at most one change
    // (a first cautious step back up) in 50 s.
    for budget_mbit in [1.5, 2.0, 2.7, 3.3, 4.1, 5.0, 6.0] {
        let budget = move |_: f64| budget_mbit * 1e6;
        let run = run(60.0, &budget, &|_| 1.0, 0.10);
        let changes = run.changes(10.0, 60.0);
        assert!(changes <= 1, "{budget_mbit} Mbit/s: {changes} changes");
        assert!(run.worst_window(&budget, 0.0, 60.0) <= 1.10);
    }
    // A budget that swings back and forth faster than the hold moves the level down at
    // once but up only after the hold: fewer changes than swings.
    let swinging = |t: f64| {
        if ((t / 0.5) as u64).is_multiple_of(2) {
            3e6
        } else {
            2.5e6
        }
    };
    let run = run(40.0, &swinging, &|_| 1.0, 0.05);
    assert!(
        run.changes(5.0, 40.0) <= 10,
        "{} changes",
        run.changes(5.0, 40.0)
    );
}

#[test]
fn the_gate_holds_the_budget_when_the_scene_jumps() {
    // The scene doubles in size at 15 s (the arm leaves the view, a second patient...):
    // the first frames at the old level are too big for the prediction; the window still
    // never holds more than 10 % over the budget.
    let budget = |_: f64| 3e6;
    let run = run(30.0, &budget, &|t| if t < 15.0 { 1.0 } else { 2.0 }, 0.05);
    let worst = run.worst_window(&budget, 0.0, 30.0);
    assert!(worst <= 1.10, "worst window {worst:.3}");
    assert!(run.level_at(30.0) > run.level_at(15.0));
    assert!(run.settled_after(15.0, 30.0) <= 2.0);
}

#[test]
fn video_is_served_first_and_the_cloud_takes_the_rest() {
    let ladder = QualityLadder::from_top(0.010, 0.001).unwrap();
    let mut controller = BudgetController::new(BudgetConfig::default(), ladder, 0.0).unwrap();
    controller.set_video_demand(2e6);
    let d = controller.decide(0.0);
    assert_eq!(d.video_target_bit_per_s, 2e6);
    assert!((d.cloud_target_bit_per_s - (6e6 * 0.9 - 2e6)).abs() < 1.0);
    controller.set_video_demand(f64::NAN);
    assert_eq!(controller.decide(0.1).video_target_bit_per_s, 0.0);
}

#[test]
fn bad_budgets_and_settings_are_errors() {
    let ladder = QualityLadder::from_top(0.010, 0.001).unwrap();
    let mut controller =
        BudgetController::new(BudgetConfig::default(), ladder.clone(), 0.0).unwrap();
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            controller.set_budget(1.0, bad),
            Err(BudgetError::InvalidBudget(_))
        ));
    }
    assert_eq!(controller.state(1.0).budget_bit_per_s, 6e6);
    let config = BudgetConfig {
        up_margin: 1.5,
        ..BudgetConfig::default()
    };
    assert_eq!(
        BudgetController::new(config, ladder, 0.0).err(),
        Some(BudgetError::InvalidConfig("up_margin"))
    );
}
