//! The console's sans-IO core. [`MasterSession`] runs one control session to an ambulance:
//! handshake, heartbeats, command numbering under the session nonce, and the approval flow
//! (a plan is proposed, shown, and approved only by an explicit operator act). The shape
//! model, target localisation and planning join this crate in later issues; it never
//! depends on tokio, egui or the OS clock.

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
