//! The ambulance's sans-IO core: everything the slave decides, with no sockets, threads or
//! clock. The agent (`slave/agent`) feeds it messages and time and carries out its outputs.
//!
//! - [`SlaveCore`]: all control sessions, the handshake, heartbeats, the command gate
//!   (role, session nonce, sequence numbers) and the one console in command.
//! - [`Supervisor`]: what accepted commands do: plan proposals, approvals (hash, expiry,
//!   replay), abort, the latched emergency stop, link-loss reactions. It emits
//!   [`ExecRequest`]s for the robot loop; nothing else reaches execution.
//! - [`Envelope`]: the limits every plan is checked against before it can be approved.
//! - [`Hardware`]: the drivers the agent runs (real, or the simulator's), behind the
//!   [`robot::RobotDriver`] and [`perception::CameraDriver`] traits.

mod config;
mod core;
mod envelope;
mod exec;
mod gate;
mod hardware;
pub mod perception;
pub mod robot;
mod supervisor;

pub use crate::core::{Outgoing, PeerIdentity, SessionId, SlaveCore};
pub use config::SlaveConfig;
pub use envelope::{Envelope, EnvelopeViolation, MAX_FORCE_CAP_N};
pub use exec::{ApprovedPlan, ExecRequest};
pub use gate::CommandGate;
pub use hardware::{CameraRig, Hardware};
pub use supervisor::Supervisor;
