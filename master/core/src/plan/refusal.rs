//! Why the console's planner declines to propose a plan. Every refusal names its reason
//! with the numbers behind it, so the operator sees why a target cannot be reached safely.

use thiserror::Error;

/// Why no plan was made for a target.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PlanRefusal {
    /// An input (target, current pose, cloud, configuration) is not finite or out of range.
    #[error("invalid planner input: {0}")]
    InvalidInput(&'static str),
    /// No live surface was found near the target: it is off the patient the cameras see,
    /// or the cloud is empty or too sparse around it.
    #[error("no live surface within {search_radius_mm:.0} mm of the target")]
    OffSurface {
        /// How far around the target the planner looked, millimetres.
        search_radius_mm: f64,
    },
    /// The patch around the landing point is too sparse or too irregular to give a
    /// surface normal (fewer than the required sub-plane normals could be formed).
    #[error("no surface normal at the target: only {sub_planes} of 8 sub-planes usable")]
    NoNormal {
        /// How many of the 8 sub-planes of the patch had points.
        sub_planes: usize,
    },
    /// The requested orientation cannot be built on this normal (e.g. the in-plane
    /// reference direction is parallel to the probe axis).
    #[error("cannot orient the probe: {0}")]
    Orientation(&'static str),
    /// The entry pose above the landing point is itself too close to an obstacle: the
    /// goal lies under something (an arm, the robot, a blanket fold).
    #[error(
        "entry pose blocked: {clearance_mm:.1} mm from an obstacle, {required_mm:.1} mm needed"
    )]
    EntryBlocked {
        /// The probe's clearance at the entry pose, millimetres.
        clearance_mm: f64,
        /// What the margin requires, millimetres.
        required_mm: f64,
    },
    /// Every middle point tried, up to the height limit, gave an arc that comes closer to
    /// the obstacles than the margin; the best arc's least clearance is given.
    #[error(
        "no arc clears the patient: best arc comes within {min_clearance_mm:.1} mm, {required_mm:.1} mm needed"
    )]
    NoClearArc {
        /// The least clearance of the best arc tried, millimetres.
        min_clearance_mm: f64,
        /// What the margin requires, millimetres.
        required_mm: f64,
    },
    /// A pose of the path (or the landing itself) lies outside the robot's reach model or
    /// workspace box.
    #[error("unreachable: {what} at ({x_m:.3}, {y_m:.3}, {z_m:.3}) m in robot_base")]
    Unreachable {
        /// Which pose (`goal`, `entry`, `path`).
        what: &'static str,
        /// Its position, robot base frame, metres.
        x_m: f64,
        /// Its position, robot base frame, metres.
        y_m: f64,
        /// Its position, robot base frame, metres.
        z_m: f64,
    },
    /// The plan would have more waypoints than the ambulance checks, or last longer than
    /// the configured limit.
    #[error("plan too long: {detail}")]
    TooLong {
        /// What is too long.
        detail: String,
    },
    /// The plan could not be hashed (encoding failed).
    #[error("cannot hash the plan: {0}")]
    Hash(String),
}
