//! The sonographer's console (`teleecho-master`): the thin async shell around the sans-IO
//! [`teleecho_master_core::MasterSession`], the headless status mode, loopback with an
//! in-process simulated ambulance, certificate creation and the link benchmark. The egui
//! app joins in the console issue.

pub mod bench;
pub mod cli;
pub mod console;
pub mod exam;
pub mod headless;
pub mod loopback;
pub mod model_cmd;
pub mod planning;
mod reach;
pub mod stream;

pub use console::{Console, ConsoleError, ConsoleOptions};
