//! The plan panel: the proposed plan as the operator approves it (target, path length,
//! duration, least clearance, contact force, hash), the approval (a button that opens a
//! confirmation: approving is always two deliberate acts), and the running plan's
//! progress.

use egui::Color32;
use teleecho_protocol::{PlanHash, PlanId};

use super::{figure, row};
use crate::gui::command::{Command, CommandQueue, Source};
use crate::gui::snapshot::Snapshot;

/// A plan the operator asked to approve, waiting for the confirmation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PendingConfirmation {
    /// The plan.
    pub plan_id: PlanId,
    /// Its hash as shown.
    pub hash: PlanHash,
}

/// Draws the panel; `hold_share` is the device's hold-to-approve progress.
pub fn show(
    ui: &mut egui::Ui,
    view: &Snapshot,
    confirm: &mut Option<PendingConfirmation>,
    hold_share: Option<f64>,
    queue: &mut CommandQueue,
) {
    if let Some(execution) = &view.execution {
        ui.label(format!(
            "{} to {}: {}",
            execution.plan_id, execution.target, execution.stage
        ));
        ui.add(egui::ProgressBar::new(execution.progress as f32).text(execution.stage.clone()));
        ui.label(format!("Progress: {:.0} %", execution.progress * 100.0));
        if ui.button("Retract").clicked() {
            queue.push(Source::Operator, Command::Retract);
        }
        return;
    }
    let Some(plan) = &view.plan else {
        ui.label("No plan: choose a target or pick a surface point.");
        *confirm = None;
        return;
    };
    ui.label(format!("{} to {}", plan.plan_id, plan.target));
    egui::Grid::new("plan").num_columns(2).show(ui, |ui| {
        let s = &plan.summary;
        row(ui, "Path", figure(Some(s.length_m * 1e3), 0, "mm"));
        row(ui, "Free motion", figure(Some(s.duration_s), 1, "s"));
        row(
            ui,
            "Least clearance",
            figure(Some(s.min_clearance_m * 1e3), 1, "mm"),
        );
        row(ui, "Arc radius", figure(Some(s.radius_m * 1e3), 0, "mm"));
        row(
            ui,
            "Contact force",
            figure(Some(plan.contact_force_n), 1, "N"),
        );
        row(ui, "Hash", short(&plan.hash));
    });
    if !plan.held {
        ui.colored_label(Color32::YELLOW, "Waiting for the ambulance's own checks…");
        *confirm = None;
    } else if plan.approved {
        ui.label("Approved; waiting for the ambulance to start it.");
    } else {
        ui.colored_label(Color32::GREEN, "Held by the ambulance: ready for approval");
        if ui.button("Approve plan…").clicked() {
            *confirm = Some(PendingConfirmation {
                plan_id: plan.plan_id,
                hash: plan.hash,
            });
        }
        if let Some(share) = hold_share {
            ui.add(egui::ProgressBar::new(share as f32).text("Hold to approve"));
        }
    }
    // Once approved, the plan may already move: Abort stops it, not a discard.
    if !plan.approved && ui.button("Discard plan").clicked() {
        *confirm = None;
        queue.push(Source::Operator, Command::DiscardPlan);
    }
}

/// The confirmation window: its own window, not a modal, so Abort and E-stop stay one
/// click away while it is open.
pub fn confirmation(
    ctx: &egui::Context,
    view: &Snapshot,
    confirm: &mut Option<PendingConfirmation>,
    queue: &mut CommandQueue,
) {
    let Some(pending) = *confirm else { return };
    let Some(plan) = view
        .plan
        .as_ref()
        .filter(|p| p.plan_id == pending.plan_id && p.hash == pending.hash && p.held)
    else {
        // The plan on show changed or went: nothing to confirm any more.
        *confirm = None;
        return;
    };
    let mut open = true;
    egui::Window::new("Plan approval")
        .collapsible(false)
        .resizable(false)
        .open(&mut open)
        .anchor(egui::Align2::CENTER_CENTER, egui::vec2(0.0, 0.0))
        .show(ctx, |ui| {
            ui.label(format!(
                "Run {} to {}? The probe moves along the arc ({:.1} s, at least {:.0} mm \
                 from the patient), lands and presses with {:.1} N.",
                plan.plan_id,
                plan.target,
                plan.summary.duration_s,
                plan.summary.min_clearance_m * 1e3,
                plan.contact_force_n
            ));
            ui.label(format!("Plan hash {}", short(&plan.hash)));
            ui.horizontal(|ui| {
                if ui.button("Confirm approval").clicked() {
                    queue.push(
                        Source::Operator,
                        Command::ApprovePlan {
                            plan_id: pending.plan_id,
                            hash: pending.hash,
                        },
                    );
                    *confirm = None;
                }
                if ui.button("Cancel").clicked() {
                    *confirm = None;
                }
            });
        });
    if !open {
        *confirm = None;
    }
}

/// The first 16 hex digits of a hash.
fn short(hash: &PlanHash) -> String {
    hash.to_string().chars().take(16).collect()
}
