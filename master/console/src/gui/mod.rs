//! The sonographer's graphical console (Zhang et al. section III.E): an egui app on
//! eframe's glow backend with a live 3-D scene of the patient, the fitted torso, the exam
//! targets, the probe, the haptic cursor and the planned path; panels for the connection,
//! the fit, the exam protocol, the robot and the log; and the flow connect, watch, approve
//! the fit, choose or pick a target, approve the plan, watch it run, with Abort and E-stop
//! always one click and one key away.
//!
//! The UI emits [`command::Command`]s only; the [`backend::Backend`] owns the session and
//! publishes [`snapshot::Snapshot`]s for the UI to draw.

pub mod app;
pub mod autopilot;
pub mod backend;
pub mod command;
pub mod input;
pub mod panels;
pub mod scene;
pub mod snapshot;
pub mod window;
