//! The viewport's face: [`Viewport3d`] owns the GL objects (behind a mutex the paint
//! callback shares) and hands each frame's camera and scene to the callback. No GL call
//! is made here.

use std::sync::{Arc, Mutex, PoisonError};

use eframe::egui;

use super::error::ViewportError;
use super::gpu::{FrameData, Gpu};
use crate::camera::OrbitCamera;
use crate::scene::Scene;

/// Width of the scene's polylines (egui points, scaled by pixels per point): core-profile
/// GL only promises 1 px for `GL_LINES`, too thin to see on the skin, so lines are drawn as
/// screen-facing strips.
pub const DEFAULT_LINE_WIDTH_PX: f32 = 3.0;

/// The console's 3-D viewport: owns the GL objects (shared with the paint callback through
/// an `Arc<Mutex<..>>`) and draws a [`Scene`] through an orbit camera.
///
/// The app's `eframe::NativeOptions::depth_buffer` must be 24 (the default, 0, gives a
/// framebuffer without depth, and everything draws in submission order with no error).
pub struct Viewport3d {
    gpu: Arc<Mutex<Gpu>>,
    line_width_px: f32,
}

impl std::fmt::Debug for Viewport3d {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Viewport3d")
            .field("line_width_px", &self.line_width_px)
            .finish_non_exhaustive()
    }
}

impl Viewport3d {
    /// Compiles the shaders and creates the buffers, from `eframe::CreationContext::gl`.
    /// Picks GLSL `330 core` on desktop GL and `300 es` on GLES.
    pub fn new(gl: &Arc<glow::Context>) -> Result<Viewport3d, ViewportError> {
        let gpu = Gpu::new(gl)?;
        Ok(Viewport3d {
            gpu: Arc::new(Mutex::new(gpu)),
            line_width_px: DEFAULT_LINE_WIDTH_PX,
        })
    }

    /// Sets the polylines' width (egui points; non-finite or non-positive ignored).
    pub fn with_line_width_px(mut self, width_px: f32) -> Viewport3d {
        if width_px.is_finite() && width_px > 0.0 {
            self.line_width_px = width_px.min(64.0);
        }
        self
    }

    /// Allocates the rest of `ui`'s space, handles the camera input (primary drag = orbit,
    /// secondary or middle drag = pan, scroll/pinch = zoom; double click is left to the
    /// caller) and adds the paint callback. Returns the response so the caller can read
    /// clicks and hover (pick with [`OrbitCamera::ray`]).
    pub fn show(
        &self,
        ui: &mut egui::Ui,
        camera: &mut OrbitCamera,
        scene: &Scene,
    ) -> egui::Response {
        let size = ui.available_size();
        self.show_sized(ui, size, camera, scene)
    }

    /// [`Self::show`] with an explicit size (egui points).
    pub fn show_sized(
        &self,
        ui: &mut egui::Ui,
        size: egui::Vec2,
        camera: &mut OrbitCamera,
        scene: &Scene,
    ) -> egui::Response {
        let response = crate::allocate_viewport(ui, size, camera, scene.background);
        let frame = FrameData {
            camera: *camera,
            points: scene.points.clone(),
            meshes: scene.meshes.clone(),
            lines: scene.lines.clone(),
            spheres: scene.spheres.clone(),
            probe: scene.probe,
            line_width_px: self.line_width_px,
        };
        let gpu = Arc::clone(&self.gpu);
        let callback = egui_glow::CallbackFn::new(move |info, painter| {
            let mut gpu = gpu.lock().unwrap_or_else(PoisonError::into_inner);
            gpu.paint(painter.gl(), &info, &frame);
        });
        ui.painter().add(egui::PaintCallback {
            rect: response.rect,
            callback: Arc::new(callback),
        });
        response
    }

    /// Deletes the GL objects (call from `eframe::App::on_exit` with its `gl`). Later
    /// frames draw nothing.
    pub fn destroy(&self, gl: &glow::Context) {
        let mut gpu = self.gpu.lock().unwrap_or_else(PoisonError::into_inner);
        gpu.destroy(gl);
    }
}
