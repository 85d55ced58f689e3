//! Support for TeleEcho's tests and benchmarks (never a dependency of a product crate):
//! free loopback ports ([`free_port`]), the order statistics every report uses
//! ([`stats`], the one [`quantile`]), the Python side of interop tests ([`python`]), the
//! bodies held out of the shape model's training ([`bodies`]), and the simulated
//! ambulance's two cameras rendering a body into the streamed cloud ([`rig`]).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    reason = "test support: a broken set-up should stop the test that asked for it"
)]

pub mod bodies;
mod net;
pub mod python;
pub mod rig;
pub mod stats;

pub use net::free_port;
pub use stats::quantile;
