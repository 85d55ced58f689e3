//! The fit panel: the torso model's residual, inliers, shape and trust flag, and the
//! operator's approval of the registration (Zhang et al.: the operator accepts the fitted
//! model before anything is planned on it).

use egui::Color32;

use super::{figure, row};
use crate::gui::command::{Command, CommandQueue, Source};
use crate::gui::snapshot::Snapshot;

/// Draws the panel.
pub fn show(ui: &mut egui::Ui, view: &Snapshot, queue: &mut CommandQueue) {
    let Some(fit) = &view.fit else {
        ui.label("No fit yet: waiting for the point cloud.");
        return;
    };
    if fit.trustworthy {
        ui.colored_label(Color32::GREEN, "Fit trustworthy");
    } else {
        ui.colored_label(
            Color32::RED,
            format!(
                "Fit NOT trustworthy: {}",
                fit.reason.clone().unwrap_or_default()
            ),
        );
    }
    egui::Grid::new("fit").num_columns(2).show(ui, |ui| {
        row(ui, "RMS residual", figure(Some(fit.rms_mm), 2, "mm"));
        row(
            ui,
            "Inliers",
            figure(Some(fit.inlier_share * 100.0), 0, "%"),
        );
        row(ui, "Modes", fit.params_sd.len().to_string());
        let largest = fit.params_sd.iter().map(|l| l.abs()).fold(0.0, f64::max);
        row(ui, "Largest |l| / sd", figure(Some(largest), 2, ""));
        row(ui, "Update", figure(Some(fit.update_ms), 1, "ms"));
        row(ui, "Updates", fit.updates.to_string());
    });
    if view.fit_approved {
        ui.colored_label(Color32::GREEN, "Registration approved");
        if ui.button("Re-fit").clicked() {
            queue.push(Source::Operator, Command::Refit);
        }
    } else {
        let approve = ui.add_enabled(fit.trustworthy, egui::Button::new("Approve registration"));
        if approve.clicked() {
            queue.push(Source::Operator, Command::ApproveFit);
        }
        ui.small("Look at the fitted torso over the cloud, then approve it.");
    }
}
