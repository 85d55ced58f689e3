//! Geometry both sides share: the ambulance co-registers cameras with it, the console aligns
//! shapes and point clouds with it, and both read and write wire poses through it; and the
//! order statistics both report with ([`stats`]). Pure functions over nalgebra types; no
//! I/O.

mod pose;
mod rigid;
pub mod stats;
mod triangle;

pub use pose::{isometry_from_pose, pose_from_isometry};
pub use rigid::{RigidFit, RigidFitError, fit_rigid_weighted};
pub use triangle::{closest_on_triangle, closest_on_triangle_barycentric, line_triangle};
