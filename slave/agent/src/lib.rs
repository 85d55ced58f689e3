//! The ambulance agent's shell: a QUIC endpoint that feeds the sans-IO [`SlaveCore`] and
//! carries out its outputs, the 1 kHz robot loop on its own thread, the camera pipeline and
//! the zenoh data plane. One task owns the core; each connection has a reader and a writer
//! task joined to it by bounded channels, so a slow console can only hurt itself.
//!
//! The agent drives whatever [`Hardware`] it is given: the program that starts it builds
//! the drivers (real ones, or the simulator's), the agent never knows which.
//!
//! [`SlaveCore`]: teleecho_slave_core::SlaveCore
//! [`Hardware`]: teleecho_slave_core::Hardware

mod agent;
pub mod budget;
mod cloud_settings;
pub mod cloud_stream;
mod connection;
mod core_task;
pub mod data_plane;
pub mod loop_stats;
pub mod perception;
pub mod priority;
pub mod robot_loop;
pub mod threaded_camera;
pub mod uplink;

pub use agent::{Agent, AgentHandle, AgentOptions};
pub use cloud_settings::{CloudSettings, DEFAULT_VOXEL_M};
