//! Geometry both sides share: the ambulance co-registers cameras with it, the console aligns
//! shapes and point clouds with it. Pure functions over nalgebra types; no I/O.

mod rigid;
mod triangle;

pub use rigid::{RigidFit, RigidFitError, fit_rigid_weighted};
pub use triangle::{closest_on_triangle, line_triangle};
