//! The console's sans-IO core. [`MasterSession`] runs one control session to an ambulance:
//! handshake, heartbeats, command numbering under the session nonce, and the approval flow
//! (a plan is proposed, shown, and approved only by an explicit operator act).
//! [`flow::ExamFlow`] runs the exam's sequence per target on top of it (registration,
//! goal, plan, proposal, approval, following, outcome) for every shell. The shape model,
//! fitting and planning live here too; the crate never depends on tokio, egui or the OS
//! clock.

mod config;
mod event;
pub mod fit;
pub mod flow;
pub mod plan;
mod session;
pub mod shape;
pub mod stream_meter;

pub use config::MasterConfig;
pub use event::{MasterEvent, SessionError};
pub use session::{LinkSummary, MasterSession, PendingPlan};
pub use stream_meter::{FrameArrival, SampleArrival, StreamMeter, StreamReport};
