//! Opens the console's window with eframe on OpenGL (glow): a depth buffer for the 3-D
//! scene, vsync off so frame times measure the drawing. Two optional probes ride on the
//! window: `--screenshot FILE` saves the real window as PNG while the first approved plan
//! runs (or after a deadline), and `--frame-times N` prints the median and p99 frame time
//! over N frames once the full scene (cloud and fitted model) is up. Both then close the
//! window.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::Context;
use teleecho_link::clock;
use teleecho_viewport::Viewport3d;

use super::app::{AppOptions, ConsoleApp};
use super::backend::{Backend, BackendOptions};

/// Frames drawn with the full scene before frame times count.
const WARM_UP_FRAMES: usize = 120;
/// A screenshot is taken at the latest this long after the window opens.
const SCREENSHOT_DEADLINE: Duration = Duration::from_secs(180);

/// What the window does besides being the console.
#[derive(Debug, Clone, Default)]
pub struct Probes {
    /// Save a screenshot here, then close.
    pub screenshot: Option<PathBuf>,
    /// Measure this many frames, print the figures, then close.
    pub frame_times: Option<usize>,
}

/// Runs the console's window until it is closed; the backend closes the session then.
pub fn run(backend: BackendOptions, app: AppOptions, probes: Probes) -> anyhow::Result<()> {
    let mut native = teleecho_viewport::native_options([1400.0, 900.0]);
    native.viewport = native.viewport.with_title("TeleEcho console");
    let backend = Backend::spawn(backend)?;
    let closed = Arc::new(AtomicBool::new(false));
    eframe::run_native(
        "TeleEcho console",
        native,
        Box::new(move |cc| {
            let renderer = match cc.gl.as_ref().map(Viewport3d::new) {
                Some(Ok(renderer)) => Some(renderer),
                Some(Err(e)) => {
                    tracing::error!("the 3-D view cannot be drawn: {e}");
                    None
                }
                None => None,
            };
            Ok(Box::new(Window {
                app: ConsoleApp::new(backend, renderer, app),
                probes,
                opened: clock::now(),
                frames: Vec::new(),
                last_frame: None,
                warm: 0,
                shot_requested: false,
                closed,
            }))
        }),
    )
    .map_err(|e| anyhow::anyhow!("the window could not open: {e}"))
    .context("is there a display? (DISPLAY, or xvfb-run for a virtual one)")
}

struct Window {
    app: ConsoleApp,
    probes: Probes,
    opened: Instant,
    frames: Vec<f64>,
    last_frame: Option<Instant>,
    warm: usize,
    shot_requested: bool,
    closed: Arc<AtomicBool>,
}

impl eframe::App for Window {
    fn on_exit(&mut self, gl: Option<&eframe::glow::Context>) {
        if let Some(gl) = gl {
            self.app.destroy_gl(gl);
        }
    }

    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.app.ui(ui);
        let ctx = ui.ctx().clone();
        if self.closed.load(Ordering::Acquire) {
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            return;
        }
        if let Some(wanted) = self.probes.frame_times {
            self.time_frame(&ctx, wanted);
        }
        if let Some(path) = self.probes.screenshot.clone() {
            self.screenshot(&ctx, path);
        }
    }
}

impl Window {
    fn time_frame(&mut self, ctx: &egui::Context, wanted: usize) {
        ctx.request_repaint();
        let now = clock::now();
        let full_scene = self.app.view().cloud.is_some() && self.app.view().fit.is_some();
        if let Some(last) = self.last_frame.replace(now)
            && full_scene
        {
            if self.warm < WARM_UP_FRAMES {
                self.warm += 1;
            } else {
                self.frames.push((now - last).as_secs_f64() * 1e3);
            }
        }
        if self.frames.len() >= wanted {
            let sorted = &self.frames;
            let at = |q: f64| teleecho_geometry::stats::quantile(sorted, q).unwrap_or(f64::NAN);
            let view = self.app.view();
            tracing::info!("frame times measured");
            #[allow(clippy::print_stdout, reason = "the benchmark's report")]
            {
                println!(
                    "viewport frame time over {} frames (after {WARM_UP_FRAMES} warm-up): median {:.2} ms, p99 {:.2} ms, max {:.2} ms; {} cloud points, {} model triangles, plan shown: {}; stream {:.1} Hz, fit update {:.1} ms",
                    sorted.len(),
                    at(0.5),
                    at(0.99),
                    at(1.0),
                    view.cloud.as_ref().map_or(0, |c| c.points_m.len()),
                    view.triangles.len(),
                    view.plan.is_some() || view.execution.is_some(),
                    view.connection.stream.as_ref().map_or(0.0, |s| s.rate_hz),
                    view.fit.as_ref().map_or(f64::NAN, |f| f.update_ms),
                );
            }
            self.closed.store(true, Ordering::Release);
        }
    }

    fn screenshot(&mut self, ctx: &egui::Context, path: PathBuf) {
        if self.shot_requested {
            return;
        }
        let running = self
            .app
            .view()
            .execution
            .as_ref()
            .is_some_and(|e| e.progress >= 0.5);
        if !running && clock::now() - self.opened < SCREENSHOT_DEADLINE {
            return;
        }
        self.shot_requested = true;
        let closed = Arc::clone(&self.closed);
        let repaint = ctx.clone();
        ctx.request_screenshot(move |image| {
            match write_png(&path, &image) {
                Ok(()) => tracing::info!("screenshot written to {}", path.display()),
                Err(e) => tracing::error!("screenshot: {e:#}"),
            }
            closed.store(true, Ordering::Release);
            repaint.request_repaint();
        });
    }
}

/// Writes an egui image as an RGBA PNG.
fn write_png(path: &std::path::Path, image: &egui::ColorImage) -> anyhow::Result<()> {
    let file =
        std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let [width, height] = image.size;
    let mut encoder = png::Encoder::new(
        std::io::BufWriter::new(file),
        u32::try_from(width)?,
        u32::try_from(height)?,
    );
    encoder.set_color(png::ColorType::Rgba);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header()?;
    let bytes: Vec<u8> = image
        .pixels
        .iter()
        .flat_map(|c| c.to_srgba_unmultiplied())
        .collect();
    writer.write_image_data(&bytes)?;
    writer.finish()?;
    Ok(())
}
