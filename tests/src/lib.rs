//! Test harnesses shared by the end-to-end tests:
//! - [`sim::SimLink`]: master core and slave core joined by a simulated network on virtual
//!   time (latency, loss, cuts), every message through the real codec;
//! - [`quic`]: helpers for tests over real QUIC on 127.0.0.1 (a raw console that can send
//!   crafted frames, a silent ambulance, certificates);
//! - [`robot::Rig`]: the robot controller driving the simulated arm on virtual time, and
//!   [`approach`]: the randomised landings it is accepted on.
#![allow(clippy::expect_used, clippy::panic, reason = "test harness")]

pub mod approach;
pub mod quic;
pub mod robot;
pub mod sim;
