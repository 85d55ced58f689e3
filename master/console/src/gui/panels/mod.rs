//! The console's side panels. Each draws from the [`Snapshot`](super::snapshot::Snapshot)
//! and pushes [`Command`](super::command::Command)s; none touches the session.

pub mod connection;
pub mod exam;
pub mod fit;
pub mod log;
pub mod plan;
pub mod robot;

/// A figure with its unit, or a dash when unknown.
pub(crate) fn figure(value: Option<f64>, decimals: usize, unit: &str) -> String {
    match value {
        Some(v) if v.is_finite() => format!("{v:.decimals$} {unit}"),
        _ => "–".into(),
    }
}

/// A row of the panels' two-column grids.
pub(crate) fn row(ui: &mut egui::Ui, name: &str, value: impl Into<egui::WidgetText>) {
    ui.label(name);
    ui.label(value);
    ui.end_row();
}
