//! The uplink budget's shell: [`UplinkBudget`], the handle that sets the budget at run time
//! from any thread and reads its state, and [`UplinkGovernor`], which the perception thread
//! (or a benchmark on virtual time) calls around each frame to feed the sans-IO
//! [`BudgetController`] the bytes actually published and apply its decision to the
//! pipeline.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError};

use teleecho_cloud::UplinkBudgetMeta;

use crate::budget::{
    BudgetConfig, BudgetController, BudgetError, BudgetState, Decision, LadderError, QualityLadder,
    Stream,
};
use crate::data_plane::PublishedBytes;
use crate::perception::{EncodedFrame, Perception};

/// Why the uplink budget cannot run with these settings.
#[derive(Debug, thiserror::Error)]
pub enum UplinkError {
    /// The configured voxel or step makes no ladder.
    #[error(transparent)]
    Ladder(#[from] LadderError),
    /// The budget or a controller setting is out of range.
    #[error(transparent)]
    Budget(#[from] BudgetError),
}

/// Sets the uplink budget at run time and reads what the controller did with it. Cheap to
/// clone; the perception thread picks a new budget up before its next frame.
#[derive(Debug, Clone)]
pub struct UplinkBudget {
    bit_per_s: Arc<AtomicU64>,
    state: Arc<Mutex<Option<BudgetState>>>,
}

impl UplinkBudget {
    /// A handle starting at `bit_per_s`.
    pub fn new(bit_per_s: f64) -> Result<UplinkBudget, BudgetError> {
        check(bit_per_s)?;
        Ok(UplinkBudget {
            bit_per_s: Arc::new(AtomicU64::new(bit_per_s.to_bits())),
            state: Arc::default(),
        })
    }

    /// Changes the budget (cloud, video and telemetry together), bit/s.
    pub fn set_bit_per_s(&self, bit_per_s: f64) -> Result<(), BudgetError> {
        check(bit_per_s)?;
        self.bit_per_s.store(bit_per_s.to_bits(), Ordering::Relaxed);
        Ok(())
    }

    /// The budget asked for, bit/s.
    pub fn bit_per_s(&self) -> f64 {
        f64::from_bits(self.bit_per_s.load(Ordering::Relaxed))
    }

    /// The controller's state after the last frame (`None` before the first).
    pub fn state(&self) -> Option<BudgetState> {
        *self.state.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

fn check(bit_per_s: f64) -> Result<(), BudgetError> {
    if bit_per_s.is_finite() && bit_per_s > 0.0 {
        Ok(())
    } else {
        Err(BudgetError::InvalidBudget(bit_per_s))
    }
}

/// Drives the [`BudgetController`] around a [`Perception`]: before a frame it reads the
/// budget handle and the telemetry counter and sets the cloud's quality; after, it stamps
/// the budget's state into the metadata and says whether the frame may go out.
pub struct UplinkGovernor {
    controller: BudgetController,
    handle: UplinkBudget,
    telemetry: Option<PublishedBytes>,
    telemetry_seen: u64,
    decision: Option<Decision>,
}

impl UplinkGovernor {
    /// A governor for a pipeline whose configured (finest) voxel and step are
    /// `voxel_m` and `precision_m`, starting at `now_s` with the budget of `handle`.
    /// `telemetry` counts the telemetry bytes that share the uplink.
    pub fn new(
        config: &BudgetConfig,
        voxel_m: f64,
        precision_m: f64,
        handle: UplinkBudget,
        telemetry: Option<PublishedBytes>,
        now_s: f64,
    ) -> Result<UplinkGovernor, UplinkError> {
        let ladder = QualityLadder::from_top(voxel_m, precision_m)?;
        let config = BudgetConfig {
            budget_bit_per_s: handle.bit_per_s(),
            ..config.clone()
        };
        let controller = BudgetController::new(config, ladder, now_s)?;
        let telemetry_seen = telemetry.as_ref().map_or(0, PublishedBytes::total);
        Ok(UplinkGovernor {
            controller,
            handle,
            telemetry,
            telemetry_seen,
            decision: None,
        })
    }

    /// The controller, for a caller that feeds other streams itself (a benchmark's
    /// simulated telemetry, later the video).
    pub fn controller_mut(&mut self) -> &mut BudgetController {
        &mut self.controller
    }

    /// Before the next frame at `now_s`: takes in the budget and the telemetry sent since
    /// the last call, decides, and sets `perception` to the chosen quality.
    pub fn before_frame(&mut self, now_s: f64, perception: &mut Perception) -> Decision {
        // The handle only ever holds a valid budget.
        let _ = self.controller.set_budget(now_s, self.handle.bit_per_s());
        if let Some(telemetry) = &self.telemetry {
            let total = telemetry.total();
            let sent = total.saturating_sub(self.telemetry_seen);
            self.telemetry_seen = total;
            if sent > 0 {
                self.controller.record(now_s, Stream::Telemetry, sent);
            }
        }
        let decision = self.controller.decide(now_s);
        if self.decision.is_none_or(|d| d.level != decision.level) {
            perception.set_quality(decision.level, &decision.quality);
        }
        self.decision = Some(decision);
        decision
    }

    /// After the frame was made at `now_s`: writes the budget section into its metadata
    /// and returns the bytes it would put on the uplink (payload and metadata) if it may
    /// go out, `None` if it must be held back.
    pub fn admit(&mut self, now_s: f64, frame: &mut EncodedFrame) -> Option<u64> {
        let state = self.controller.state(now_s);
        frame.meta.budget = Some(budget_meta(&state));
        let meta_bytes = frame.meta.to_json_bytes().map_or(0, |json| json.len());
        let bytes = (frame.payload.len() + meta_bytes) as u64;
        self.controller.admit(now_s, bytes).then_some(bytes)
    }

    /// The frame admitted at `now_s` went out with `bytes`.
    pub fn published(&mut self, now_s: f64, bytes: u64) {
        let level = self.decision.map_or(0, |d| d.level);
        self.controller.frame_published(now_s, level, bytes);
        let state = self.controller.state(now_s);
        *self
            .handle
            .state
            .lock()
            .unwrap_or_else(PoisonError::into_inner) = Some(state);
    }

    /// The controller's state at `now_s`.
    pub fn state(&mut self, now_s: f64) -> BudgetState {
        self.controller.state(now_s)
    }
}

/// The metadata's budget section for `state`.
pub fn budget_meta(state: &BudgetState) -> UplinkBudgetMeta {
    UplinkBudgetMeta {
        budget_bit_per_s: state.budget_bit_per_s,
        measured_bit_per_s: state.measured_bit_per_s,
        cloud_target_bit_per_s: state.cloud_target_bit_per_s,
        level: u32::try_from(state.level).unwrap_or(u32::MAX),
        levels: u32::try_from(state.levels).unwrap_or(u32::MAX),
        frames_held: state.frames_held,
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, reason = "tests")]
mod tests {
    use super::*;

    #[test]
    fn the_handle_takes_only_valid_budgets_and_shares_them() {
        let handle = UplinkBudget::new(6e6).unwrap();
        let other = handle.clone();
        other.set_bit_per_s(2e6).unwrap();
        assert_eq!(handle.bit_per_s(), 2e6);
        for bad in [0.0, -2e6, f64::NAN, f64::INFINITY] {
            assert!(handle.set_bit_per_s(bad).is_err());
        }
        assert_eq!(handle.bit_per_s(), 2e6);
        assert!(UplinkBudget::new(0.0).is_err());
        assert_eq!(handle.state(), None);
    }

    #[test]
    fn the_metadata_section_carries_the_state() {
        let meta = budget_meta(&BudgetState {
            budget_bit_per_s: 2e6,
            measured_bit_per_s: 1.5e6,
            cloud_target_bit_per_s: 1.4e6,
            level: 7,
            levels: 18,
            frames_held: 1,
            changes: 3,
        });
        assert_eq!((meta.level, meta.levels, meta.frames_held), (7, 18, 1));
        assert!(meta.validate().is_ok());
    }
}
