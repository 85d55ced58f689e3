//! Test harnesses shared by the end-to-end tests:
//! - [`sim::SimLink`]: master core and slave core joined by a simulated network on virtual
//!   time (latency, loss, cuts), every message through the real codec;
//! - [`quic`]: helpers for tests over real QUIC on 127.0.0.1 (a raw console that can send
//!   crafted frames, a silent ambulance, certificates);
//! - [`robot::Rig`]: the robot controller driving the simulated arm on virtual time, and
//!   [`approach`]: the randomised landings it is accepted on.
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "test harness: a broken set-up stops the test"
)]

pub mod approach;
pub mod eval;
pub mod quic;
pub mod robot;
pub mod sim;

/// The default simulated ambulance's hardware without cameras, for tests that run a real
/// agent over the simulator (the program's `--sim` builds the same).
pub fn sim_hardware() -> teleecho_slave_core::Hardware {
    let now = teleecho_link::clock::now;
    teleecho_slave_sim::drivers::SimAmbulance::build(
        &teleecho_slave_sim::WorldOptions::default(),
        None,
        now,
        now(),
    )
    .expect("the default simulated ambulance builds")
    .hardware
}
