//! The fit itself: acquisition from scratch (initial candidates, coarse-to-fine rigid ICP,
//! then alternating ICP and shape updates) and the short warm-started refinement the
//! tracker runs per frame.

use nalgebra::{Isometry3, Point3, Vector3};

use super::FitError;
use super::cloud::{CloudOptions, PreparedCloud};
use super::icp::{self, IcpOptions, Pair, Residuals};
use super::init::{self, InitialGuess};
use super::offsets::{OffsetOptions, local_offsets};
use super::quality::{self, FitQuality, QualityLimits, Untrustworthy};
use super::shape_update::{ShapeOptions, shape_step};
use super::surface::{ModelCache, vertex_normals};
use crate::shape::ShapeModel;

/// Everything the fit can be tuned by. The defaults suit the 10 mm voxel stream of the
/// simulated (Kinect v1) ambulance.
#[derive(Debug, Clone, PartialEq)]
pub struct FitOptions {
    /// Cloud preparation (grid, local planes, minimum size).
    pub cloud: CloudOptions,
    /// Rigid ICP (metric, front selection, robustness).
    pub icp: IcpOptions,
    /// Shape update (shooting range, prior, clamp).
    pub shape: ShapeOptions,
    /// The local offsets after the statistical fit.
    pub offsets: OffsetOptions,
    /// When a fit is trustworthy.
    pub quality: QualityLimits,
    /// Acquisition: one rigid ICP iteration per gate (metres), coarse to fine, per
    /// initial candidate.
    pub acquire_gates_m: Vec<f64>,
    /// Acquisition: ICP + shape iterations after the best candidate is chosen, per
    /// length hypothesis.
    pub acquire_shape_iterations: usize,
    /// Acquisition: the torso lengths the shape iterations start from, one hypothesis
    /// each, as steps (standard deviations) along the direction in shape space that
    /// lengthens the torso most; the hypothesis whose fit has the lowest RMS residual
    /// wins. The shape update sees the length only weakly (it moves vertices along their
    /// normals, and a torso too short or too long still lies on the skin), so a fit keeps
    /// much of the length it starts with. Empty: the mean's length only.
    pub acquire_length_sd: Vec<f64>,
    /// Acquisition: after the lengths above, the best one's neighbours this far either
    /// side (standard deviations) are tried too; 0: not.
    pub acquire_length_refine_sd: f64,
    /// Acquisition: how much lower (a share of it) another length's RMS residual must be
    /// than the mean length's to win. Where the residual is flat along the length, noise
    /// decides the lowest, and a length step moves the torso's ends by about 45 mm; 0:
    /// the lowest wins outright.
    pub acquire_length_min_gain: f64,
    /// Tracking: rigid ICP iterations per frame.
    pub track_rigid_iterations: usize,
    /// Tracking: shape updates per frame.
    pub track_shape_iterations: usize,
    /// Correspondence gate for refinement and tracking, metres.
    pub refine_gate_m: f64,
}

impl Default for FitOptions {
    /// Acquisition with gates from 120 to 15 mm, then 15 shape iterations from each of 5
    /// torso lengths (-2 to +2 sd along the length direction in steps of 1, then the best
    /// one's neighbours at ±0.5; another length must beat the mean's residual by 1 %);
    /// tracking with 2
    /// ICP and 1 shape iterations per frame at a 25 mm gate.
    fn default() -> Self {
        FitOptions {
            cloud: CloudOptions::default(),
            icp: IcpOptions::default(),
            shape: ShapeOptions::default(),
            offsets: OffsetOptions::default(),
            quality: QualityLimits::default(),
            acquire_gates_m: vec![
                0.12, 0.09, 0.07, 0.06, 0.05, 0.04, 0.035, 0.03, 0.025, 0.02, 0.02, 0.015, 0.015,
            ],
            acquire_shape_iterations: 15,
            acquire_length_sd: (-2..=2).map(f64::from).collect(),
            acquire_length_refine_sd: 0.5,
            acquire_length_min_gain: 0.01,
            track_rigid_iterations: 2,
            track_shape_iterations: 1,
            refine_gate_m: 0.025,
        }
    }
}

/// A fitted model: where it lies, its shape, how good it is.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    /// The model frame in the robot base frame.
    pub robot_base_from_model: Isometry3<f64>,
    /// Shape parameters `l` (one per mode), metres (the modes are unit vectors).
    pub params: Vec<f64>,
    /// Local offsets along each vertex normal of the statistical shape, metres (empty
    /// with offsets off).
    pub offsets_m: Vec<f64>,
    /// Residuals and the trust verdict.
    pub quality: FitQuality,
}

