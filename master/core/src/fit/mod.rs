//! Fitting and tracking the statistical shape model to the live point cloud (Zhang et al.
//! section III.C, made fast).
//!
//! Inputs: a [`ShapeModel`](crate::shape::ShapeModel) (model frame: bed-like, z up, y to
//! the head) and the streamed cloud in the robot base frame (metres). The robot base
//! relates to the bed by a turn about z and a translation, so the fit finds the yaw itself.
//!
//! Pipeline:
//! 1. [`PreparedCloud`]: NaN and absurd points dropped, a uniform grid for
//!    nearest-neighbour search, local PCA planes computed only where the model matches.
//! 2. Initial alignment ([`InitialGuess`]): from the cloud's long horizontal axis both
//!    ways round (or a user-given point or pose), each candidate through coarse-to-fine
//!    rigid ICP; the one with the most inliers wins.
//! 3. Rigid ICP ([`IcpMetric`]: point-to-plane by default, point-to-point available) of
//!    the model's camera-facing vertices, robust by a distance gate, a normal-agreement
//!    test and Tukey weights (bed edges, arms, the robot arm).
//! 4. Shape update by normal shooting on the camera-visible surface (the front and the
//!    flanks as far as the side cameras see them, [`IcpOptions::min_up_normal`]), Procrustes
//!    (`teleecho_geometry::fit_rigid_weighted`), weighted projection with the model's
//!    prior, clamp to ±3 sd, synthesis; alternated with ICP. Acquisition runs it from
//!    several torso lengths (steps along the shape-space direction that lengthens the
//!    model most) and keeps the fit with the lowest residual: the update moves vertices
//!    along their normals, so it hardly changes the length it starts from. Then a
//!    smoothed local offset along the normal where the cameras see the skin
//!    ([`OffsetOptions`]), for what the modes cannot express.
//! 5. [`Tracker`]: each frame warm-starts from the last pose and shape; [`FitQuality`]
//!    says how good the fit is and whether to trust it.
//!
//! Sans-IO: pure functions and structs over data, no clock.

mod cloud;
mod fitter;
mod grid;
mod icp;
mod init;
mod normals;
mod offsets;
mod quality;
mod shape_update;
mod surface;
mod tracker;

pub use cloud::{CloudOptions, PreparedCloud};
pub use fitter::{Fit, FitOptions, fit_cloud};
pub use icp::{IcpMetric, IcpOptions};
pub use init::InitialGuess;
pub use normals::{LocalPlane, fit_plane};
pub use offsets::OffsetOptions;
pub use quality::{FitQuality, QualityLimits, Untrustworthy};
pub use shape_update::ShapeOptions;
pub use surface::vertex_normals;
pub use tracker::{TrackMode, Tracker};

use thiserror::Error;

/// Why a fit could not be computed at all (a poor fit is not an error: see
/// [`FitQuality::trustworthy`]).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FitError {
    /// The cloud has too few valid (finite) points.
    #[error("the cloud has {valid} valid points, the fit needs {needed}")]
    TooFewPoints {
        /// Finite points in the cloud.
        valid: usize,
        /// The least the fit accepts.
        needed: usize,
    },
    /// Too few model vertices found a cloud point to solve a step.
    #[error("{found} correspondences, at least {needed} needed")]
    TooFewCorrespondences {
        /// Correspondences with positive weight.
        found: usize,
        /// The least a step needs.
        needed: usize,
    },
    /// The model cannot be fitted (inconsistent, or no triangles).
    #[error("the shape model cannot be fitted: {0}")]
    InvalidModel(&'static str),
    /// The model or a shape vector is inconsistent.
    #[error(transparent)]
    Shape(#[from] crate::shape::ShapeError),
    /// A rigid alignment failed (degenerate correspondences).
    #[error("rigid alignment failed: {0}")]
    Rigid(#[from] teleecho_geometry::RigidFitError),
    /// A linear system was singular or gave non-finite values.
    #[error("degenerate fit: {0}")]
    Degenerate(&'static str),
    /// An option is out of range.
    #[error("invalid fit options: {0}")]
    InvalidOptions(&'static str),
}
