//! The connection panel: the session's state, the ambulance, our role, the link's RTT and
//! heartbeat age, the cloud stream's rate, latency and bandwidth, and the ambulance's
//! uplink budget (the budget, the rate it measured, the cloud's voxel and step); the
//! ambulances seen online.

use egui::Color32;

use super::{figure, row};
use crate::gui::command::{Command, CommandQueue, Source};
use crate::gui::snapshot::{ConnectionView, Phase, Snapshot};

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
        row(ui, "Uplink budget", budget_line(c));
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

/// The uplink budget's line: budget, measured rate, the cloud's voxel and step (and the
/// frames held back, if any).
pub(crate) fn budget_line(c: &ConnectionView) -> String {
    let quality = c.cloud_quality.as_ref().map(|q| {
        format!(
            "voxel {:.1} mm, step {:.2} mm",
            q.voxel_m * 1e3,
            q.precision_m * 1e3
        )
    });
    match (&c.uplink_budget, quality) {
        (Some(b), quality) => {
            let mut line = format!(
                "{:.2} Mbit/s, measured {:.2}; level {}/{}",
                b.budget_bit_per_s / 1e6,
                b.measured_bit_per_s / 1e6,
                b.level,
                b.levels.saturating_sub(1)
            );
            if let Some(quality) = quality {
                line.push_str(&format!("; {quality}"));
            }
            if b.frames_held > 0 {
                line.push_str(&format!("; {} held", b.frames_held));
            }
            line
        }
        (None, Some(quality)) => format!("none; {quality}"),
        (None, None) => "–".into(),
    }
}

#[cfg(test)]
mod tests {
    use teleecho_cloud::{CloudQuality, UplinkBudgetMeta};

    use super::*;

    #[test]
    fn the_budget_line_says_budget_rate_and_settings() {
        let mut c = ConnectionView::default();
        assert_eq!(budget_line(&c), "–");
        c.cloud_quality = Some(CloudQuality {
            points: 3600,
            voxel_m: 0.0161,
            precision_m: 0.00201,
            region_half_extent_m: [0.4, 0.55, 0.2],
            level: 5,
        });
        assert_eq!(budget_line(&c), "none; voxel 16.1 mm, step 2.01 mm");
        c.uplink_budget = Some(UplinkBudgetMeta {
            budget_bit_per_s: 2e6,
            measured_bit_per_s: 1.81e6,
            cloud_target_bit_per_s: 1.4e6,
            level: 5,
            levels: 18,
            frames_held: 0,
        });
        assert_eq!(
            budget_line(&c),
            "2.00 Mbit/s, measured 1.81; level 5/17; voxel 16.1 mm, step 2.01 mm"
        );
    }
}
