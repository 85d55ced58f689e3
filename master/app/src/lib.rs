//! The sonographer's console (`teleecho-master`): the egui window ([`gui`]), the thin
//! async shell around the sans-IO [`teleecho_master_core::MasterSession`], the headless
//! status mode and exam, loopback with an in-process simulated ambulance, certificate
//! creation and the link benchmark.

pub mod bench;
pub mod cli;
pub mod console;
pub mod exam;
pub mod gui;
pub mod headless;
pub mod loopback;
pub mod model_cmd;
pub mod planning;
mod reach;
pub mod stream;

pub use console::{Console, ConsoleError, ConsoleOptions};
