//! [`BudgetController`]: the sans-IO core that holds the uplink to a budget by choosing the
//! cloud's quality level. Its inputs are the bytes actually published (cloud frames,
//! telemetry, later video), each with the time it was sent, and the budget; its outputs
//! are the level for the next frame, whether a frame may go out at all, and the video's
//! share. No clock, no I/O: the perception thread, the benchmark and the tests call it with
//! their own time.
//!
//! How it decides, once per frame:
//! * it learns the scene's size from the frames it is told about (bytes over the ladder's
//!   relative cost, smoothed), and predicts any level's rate as that times the level's
//!   cost times the frame rate;
//! * the cloud's target is the budget less a headroom, less the telemetry measured over
//!   the window, less the video's share;
//! * **down at once**: when the current level's predicted rate exceeds the target (or the
//!   window measured more than the budget less half the headroom), it moves to the finest
//!   level predicted to fit;
//! * **up slowly**: only to a level predicted to fit within `up_margin` of the target,
//!   and only after that has held for `up_hold_s` since the last change. The gap between
//!   the two thresholds is wider than one level's step, so noise in the frame sizes does
//!   not make it hunt; an upgrade undone within the hold doubles the next hold (up to
//!   `max_up_hold_s`);
//! * a **gate** holds back a frame that would make the window's bytes exceed what the
//!   budget allowed over it, the last resort when the prediction is wrong.

use thiserror::Error;

use super::ladder::{QualityLadder, QualityLevel};
use super::window::{RateWindow, Stream};

/// How the controller behaves.
#[derive(Debug, Clone, PartialEq)]
pub struct BudgetConfig {
    /// The budget for everything the agent publishes, bit/s.
    pub budget_bit_per_s: f64,
    /// The sliding window the rate is measured over, seconds.
    pub window_s: f64,
    /// Share of the budget left unused, against frame-size noise.
    pub headroom: f64,
    /// A finer level is chosen only if predicted within this share of the target.
    pub up_margin: f64,
    /// How long a finer level must be predicted to fit before it is chosen, seconds.
    pub up_hold_s: f64,
    /// The longest the hold grows to after upgrades that did not last, seconds.
    pub max_up_hold_s: f64,
    /// Smoothing of the scene size learned from each frame (0..1, higher is faster).
    pub size_smoothing: f64,
    /// The frame rate assumed before frames arrive, hertz.
    pub nominal_frame_rate_hz: f64,
}

/// Megabit in bit.
pub const MBIT: f64 = 1e6;
/// The default budget: cloud, video and telemetry together.
pub const DEFAULT_BUDGET_BIT_PER_S: f64 = 6.0 * MBIT;

impl Default for BudgetConfig {
    /// 6 Mbit/s over a 1 s window, 10 % headroom, up at 80 % of the target after 2 s.
    fn default() -> BudgetConfig {
        BudgetConfig {
            budget_bit_per_s: DEFAULT_BUDGET_BIT_PER_S,
            window_s: 1.0,
            headroom: 0.10,
            up_margin: 0.80,
            up_hold_s: 2.0,
            max_up_hold_s: 16.0,
            size_smoothing: 0.3,
            nominal_frame_rate_hz: 30.0,
        }
    }
}

/// Why a budget or configuration was refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum BudgetError {
    /// A budget that is not a positive, finite rate.
    #[error("the uplink budget must be a positive rate, got {0} bit/s")]
    InvalidBudget(f64),
    /// A configuration value out of its range (the field named).
    #[error("budget setting {0} is out of range")]
    InvalidConfig(&'static str),
}

/// What the controller decided for the next frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    /// The quality level (index into the ladder; 0 the finest).
    pub level: usize,
    /// Its settings.
    pub quality: QualityLevel,
    /// The cloud's share of the budget, bit/s.
    pub cloud_target_bit_per_s: f64,
    /// The video's share (what a video encoder should aim at), bit/s; 0 without video.
    pub video_target_bit_per_s: f64,
}

/// The controller's state, for metadata, logs and the console.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BudgetState {
    /// The budget in force, bit/s.
    pub budget_bit_per_s: f64,
    /// All streams over the window, bit/s.
    pub measured_bit_per_s: f64,
    /// The cloud's share, bit/s.
    pub cloud_target_bit_per_s: f64,
    /// The level in use.
    pub level: usize,
    /// Levels in the ladder.
    pub levels: usize,
    /// Frames the gate held back so far.
    pub frames_held: u64,
    /// Level changes so far.
    pub changes: u64,
}

