//! The console's 3-D viewport: an orbit camera and an OpenGL scene renderer drawn inside
//! egui through a glow paint callback.
//!
//! The sonographer sees the patient's point cloud, the fitted torso mesh (transparent),
//! the planned arc, the haptic cursor and the probe, and turns the view with the mouse.
//! The renderer draws through `egui_glow::CallbackFn` because the egui painter measured
//! too slow for 30k points on llvmpipe (~32 ms against ~22 ms per frame).
//!
//! # Requirements on the app
//!
//! - eframe with the glow renderer (`eframe::Renderer::Glow`), and
//!   **`NativeOptions::depth_buffer = 24`**: the default (0) gives a framebuffer without a
//!   depth attachment, and then depth testing silently does nothing (everything draws in
//!   submission order).
//! - Build the [`Viewport3d`] once, from `eframe::CreationContext::gl`, and call
//!   [`Viewport3d::destroy`] from `eframe::App::on_exit`.
//! - Without a GL context (egui_kittest, other backends) use [`show_without_gl`], which
//!   takes the same space and the same camera input.
//!
//! # Frames and units
//!
//! Everything is in the world frame (the robot base frame, z up), in metres. The patient
//! frame (`world_from_patient`, the bed frame of `docs/frames.md`) has x to the patient's
//! left, y towards the head and z up from the bed; [`View`]s and [`colours_by_height`] use
//! it.
//!
//! # Drawing order
//!
//! Opaque first with depth writes: the cloud, opaque meshes, spheres, the probe; then the
//! lines (depth-tested, so the skin hides what is behind it); then transparent meshes far
//! to near without depth writes, so the torso tints the arc but never hides it.
//!
//! # Limitations
//!
//! - Transparent meshes are sorted by their bounding-box centres, not per triangle: two
//!   interpenetrating transparent meshes blend in an order-dependent way.
//! - One [`Viewport3d`] caches one scene's uploads; two viewports showing different scenes
//!   each need their own, or they re-upload every frame.
//! - Lines are strips of constant screen width with no joins; at 3 px the corners of a
//!   sampled arc do not show.
//! - Spheres and the probe are opaque (their colour's alpha is ignored).

/// The egui this crate's API is written against (eframe's), re-exported so callers and
/// tests name the same version.
pub use eframe::egui;

mod camera;
mod geometry;
mod renderer;
mod scene;

pub use camera::{
    FRONT_VIEW_PITCH_RAD, MAX_DISTANCE_M, MIN_DISTANCE_M, ORBIT_RAD_PER_POINT, OrbitCamera,
    PITCH_LIMIT_RAD, SIDE_VIEW_PITCH_RAD, View, ZOOM_PER_SCROLL_POINT, handle_camera_input,
};
pub use geometry::{
    PROBE_BODY_M, PROBE_HANDLE_M, ProbeModel, ProbePart, ShadedMesh, icosphere, probe_model,
};
pub use renderer::{DEFAULT_LINE_WIDTH_PX, Viewport3d, ViewportError};
pub use scene::{
    HEIGHT_RAMP, LineLayer, MeshLayer, PointLayer, Scene, Sphere, colours_by_height, turbo,
};

/// The window options this viewport needs from eframe: the glow renderer, a 24-bit depth
/// buffer (eframe's default has none, and then the depth test silently does nothing),
/// and no vsync, so frame times measure the drawing.
pub fn native_options(inner_size: [f32; 2]) -> eframe::NativeOptions {
    eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default().with_inner_size(inner_size),
        renderer: eframe::Renderer::Glow,
        depth_buffer: 24,
        glow_options: egui_glow::GlowConfiguration {
            vsync: false,
            ..Default::default()
        },
        ..Default::default()
    }
}

/// Takes the rest of `ui`'s space for a viewport without GL: handles the camera input
/// exactly as [`Viewport3d::show`] does and paints a placeholder text, for when no GL
/// context exists (egui_kittest tests, other backends).
pub fn show_without_gl(ui: &mut egui::Ui, camera: &mut OrbitCamera) -> egui::Response {
    let size = ui.available_size();
    show_without_gl_sized(ui, size, camera)
}

