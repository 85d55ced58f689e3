//! The `teleecho-master` program's library side: its command line and config file
//! ([`cli`]), loopback with the simulated ambulance in this process ([`loopback`]: the
//! one room that sees both the console and the ambulance), and the link benchmark
//! ([`bench`]). The console itself is the `teleecho-console` crate.

pub mod bench;
pub mod cli;
pub mod loopback;
