//! The faults and log panel: every command issued (with who issued it), every refusal and
//! fault, and what the session did, newest last.

use egui::Color32;

use crate::gui::snapshot::Snapshot;

/// Faults shown in the faults column.
const FAULTS_SHOWN: usize = 8;

/// Draws the panel.
pub fn show(ui: &mut egui::Ui, view: &Snapshot) {
    ui.columns(2, |columns| {
        columns[0].strong("Faults");
        let faults: Vec<_> = view.log.iter().filter(|l| l.fault).collect();
        if faults.is_empty() {
            columns[0].label("none");
        }
        for line in faults.iter().rev().take(FAULTS_SHOWN) {
            columns[0].colored_label(
                Color32::LIGHT_RED,
                format!("{:7.1} s  {}", line.at_s, line.text),
            );
        }
        columns[1].strong("Log");
        egui::ScrollArea::vertical()
            .stick_to_bottom(true)
            .auto_shrink([false, false])
            .show(&mut columns[1], |ui| {
                for line in &view.log {
                    let text = format!("{:7.1} s  {}", line.at_s, line.text);
                    if line.fault {
                        ui.colored_label(Color32::LIGHT_RED, text);
                    } else {
                        ui.label(text);
                    }
                }
            });
    });
}
