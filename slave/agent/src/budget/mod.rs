//! The uplink budget: everything the agent publishes (cloud, telemetry, later the
//! ultrasound video) is held to one configured rate by adapting the cloud's voxel size,
//! precision and region. [`BudgetController`] is the sans-IO core (bytes sent and time in,
//! settings out), [`QualityLadder`] the settings it chooses between, [`RateWindow`] the
//! sliding window it measures with; the perception thread drives it
//! ([`crate::uplink`]).

mod controller;
mod ladder;
#[cfg(test)]
mod tests;
mod window;

pub use controller::{
    BudgetConfig, BudgetController, BudgetError, BudgetState, DEFAULT_BUDGET_BIT_PER_S, Decision,
    MBIT,
};
pub use ladder::{LadderError, MAX_PRECISION_M, MAX_VOXEL_M, QualityLadder, QualityLevel};
pub use window::{RateWindow, Stream};
