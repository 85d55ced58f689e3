//! The robot panel: the arm's mode, the e-stop latch, the probe pose, and the axial force
//! over the last 30 s against the setpoint and the cap (egui_plot).

use egui::Color32;
use egui_plot::{HLine, Line, LineStyle, Plot, PlotPoints};

use super::{figure, row};
use crate::gui::snapshot::{FORCE_WINDOW_S, Snapshot};

/// Draws the panel.
pub fn show(ui: &mut egui::Ui, view: &Snapshot) {
    let r = &view.robot;
    egui::Grid::new("robot").num_columns(2).show(ui, |ui| {
        row(
            ui,
            "Mode",
            r.mode.map_or_else(|| "–".to_string(), |m| format!("{m:?}")),
        );
        if r.estop_latched {
            ui.label("E-stop");
            ui.colored_label(Color32::RED, "LATCHED");
            ui.end_row();
        }
        let tip = r.robot_base_from_probe_tip;
        row(
            ui,
            "Probe tip",
            tip.map_or_else(
                || "–".into(),
                |t| {
                    let p = t.translation.vector * 1e3;
                    format!("({:.0}, {:.0}, {:.0}) mm", p.x, p.y, p.z)
                },
            ),
        );
        row(ui, "Force", figure(r.force_n, 2, "N"));
        row(ui, "Setpoint", figure(r.setpoint_n, 1, "N"));
        row(ui, "Cap", figure(Some(r.cap_n), 1, "N"));
    });
    let now = view.now_s;
    let points: PlotPoints<'_> = r
        .force_history
        .iter()
        .filter(|p| p[0] >= now - FORCE_WINDOW_S)
        .map(|p| [p[0] - now, p[1]])
        .collect();
    Plot::new("force")
        .height(140.0)
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .allow_boxed_zoom(false)
        .allow_double_click_reset(false)
        .default_x_bounds(-FORCE_WINDOW_S, 0.0)
        .include_y(0.0)
        .include_y(r.cap_n * 1.1)
        .x_axis_label("s")
        .y_axis_label("N")
        .show(ui, |plot| {
            plot.line(Line::new("axial force", points));
            if let Some(setpoint) = r.setpoint_n {
                plot.hline(HLine::new("setpoint", setpoint).color(Color32::LIGHT_BLUE));
            }
            plot.hline(
                HLine::new("cap", r.cap_n)
                    .color(Color32::RED)
                    .style(LineStyle::dashed_loose()),
            );
        });
}
