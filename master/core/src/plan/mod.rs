//! Landing poses and collision-free circular-arc probe plans, everything in the robot base
//! frame (metres, radians), sans-IO.
//!
//! The pipeline for one target:
//! 1. [`landing_pose`] (Ma et al. II.B): the live-cloud surface point under the target, the
//!    patch-method normal, the probe rotation ([`ProbeOrientation`] relative to a
//!    [`BodyFrame`]; cardiac priors from Hao et al. in [`CardiacView`]) and the entry pose.
//! 2. [`ObstacleSet`]: the fitted model's triangles and the live cloud's points in a grid,
//!    the clearance oracle for the probe as a body ([`ProbeBody`]).
//! 3. [`plan_landing`] (Zhang et al. III.D): the circle through start, a middle point above
//!    the torso and the end of the approach, the middle searched upward until the arc clears
//!    by the margin within the arm's reach ([`ReachModel`], [`ReachShell`]); timed by
//!    trapezoids ([`Trapezoid`]); a [`teleecho_protocol::Plan`] with its [`PlanSummary`]
//!    (length, duration, least clearance, hash) for the operator, or a [`PlanRefusal`].
//! 4. [`TargetGoal`]: an operator's choice (a named landmark on the fitted torso or a
//!    picked point) through steps 1-3, in-plane rotations retried for reach.
//! 5. [`min_plan_clearance_m`]: any plan held against any mesh (tests use the true body).

mod arc;
mod clearance;
mod grid;
mod landing;
mod orientation;
mod planner;
mod pose;
mod reach;
mod refusal;
mod target;
mod timing;

pub use arc::ArcPath;
pub use clearance::{DEFAULT_CELL_M, ObstacleSet, ProbeBody, min_plan_clearance_m};
pub use landing::{Landing, LandingConfig, SurfaceCloud, landing_pose, patch_normal};
pub use orientation::{BodyFrame, CardiacView, EulerPrior, ProbeOrientation, probe_rotation};
pub use planner::{PlanSummary, PlannedLanding, PlannerConfig, plan_landing};
pub use pose::{is_finite, isometry_from_pose, pose_from_isometry};
pub use reach::{ReachModel, ReachShell};
pub use refusal::PlanRefusal;
pub use target::{IN_PLANE_TRIES_DEG, TargetGoal, orientation_for};
pub use timing::{MotionLimits, Trapezoid, unit_profile};