/// The sans-IO uplink budget controller (see the module documentation).
#[derive(Debug, Clone)]
pub struct BudgetController {
    config: BudgetConfig,
    ladder: QualityLadder,
    window: RateWindow,
    level: usize,
    /// Bytes per unit of the ladder's relative cost, learned from the frames.
    scene_bytes_per_cost: Option<f64>,
    frame_interval_s: f64,
    last_offer_s: Option<f64>,
    last_change_s: f64,
    last_budget_change_s: f64,
    last_change_was_up: bool,
    up_ok_since_s: Option<f64>,
    up_hold_s: f64,
    video_demand_bit_per_s: f64,
    cloud_target_bit_per_s: f64,
    frames_held: u64,
    changes: u64,
}

impl BudgetController {
    /// A controller over `ladder` starting at its finest level at `now_s`.
    pub fn new(
        config: BudgetConfig,
        ladder: QualityLadder,
        now_s: f64,
    ) -> Result<BudgetController, BudgetError> {
        check_budget(config.budget_bit_per_s)?;
        let checks = [
            (
                config.window_s > 0.0 && config.window_s.is_finite(),
                "window_s",
            ),
            ((0.0..0.9).contains(&config.headroom), "headroom"),
            (
                config.up_margin > 0.0 && config.up_margin < 1.0,
                "up_margin",
            ),
            (
                config.up_hold_s >= 0.0 && config.up_hold_s.is_finite(),
                "up_hold_s",
            ),
            (config.max_up_hold_s >= config.up_hold_s, "max_up_hold_s"),
            (
                config.size_smoothing > 0.0 && config.size_smoothing <= 1.0,
                "size_smoothing",
            ),
            (
                config.nominal_frame_rate_hz > 0.0 && config.nominal_frame_rate_hz.is_finite(),
                "nominal_frame_rate_hz",
            ),
            (!ladder.is_empty(), "ladder"),
        ];
        if let Some((_, field)) = checks.iter().find(|(ok, _)| !ok) {
            return Err(BudgetError::InvalidConfig(field));
        }
        Ok(BudgetController {
            window: RateWindow::new(config.window_s, now_s, config.budget_bit_per_s),
            frame_interval_s: 1.0 / config.nominal_frame_rate_hz,
            up_hold_s: config.up_hold_s,
            cloud_target_bit_per_s: config.budget_bit_per_s * (1.0 - config.headroom),
            config,
            ladder,
            level: 0,
            scene_bytes_per_cost: None,
            last_offer_s: None,
            last_change_s: now_s,
            last_budget_change_s: now_s,
            last_change_was_up: false,
            up_ok_since_s: None,
            video_demand_bit_per_s: 0.0,
            frames_held: 0,
            changes: 0,
        })
    }

    /// The ladder.
    pub fn ladder(&self) -> &QualityLadder {
        &self.ladder
    }

    /// The budget is `bit_per_s` from `now_s` on.
    pub fn set_budget(&mut self, now_s: f64, bit_per_s: f64) -> Result<(), BudgetError> {
        check_budget(bit_per_s)?;
        if bit_per_s != self.window.budget_bit_per_s() {
            self.window.set_budget(now_s, bit_per_s);
            self.last_budget_change_s = now_s;
            self.up_ok_since_s = None;
        }
        Ok(())
    }

    /// The hook for the ultrasound video: the rate its encoder wants, bit/s (0: no video).
    /// The video is served first; [`Decision::video_target_bit_per_s`] is what it gets.
    pub fn set_video_demand(&mut self, bit_per_s: f64) {
        self.video_demand_bit_per_s = if bit_per_s.is_finite() {
            bit_per_s.max(0.0)
        } else {
            0.0
        };
    }

    /// Counts `bytes` of `stream` published at `now_s` (cloud frames go through
    /// [`frame_published`](Self::frame_published) instead, which also learns from them).
    pub fn record(&mut self, now_s: f64, stream: Stream, bytes: u64) {
        self.window.record(now_s, stream, bytes);
    }

    /// Whether a frame of `bytes` may go out at `now_s`: it may unless the window would
    /// then hold more than the budget allowed over it. Counts the frame as offered either
    /// way (for the frame rate) and a refused one as held.
    pub fn admit(&mut self, now_s: f64, bytes: u64) -> bool {
        self.note_offer(now_s);
        self.window.expire(now_s);
        let after = (self.window.all_bytes() + bytes) as f64;
        let admitted = after <= self.window.allowance_bytes(now_s);
        if !admitted {
            self.frames_held += 1;
        }
        admitted
    }

    /// A frame of `bytes` coded at `level` went out at `now_s`.
    pub fn frame_published(&mut self, now_s: f64, level: usize, bytes: u64) {
        self.window.record(now_s, Stream::Cloud, bytes);
        let per_cost = bytes as f64 / self.ladder.relative_cost(level);
        let alpha = self.config.size_smoothing;
        self.scene_bytes_per_cost = Some(match self.scene_bytes_per_cost {
            Some(old) => old + alpha * (per_cost - old),
            None => per_cost,
        });
    }

