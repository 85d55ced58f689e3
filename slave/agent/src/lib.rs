//! The ambulance agent's shell: a QUIC endpoint that feeds the sans-IO [`SlaveCore`] and
//! carries out its outputs. One task owns the core; each connection has a reader and a
//! writer task joined to it by bounded channels, so a slow console can only hurt itself.
//!
//! [`SlaveCore`]: teleecho_slave_core::SlaveCore

mod agent;
pub mod bench;
pub mod bench_cloud;
pub mod cli;
pub mod cloud_stream;
mod connection;
pub mod data_plane;
pub mod loop_stats;
pub mod perception;
pub mod priority;
pub mod robot_loop;
pub mod sim_cameras;
mod sim_driver;
pub mod threaded_camera;

pub use agent::{Agent, AgentHandle, AgentOptions};
/// The simulated ambulance (bodies, arm, tissue, the simple landing planner), for loopback
/// consoles that need to know what the simulated ambulance runs.
pub use teleecho_slave_sim as sim;
