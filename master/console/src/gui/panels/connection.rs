//! The connection panel: the session's state, the ambulance, our role, the link's RTT and
//! heartbeat age, and the cloud stream's rate, latency and bandwidth; the ambulances seen
//! online.

use egui::Color32;

use super::{figure, row};
use crate::gui::command::{Command, CommandQueue, Source};
use crate::gui::snapshot::{Phase, Snapshot};

/// Draws the panel. `zenoh` is where a listing asks (the loopback's or the form's).
pub fn show(
    ui: &mut egui::Ui,
    view: &Snapshot,
    zenoh: &[String],
    fleet: &str,
    queue: &mut CommandQueue,
) {
    let c = &view.connection;
    let (text, colour) = match &c.phase {
        Phase::Disconnected => ("not connected".to_string(), Color32::GRAY),
        Phase::Connecting(what) => (format!("{what}…"), Color32::YELLOW),
        Phase::Connected if c.peer_lost => ("ambulance LOST".to_string(), Color32::RED),
        Phase::Connected => ("connected".to_string(), Color32::GREEN),
        Phase::Failed(why) => (format!("failed: {why}"), Color32::RED),
    };
    ui.colored_label(colour, format!("Session: {text}"));
    egui::Grid::new("connection").num_columns(2).show(ui, |ui| {
        row(
            ui,
            "Ambulance",
            c.ambulance.clone().unwrap_or_else(|| "–".into()),
        );
        row(
            ui,
            "Role",
            c.role.map_or_else(|| "–".to_string(), |r| r.to_string()),
        );
        row(
            ui,
            "Kind",
            if c.loopback {
                "simulated (loopback)"
            } else {
                "remote"
            },
        );
        row(ui, "RTT", figure(c.rtt_ms, 2, "ms"));
        row(ui, "Heartbeat age", figure(c.heartbeat_age_ms, 0, "ms"));
        let s = c.stream.as_ref();
        row(ui, "Stream rate", figure(s.map(|s| s.rate_hz), 1, "Hz"));
        row(
            ui,
            "Latency p50 / p99",
            match s {
                Some(s) => format!("{:.1} / {:.1} ms", s.latency_ms_p50, s.latency_ms_p99),
                None => "–".into(),
            },
        );
        row(
            ui,
            "Bandwidth",
            figure(s.map(|s| s.mbit_per_s), 2, "Mbit/s"),
        );
        row(
            ui,
            "Points per frame",
            figure(s.map(|s| s.points_per_frame), 0, ""),
        );
        row(
            ui,
            "Frames (missed)",
            s.map_or_else(|| "–".into(), |s| format!("{} ({})", s.frames, s.missed)),
        );
    });
    ui.horizontal(|ui| {
        if ui.button("List ambulances").clicked() {
            queue.push(
                Source::Operator,
                Command::ListAmbulances {
                    zenoh_connect: zenoh.to_vec(),
                    fleet: fleet.to_string(),
                },
            );
        }
        if !c.ambulances_seen.is_empty() {
            ui.label(format!("online: {}", c.ambulances_seen.join(", ")));
        }
    });
}
