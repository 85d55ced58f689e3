//! The sonographer's console: the egui window ([`gui`]), the thin async shell around the
//! sans-IO [`teleecho_master_core::MasterSession`] ([`console`]), the headless status mode
//! ([`headless`]) and exam ([`exam`]), the planning job both run ([`planning`]), the cloud
//! subscriber and its tools ([`stream`]), and the torso model's build tool ([`model_cmd`]).
//! It plans for whatever ambulance it connects to with the description that ambulance
//! sends; loopback ambulances are started through [`local::LocalAmbulance`], which the
//! program linking one provides.

pub mod console;
pub mod exam;
pub mod gui;
pub mod headless;
pub mod local;
pub mod model_cmd;
pub mod planning;
mod reach;
pub mod stream;
pub mod unattended;

pub use console::{Console, ConsoleError, ConsoleOptions};
