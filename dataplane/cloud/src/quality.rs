//! The frame metadata's optional quality and uplink-budget sections (version 1, added
//! fields: a reader that does not know them ignores them, a frame without them parses).
//!
//! ```json
//! "quality":{"points":3604,"voxel_m":0.0161,"precision_m":0.0021,
//!            "region_half_extent_m":[0.4,0.55,0.2],"level":5},
//! "budget":{"budget_bit_per_s":2000000.0,"measured_bit_per_s":1810000.0,
//!           "cloud_target_bit_per_s":1420000.0,"level":5,"levels":18,"frames_held":0}
//! ```
//!
//! `quality` says what the cloud is worth: how many points, how coarse the voxel grid
//! and the largest quantisation step it was coded with, the region of interest it covers.
//! `budget` says why: the uplink budget the agent holds (cloud, video and telemetry
//! together), the rate it measured over its sliding window of published bytes, the share
//! left for the cloud, and the quality level chosen (0 is the configured, finest setting).

use serde::{Deserialize, Serialize};

use crate::error::MetaError;
use crate::params::MAX_POINTS;

/// What the cloud of one frame is worth.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CloudQuality {
    /// Points sent (after downsampling).
    pub points: u64,
    /// Voxel edge of the downsampling, metres.
    pub voxel_m: f64,
    /// Largest quantisation step allowed to the codec, metres (the codec section's
    /// `step_m` is the step used).
    pub precision_m: f64,
    /// Half the region of interest's size along the bed's axes, metres.
    pub region_half_extent_m: [f64; 3],
    /// The quality level (0: the configured, finest setting; higher is coarser).
    pub level: u32,
}

/// The uplink budget's state when the frame was published.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UplinkBudgetMeta {
    /// The budget for everything the agent publishes (cloud, video, telemetry), bit/s.
    pub budget_bit_per_s: f64,
    /// What the agent published over its sliding window, all streams, bit/s.
    pub measured_bit_per_s: f64,
    /// The cloud's share of the budget after telemetry, video and headroom, bit/s.
    pub cloud_target_bit_per_s: f64,
    /// The quality level in use (as [`CloudQuality::level`]).
    pub level: u32,
    /// How many quality levels there are.
    pub levels: u32,
    /// Frames held back so far because publishing them would have overrun the budget.
    pub frames_held: u64,
}

fn finite_non_negative(value: f64, field: &'static str) -> Result<(), MetaError> {
    if !value.is_finite() {
        return Err(MetaError::NonFinite { field });
    }
    if value < 0.0 {
        return Err(MetaError::InvalidQuality(field));
    }
    Ok(())
}

impl CloudQuality {
    /// Checks that sizes are finite and positive and the point count within the limit.
    pub fn validate(&self) -> Result<(), MetaError> {
        for (value, field) in [(self.voxel_m, "voxel_m"), (self.precision_m, "precision_m")] {
            finite_non_negative(value, field)?;
            if value == 0.0 {
                return Err(MetaError::InvalidQuality(field));
            }
        }
        for value in self.region_half_extent_m {
            finite_non_negative(value, "region_half_extent_m")?;
        }
        if self.points > MAX_POINTS as u64 {
            return Err(MetaError::InvalidQuality("points"));
        }
        Ok(())
    }
}

impl UplinkBudgetMeta {
    /// Checks that the rates are finite and not negative and the level in range.
    pub fn validate(&self) -> Result<(), MetaError> {
        finite_non_negative(self.budget_bit_per_s, "budget_bit_per_s")?;
        finite_non_negative(self.measured_bit_per_s, "measured_bit_per_s")?;
        finite_non_negative(self.cloud_target_bit_per_s, "cloud_target_bit_per_s")?;
        if self.level >= self.levels {
            return Err(MetaError::InvalidQuality("level"));
        }
        Ok(())
    }
}
