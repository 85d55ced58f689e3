//! The `teleecho-slave` program's library side: its command line and config file
//! ([`cli`]), its benchmarks ([`bench`]), which run the agent over the simulated
//! ambulance, and the simulated cameras' pipeline in virtual time ([`sim_rig`]). The
//! binary (`main.rs`) builds the hardware and starts the agent.

pub mod bench;
pub mod cli;
pub mod sim_rig;