impl Fit {
    /// The statistical shape alone (no local offsets) in the model frame, metres.
    pub fn statistical_shape_in_model(
        &self,
        model: &ShapeModel,
    ) -> Result<Vec<Point3<f64>>, FitError> {
        Ok(model.synthesize(&self.params)?)
    }

    /// The fitted surface in the model frame, metres: the statistical shape with the local
    /// offsets applied along its vertex normals (the same normals the offsets were
    /// measured along).
    pub fn shape_in_model(&self, model: &ShapeModel) -> Result<Vec<Point3<f64>>, FitError> {
        let mut shape = model.synthesize(&self.params)?;
        if self.offsets_m.len() == shape.len() {
            let normals = vertex_normals(&shape, &model.triangles);
            for ((p, n), o) in shape.iter_mut().zip(&normals).zip(&self.offsets_m) {
                *p += n * *o;
            }
        }
        Ok(shape)
    }

    /// The fitted surface in the robot base frame, metres: the model's vertices (with the
    /// local offsets) where the fit puts them on the patient.
    pub fn shape_in_robot_base(&self, model: &ShapeModel) -> Result<Vec<Point3<f64>>, FitError> {
        Ok(self
            .shape_in_model(model)?
            .iter()
            .map(|p| self.robot_base_from_model * p)
            .collect())
    }
}

/// The evolving state of one fit.
#[derive(Debug, Clone)]
pub(crate) struct State {
    pub(crate) pose: Isometry3<f64>,
    pub(crate) params: Vec<f64>,
    shape_m: Vec<Point3<f64>>,
    normals_m: Vec<Vector3<f64>>,
    offsets_m: Vec<f64>,
    pub(crate) iterations: usize,
    pub(crate) clamped: usize,
}

impl State {
    pub(crate) fn new(
        model: &ShapeModel,
        pose: Isometry3<f64>,
        params: Vec<f64>,
    ) -> Result<State, FitError> {
        let mut s = State {
            pose,
            params,
            shape_m: Vec::new(),
            normals_m: Vec::new(),
            offsets_m: Vec::new(),
            iterations: 0,
            clamped: 0,
        };
        s.refresh(model)?;
        Ok(s)
    }

    fn refresh(&mut self, model: &ShapeModel) -> Result<(), FitError> {
        self.shape_m = model.synthesize(&self.params)?;
        self.normals_m = vertex_normals(&self.shape_m, &model.triangles);
        Ok(())
    }

    fn correspond(
        &self,
        cloud: &mut PreparedCloud,
        icp: &IcpOptions,
        gate_m: f64,
        pairs: &mut Vec<Pair>,
    ) -> Residuals {
        icp::correspond(
            cloud,
            &self.shape_m,
            &self.normals_m,
            &self.pose,
            icp,
            gate_m,
            pairs,
        )
    }

    /// One rigid ICP iteration at `gate_m`.
    fn icp_iteration(
        &mut self,
        cloud: &mut PreparedCloud,
        icp: &IcpOptions,
        gate_m: f64,
        pairs: &mut Vec<Pair>,
    ) -> Result<(), FitError> {
        self.correspond(cloud, icp, gate_m, pairs);
        let delta = icp::step(pairs, icp.metric, gate_m, icp.max_step_rad)?;
        self.pose = delta * self.pose;
        self.iterations += 1;
        Ok(())
    }

    /// One shape update at `gate_m`.
    fn shape_iteration(
        &mut self,
        model: &ShapeModel,
        cache: &ModelCache,
        cloud: &mut PreparedCloud,
        options: &FitOptions,
        gate_m: f64,
    ) -> Result<(), FitError> {
        let step = shape_step(
            model,
            cache,
            cloud,
            &self.shape_m,
            &self.normals_m,
            &mut self.pose,
            &mut self.params,
            &options.icp,
            &options.shape,
            gate_m,
        )?;
        self.clamped = step.clamped;
        self.iterations += 1;
        self.refresh(model)
    }

    /// Recomputes the local offsets (or clears them when off).
    fn update_offsets(
        &mut self,
        cache: &ModelCache,
        cloud: &mut PreparedCloud,
        options: &FitOptions,
    ) {
        self.offsets_m = if options.offsets.enabled {
            local_offsets(
                cloud,
                &self.shape_m,
                &self.normals_m,
                &cache.neighbours,
                &self.pose,
                &options.icp,
                &options.offsets,
                options.refine_gate_m,
            )
        } else {
            Vec::new()
        };
    }