/// [`show_without_gl`] with an explicit size (egui points).
pub fn show_without_gl_sized(
    ui: &mut egui::Ui,
    size: egui::Vec2,
    camera: &mut OrbitCamera,
) -> egui::Response {
    let response = allocate_viewport(ui, size, camera, Scene::default().background);
    ui.painter().text(
        response.rect.center(),
        egui::Align2::CENTER_CENTER,
        "3-D view needs OpenGL (glow)",
        egui::FontId::proportional(14.0),
        ui.visuals().weak_text_color(),
    );
    response
}

/// What both viewports share: allocates `size` (non-finite or negative parts fall back to
/// a usable size) sensing clicks and drags, moves the camera from the input, and fills the
/// background.
fn allocate_viewport(
    ui: &mut egui::Ui,
    size: egui::Vec2,
    camera: &mut OrbitCamera,
    background: egui::Color32,
) -> egui::Response {
    let sane = |v: f32, fallback: f32| if v.is_finite() { v.max(0.0) } else { fallback };
    let size = egui::vec2(sane(size.x, 400.0), sane(size.y, 300.0));
    let (rect, response) = ui.allocate_exact_size(size, egui::Sense::click_and_drag());
    handle_camera_input(ui, &response, camera);
    ui.painter().rect_filled(rect, 0.0, background);
    response
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;

    /// Runs `frames` headless egui frames with the viewport filling the screen, feeding
    /// `events(frame)` each frame.
    fn run(camera: &mut OrbitCamera, frames: usize, events: impl Fn(usize) -> Vec<egui::Event>) {
        let ctx = egui::Context::default();
        let screen = egui::Rect::from_min_size(egui::Pos2::ZERO, egui::vec2(800.0, 600.0));
        for frame in 0..frames {
            let input = egui::RawInput {
                screen_rect: Some(screen),
                events: events(frame),
                ..Default::default()
            };
            let mut output = ctx.run_ui(input, |ui| {
                show_without_gl(ui, camera);
            });
            // No renderer takes the font textures; egui asserts that someone did.
            output.textures_delta.clear();
        }
    }

    fn drag(button: egui::PointerButton) -> impl Fn(usize) -> Vec<egui::Event> {
        move |frame| {
            let at = |x: f32| egui::pos2(400.0 + x, 300.0);
            let press = |pos, pressed| egui::Event::PointerButton {
                pos,
                button,
                pressed,
                modifiers: egui::Modifiers::NONE,
            };
            match frame {
                0 => vec![egui::Event::PointerMoved(at(0.0))],
                1 => vec![press(at(0.0), true)],
                2..=6 => vec![egui::Event::PointerMoved(at(20.0 * (frame - 1) as f32))],
                7 => vec![press(at(100.0), false)],
                _ => vec![],
            }
        }
    }

    #[test]
    fn primary_drag_orbits_secondary_drag_pans() {
        let start = OrbitCamera::looking_at(Point3::origin(), 1.0);
        let mut cam = start;
        run(&mut cam, 9, drag(egui::PointerButton::Primary));
        assert!(
            cam.yaw_rad < start.yaw_rad - 0.1,
            "drag right turns the view"
        );
        assert_eq!(cam.target_m, start.target_m);

        let mut cam = start;
        run(&mut cam, 9, drag(egui::PointerButton::Secondary));
        assert_eq!(cam.yaw_rad, start.yaw_rad);
        assert!((cam.target_m - start.target_m).norm() > 0.01, "pans");

        let mut cam = start;
        run(&mut cam, 40, |frame| {
            let mut e = vec![egui::Event::PointerMoved(egui::pos2(400.0, 300.0))];
            if frame == 1 {
                e.push(egui::Event::MouseWheel {
                    unit: egui::MouseWheelUnit::Point,
                    delta: egui::vec2(0.0, 100.0),
                    phase: egui::TouchPhase::Move,
                    source: egui::MouseWheelSource::Wheel,
                    modifiers: egui::Modifiers::NONE,
                });
            }
            e
        });
        assert!(
            cam.distance_m < 0.9 * start.distance_m,
            "scroll up zooms in"
        );
    }
}
