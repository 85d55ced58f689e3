//! The exam panel: the protocol (FAST, lung BLUE points, cardiac windows), its targets
//! with their status, and planning to a target or to the haptic cursor's surface point.

use teleecho_master_core::shape::Protocol;

use crate::gui::command::{Command, CommandQueue, Source};
use crate::gui::snapshot::{Snapshot, TargetStatus};

/// Characters of a target's status shown in the list (the rest on hover).
const STATUS_CHARS: usize = 28;

/// Draws the panel; `picked` is the command that plans to the cursor, when it sits on the
/// surface.
pub fn show(ui: &mut egui::Ui, view: &Snapshot, picked: Option<Command>, queue: &mut CommandQueue) {
    ui.horizontal(|ui| {
        for (protocol, name) in [
            (Protocol::Fast, "FAST"),
            (Protocol::Lung, "Lung BLUE"),
            (Protocol::Cardiac, "Cardiac"),
        ] {
            if ui
                .selectable_label(view.protocol == protocol, name)
                .clicked()
                && view.protocol != protocol
            {
                queue.push(Source::Operator, Command::SelectProtocol(protocol));
            }
        }
    });
    let can_plan = view.fit_approved && view.plan.is_none() && view.execution.is_none();
    if !view.fit_approved {
        ui.small("Approve the registration to plan.");
    }
    egui::Grid::new("targets")
        .num_columns(3)
        .striped(true)
        .show(ui, |ui| {
            for target in &view.targets {
                ui.label(&target.name);
                let colour = match target.status {
                    TargetStatus::Reached => egui::Color32::GREEN,
                    TargetStatus::Refused(_) | TargetStatus::Failed(_) => egui::Color32::RED,
                    TargetStatus::Open => egui::Color32::GRAY,
                    _ => egui::Color32::YELLOW,
                };
                let full = target.status.label();
                let short: String = if full.chars().count() > STATUS_CHARS {
                    full.chars().take(STATUS_CHARS).chain(['…']).collect()
                } else {
                    full.clone()
                };
                ui.colored_label(colour, short).on_hover_text(full);
                let busy = matches!(
                    target.status,
                    TargetStatus::Planning | TargetStatus::Proposed | TargetStatus::Executing
                );
                let plan = ui.add_enabled(
                    can_plan && !busy,
                    egui::Button::new(format!("Plan {}", target.name)),
                );
                if plan.clicked() {
                    queue.push(Source::Operator, Command::PlanTarget(target.name.clone()));
                }
                ui.end_row();
            }
        });
    let to_cursor = ui.add_enabled(
        can_plan && picked.is_some(),
        egui::Button::new("Plan to cursor"),
    );
    if to_cursor.clicked()
        && let Some(command) = picked
    {
        queue.push(Source::Operator, command);
    }
}