    /// The fit as a result, its quality measured at the refinement gate.
    pub(crate) fn result(
        &self,
        model: &ShapeModel,
        cloud: &mut PreparedCloud,
        options: &FitOptions,
        jump: Option<(f64, f64)>,
        pairs: &mut Vec<Pair>,
    ) -> Fit {
        let residuals = self.correspond(cloud, &options.icp, options.refine_gate_m, pairs);
        let reason = if self.pose.translation.vector.iter().all(|v| v.is_finite()) {
            quality::verdict(&residuals, self.clamped, jump, &options.quality)
        } else {
            Some(Untrustworthy::Diverged {
                jump_m: f64::NAN,
                jump_rad: f64::NAN,
            })
        };
        let max_param_sd = self
            .params
            .iter()
            .zip(&model.variances_m2)
            .map(|(l, b)| if *b > 0.0 { l.abs() / b.sqrt() } else { 0.0 })
            .fold(0.0, f64::max);
        let moved: Vec<f64> = self
            .offsets_m
            .iter()
            .copied()
            .filter(|o| *o != 0.0)
            .collect();
        let offset_rms_m = if moved.is_empty() {
            0.0
        } else {
            (moved.iter().map(|o| o * o).sum::<f64>() / moved.len() as f64).sqrt()
        };
        Fit {
            robot_base_from_model: self.pose,
            params: self.params.clone(),
            offsets_m: self.offsets_m.clone(),
            quality: FitQuality {
                rms_m: residuals.rms_m,
                offset_rms_m,
                inlier_share: quality::inlier_share(&residuals),
                front_vertices: residuals.front,
                correspondences: residuals.pairs,
                max_param_sd,
                clamped: self.clamped,
                iterations: self.iterations,
                cloud_points: cloud.points().len(),
                rejected_points: cloud.rejected(),
                trustworthy: reason.is_none(),
                reason,
            },
        }
    }
}

/// Acquires a fit from scratch: every initial candidate through the coarse-to-fine rigid
/// ICP, the one with the most inliers kept, then alternating ICP and shape updates.
pub(crate) fn acquire(
    model: &ShapeModel,
    cache: &ModelCache,
    cloud: &mut PreparedCloud,
    guess: &InitialGuess,
    options: &FitOptions,
    pairs: &mut Vec<Pair>,
) -> Result<State, FitError> {
    let mean = State::new(model, Isometry3::identity(), vec![0.0; model.n_modes()])?;
    let candidates = init::candidates(&model.mean_m, &mean.normals_m, cloud, guess);
    let mut best: Option<(usize, State)> = None;
    let mut last_error = None;
    for pose in candidates {
        let mut state = mean.clone();
        state.pose = pose;
        let run = options
            .acquire_gates_m
            .iter()
            .try_for_each(|&gate| state.icp_iteration(cloud, &options.icp, gate, pairs));
        if let Err(e) = run {
            last_error = Some(e);
            continue;
        }
        let inliers = state
            .correspond(cloud, &options.icp, options.refine_gate_m, pairs)
            .inliers;
        if best.as_ref().is_none_or(|(b, _)| inliers > *b) {
            best = Some((inliers, state));
        }
    }
    let Some((_, rigid)) = best else {
        return Err(last_error.unwrap_or(FitError::TooFewCorrespondences {
            found: 0,
            needed: 6,
        }));
    };
    let mut state = best_length(model, cache, cloud, rigid, options, pairs)?;
    state.update_offsets(cache, cloud, options);
    Ok(state)
}

/// Where a length hypothesis' fit counts: at least this share of the most inliers any
/// hypothesis found (a fit that slid off the torso can match a small patch well).
const MIN_HYPOTHESIS_INLIER_SHARE: f64 = 0.9;

/// One length hypothesis: `rigid` moved `sd` along the length direction, then the
/// acquisition's shape iterations; its residuals at the refinement gate.
fn length_hypothesis(
    model: &ShapeModel,
    cache: &ModelCache,
    cloud: &mut PreparedCloud,
    rigid: &State,
    sd: f64,
    options: &FitOptions,
    pairs: &mut Vec<Pair>,
) -> Result<(Residuals, State), FitError> {
    let mut state = rigid.clone();
    if let Some(step) = &cache.length_step {
        for (l, s) in state.params.iter_mut().zip(step) {
            *l += sd * s;
        }
        state.refresh(model)?;
    }
    for _ in 0..options.acquire_shape_iterations {
        state.icp_iteration(cloud, &options.icp, options.refine_gate_m, pairs)?;
        state.shape_iteration(model, cache, cloud, options, options.refine_gate_m)?;
    }
    let residuals = state.correspond(cloud, &options.icp, options.refine_gate_m, pairs);
    Ok((residuals, state))
}

