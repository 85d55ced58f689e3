//! [`Tracker`]: the fit following the live stream. The first frame (and any frame after
//! the fit was lost) acquires from scratch; every other frame warm-starts from the last
//! pose and shape and runs a few iterations, so the model follows breathing and small
//! patient motion at the stream's rate.

use std::sync::Arc;

use super::FitError;
use super::cloud::PreparedCloud;
use super::fitter::{Fit, FitOptions, State, acquire, refine};
use super::icp::Pair;
use super::init::InitialGuess;
use super::quality::Untrustworthy;
use super::surface::ModelCache;
use crate::shape::ShapeModel;

/// How the last update was computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrackMode {
    /// From scratch (first frame, after a reset or a lost fit).
    Acquired,
    /// Warm-started from the previous frame.
    Tracked,
}

/// Follows the patient frame by frame (sans-IO: frames are passed in, nothing is timed).
#[derive(Debug, Clone)]
pub struct Tracker {
    model: Arc<ShapeModel>,
    cache: ModelCache,
    options: FitOptions,
    guess: InitialGuess,
    state: Option<State>,
    last: Option<Fit>,
    mode: TrackMode,
    pairs: Vec<Pair>,
}

impl Tracker {
    /// A tracker for `model` (checked here) with `options`; it acquires from the cloud
    /// alone unless [`Tracker::set_initial_guess`] says otherwise.
    pub fn new(model: Arc<ShapeModel>, options: FitOptions) -> Result<Tracker, FitError> {
        let cache = ModelCache::new(&model)?;
        Ok(Tracker {
            model,
            cache,
            options,
            guess: InitialGuess::Auto,
            state: None,
            last: None,
            mode: TrackMode::Acquired,
            pairs: Vec::new(),
        })
    }

    /// Where the next acquisition starts (e.g. a point the operator clicked); takes
    /// effect at the next acquisition ([`Tracker::reset`] forces one).
    pub fn set_initial_guess(&mut self, guess: InitialGuess) {
        self.guess = guess;
    }

    /// Forgets the fit: the next update acquires from scratch.
    pub fn reset(&mut self) {
        self.state = None;
    }

    /// The last result, if any.
    pub fn last(&self) -> Option<&Fit> {
        self.last.as_ref()
    }

    /// How the last result was computed.
    pub fn mode(&self) -> TrackMode {
        self.mode
    }

    /// The model tracked.
    pub fn model(&self) -> &Arc<ShapeModel> {
        &self.model
    }

    /// Fits the next frame (robot base frame, metres; NaN points dropped). A cloud with
    /// too few valid points is an error that leaves the tracked state alone; a cloud the
    /// fit finds nothing to match in is an error too, and the next frame acquires from
    /// scratch; a fit that comes out diverged or with too few inliers is returned marked
    /// untrustworthy, and the next frame acquires from scratch.
    pub fn update(&mut self, cloud_m: &[[f32; 3]]) -> Result<&Fit, FitError> {
        let mut cloud = PreparedCloud::new(cloud_m, &self.options.cloud)?;
        let previous = self.state.clone();
        let (state, jump) = match previous {
            Some(mut state) => {
                let before = state.pose;
                let refined = refine(
                    &self.model,
                    &self.cache,
                    &mut cloud,
                    &mut state,
                    &self.options,
                    &mut self.pairs,
                );
                if let Err(e) = refined {
                    // The patient is not where the fit was: start over next frame.
                    self.state = None;
                    return Err(e);
                }
                let change = before.inverse() * state.pose;
                self.mode = TrackMode::Tracked;
                (
                    state,
                    Some((change.translation.vector.norm(), change.rotation.angle())),
                )
            }
            None => {
                let state = acquire(
                    &self.model,
                    &self.cache,
                    &mut cloud,
                    &self.guess,
                    &self.options,
                    &mut self.pairs,
                )?;
                self.mode = TrackMode::Acquired;
                (state, None)
            }
        };
        let fit = state.result(
            &self.model,
            &mut cloud,
            &self.options,
            jump,
            &mut self.pairs,
        );
        let lost = matches!(
            fit.quality.reason,
            Some(Untrustworthy::Diverged { .. } | Untrustworthy::TooFewInliers { .. })
        );
        self.state = if lost { None } else { Some(state) };
        Ok(self.last.insert(fit))
    }
}