    fn note_offer(&mut self, now_s: f64) {
        if let Some(last) = self.last_offer_s {
            let dt = (now_s - last).clamp(0.0, 1.0);
            self.frame_interval_s += 0.1 * (dt - self.frame_interval_s);
            self.frame_interval_s = self.frame_interval_s.max(1e-3);
        }
        self.last_offer_s = Some(now_s);
    }

    /// The predicted cloud rate at `level`, bit/s (`None` before the first frame).
    pub fn predicted_bit_per_s(&self, level: usize) -> Option<f64> {
        let per_cost = self.scene_bytes_per_cost?;
        Some(per_cost * self.ladder.relative_cost(level) * 8.0 / self.frame_interval_s)
    }

    /// Chooses the level for the next frame at `now_s`.
    pub fn decide(&mut self, now_s: f64) -> Decision {
        self.window.expire(now_s);
        let budget = self.window.budget_bit_per_s();
        let usable = budget * (1.0 - self.config.headroom);
        let others = self.window.rate_bit_per_s(Stream::Telemetry);
        let video = self.video_demand_bit_per_s.min((usable - others).max(0.0));
        let target = (usable - others - video).max(0.0);
        self.cloud_target_bit_per_s = target;
        let Some(current) = self.predicted_bit_per_s(self.level) else {
            return self.decision(video);
        };
        let last = self.ladder.len() - 1;
        let measured_over =
            self.window.all_rate_bit_per_s() > budget * (1.0 - self.config.headroom / 2.0);
        // The window speaks for the current level and budget only once it holds nothing
        // sent before either changed.
        let settled =
            now_s - self.last_change_s.max(self.last_budget_change_s) >= self.window.window_s();
        if current > target || (measured_over && settled) {
            let fits = (self.level..=last).find(|&l| {
                self.predicted_bit_per_s(l)
                    .is_some_and(|rate| rate <= target)
            });
            // The window's own verdict moves at least one level even if the model
            // thinks the current one fits.
            let next = match fits {
                Some(l) if l > self.level => l,
                _ => (self.level + 1).min(last),
            };
            if next != self.level {
                if self.last_change_was_up && now_s - self.last_change_s < self.up_hold_s {
                    self.up_hold_s = (self.up_hold_s * 2.0).min(self.config.max_up_hold_s);
                }
                self.change(now_s, next, false);
            }
            self.up_ok_since_s = None;
            return self.decision(video);
        }
        let up_limit = target * self.config.up_margin;
        let candidate = (0..self.level).find(|&l| {
            self.predicted_bit_per_s(l)
                .is_some_and(|rate| rate <= up_limit)
        });
        match candidate {
            Some(l) => {
                let since = *self.up_ok_since_s.get_or_insert(now_s);
                if now_s - since >= self.up_hold_s && now_s - self.last_change_s >= self.up_hold_s {
                    self.change(now_s, l, true);
                    self.up_ok_since_s = None;
                }
            }
            None => self.up_ok_since_s = None,
        }
        // A level that has lasted twice the base hold earns the base hold back.
        if now_s - self.last_change_s >= 2.0 * self.config.max_up_hold_s {
            self.up_hold_s = self.config.up_hold_s;
        }
        self.decision(video)
    }

    fn change(&mut self, now_s: f64, level: usize, up: bool) {
        self.level = level;
        self.last_change_s = now_s;
        self.last_change_was_up = up;
        self.changes += 1;
    }

    fn decision(&self, video: f64) -> Decision {
        Decision {
            level: self.level,
            quality: self.ladder.level(self.level),
            cloud_target_bit_per_s: self.cloud_target_bit_per_s,
            video_target_bit_per_s: video,
        }
    }

    /// The state as of the last call, with the window measured at `now_s`.
    pub fn state(&mut self, now_s: f64) -> BudgetState {
        self.window.expire(now_s);
        BudgetState {
            budget_bit_per_s: self.window.budget_bit_per_s(),
            measured_bit_per_s: self.window.all_rate_bit_per_s(),
            cloud_target_bit_per_s: self.cloud_target_bit_per_s,
            level: self.level,
            levels: self.ladder.len(),
            frames_held: self.frames_held,
            changes: self.changes,
        }
    }
}

fn check_budget(bit_per_s: f64) -> Result<(), BudgetError> {
    if bit_per_s.is_finite() && bit_per_s > 0.0 {
        Ok(())
    } else {
        Err(BudgetError::InvalidBudget(bit_per_s))
    }
}