/// The shape iterations from each length of `options.acquire_length_sd`, then from the
/// best one's two neighbours `options.acquire_length_refine_sd` either side; the fit with
/// the lowest RMS residual at the refinement gate among those with nearly the most
/// inliers.
fn best_length(
    model: &ShapeModel,
    cache: &ModelCache,
    cloud: &mut PreparedCloud,
    rigid: State,
    options: &FitOptions,
    pairs: &mut Vec<Pair>,
) -> Result<State, FitError> {
    let grid: &[f64] = match cache.length_step {
        Some(_) if !options.acquire_length_sd.is_empty() => &options.acquire_length_sd,
        _ => &[0.0],
    };
    let mut fits: Vec<(f64, Residuals, State)> = Vec::with_capacity(grid.len() + 2);
    let mut last_error = None;
    let mut run = |sd: f64, fits: &mut Vec<(f64, Residuals, State)>| match length_hypothesis(
        model, cache, cloud, &rigid, sd, options, pairs,
    ) {
        Ok((r, state)) => fits.push((sd, r, state)),
        Err(e) => last_error = Some(e),
    };
    for &sd in grid {
        run(sd, &mut fits);
    }
    let best = |fits: &[(f64, Residuals, State)]| {
        let most = fits.iter().map(|(_, r, _)| r.inliers).max().unwrap_or(0);
        let least = (MIN_HYPOTHESIS_INLIER_SHARE * most as f64).ceil() as usize;
        let eligible = |r: &Residuals| r.inliers >= least && r.rms_m.is_finite();
        let lowest = fits
            .iter()
            .enumerate()
            .filter(|(_, (_, r, _))| eligible(r))
            .min_by(|a, b| a.1.1.rms_m.total_cmp(&b.1.1.rms_m))
            .map(|(k, _)| k)?;
        // The mean length keeps the fit unless another is clearly better.
        let mean = fits.iter().position(|(sd, r, _)| *sd == 0.0 && eligible(r));
        match mean {
            Some(m)
                if fits[lowest].1.rms_m
                    > fits[m].1.rms_m * (1.0 - options.acquire_length_min_gain) =>
            {
                Some(m)
            }
            _ => Some(lowest),
        }
    };
    let refine = options.acquire_length_refine_sd;
    if grid.len() > 1
        && refine > 0.0
        && let Some(k) = best(&fits)
    {
        let centre = fits[k].0;
        for sd in [centre - refine, centre + refine] {
            if !fits.iter().any(|f| (f.0 - sd).abs() < 1e-9) {
                run(sd, &mut fits);
            }
        }
    }
    match best(&fits) {
        Some(k) => Ok(fits.swap_remove(k).2),
        None => Err(last_error.unwrap_or(FitError::TooFewCorrespondences {
            found: 0,
            needed: 6,
        })),
    }
}

/// The tracker's per-frame refinement, warm-started from `state`.
pub(crate) fn refine(
    model: &ShapeModel,
    cache: &ModelCache,
    cloud: &mut PreparedCloud,
    state: &mut State,
    options: &FitOptions,
    pairs: &mut Vec<Pair>,
) -> Result<(), FitError> {
    state.iterations = 0;
    for _ in 0..options.track_rigid_iterations {
        state.icp_iteration(cloud, &options.icp, options.refine_gate_m, pairs)?;
    }
    for _ in 0..options.track_shape_iterations {
        state.shape_iteration(model, cache, cloud, options, options.refine_gate_m)?;
    }
    state.update_offsets(cache, cloud, options);
    Ok(())
}

/// Fits `model` to one cloud (robot base frame, metres; NaN points are dropped) from
/// scratch. For a stream, use a [`super::Tracker`], which warm-starts each frame.
pub fn fit_cloud(
    model: &ShapeModel,
    cloud_m: &[[f32; 3]],
    guess: &InitialGuess,
    options: &FitOptions,
) -> Result<Fit, FitError> {
    let cache = ModelCache::new(model)?;
    let mut cloud = PreparedCloud::new(cloud_m, &options.cloud)?;
    let mut pairs = Vec::new();
    let state = acquire(model, &cache, &mut cloud, guess, options, &mut pairs)?;
    Ok(state.result(model, &mut cloud, options, None, &mut pairs))
}
