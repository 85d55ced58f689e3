//! Drawing one frame inside the egui_glow paint callback, layer by layer: the cloud,
//! the opaque meshes, spheres and the probe, the lines, then the transparent meshes far
//! to near; and putting back the GL state egui_glow does not reset.

#![allow(unsafe_code)]

use eframe::egui;
use glow::HasContext as _;
use nalgebra::{Matrix4, Vector3};

use super::gpu::{FrameData, Gpu};
use super::mesh::GpuMesh;
use super::program::ShadedProgram;

impl Gpu {
    /// Draws one frame; called inside the egui_glow paint callback.
    pub(super) fn paint(
        &mut self,
        gl: &glow::Context,
        info: &egui::PaintCallbackInfo,
        frame: &FrameData,
    ) {
        if self.destroyed {
            return;
        }
        let viewport = info.viewport_in_pixels();
        if viewport.width_px <= 0 || viewport.height_px <= 0 {
            return;
        }
        let (w_px, h_px) = (viewport.width_px as f32, viewport.height_px as f32);
        let clip_from_world = frame.camera.clip_from_world(w_px / h_px);
        if !finite_matrix(&clip_from_world) {
            return;
        }
        let eye_m = frame.camera.eye_m();
        let ppp = if info.pixels_per_point.is_finite() && info.pixels_per_point > 0.0 {
            info.pixels_per_point
        } else {
            1.0
        };
        self.upload(gl, frame);

        // SAFETY: called from egui_glow's paint callback, so the context is current; every
        // object drawn is ours and alive (`destroyed` checked above); draw counts match
        // the uploaded data and indices were validated on upload. The state changed here
        // is put back at the end.
        unsafe {
            // eframe clears only colour; the scissor (the clip rect) keeps this clear inside
            // the viewport.
            gl.depth_mask(true);
            gl.clear_depth_f32(1.0);
            gl.clear(glow::DEPTH_BUFFER_BIT);
            gl.enable(glow::DEPTH_TEST);
            gl.depth_func(glow::LEQUAL);
            gl.disable(glow::BLEND);

            // Opaque: the cloud.
            if self.points.count > 0 {
                let p = &self.programs.points;
                let size = frame
                    .points
                    .as_ref()
                    .map_or(2.0, |l| l.size_px)
                    .clamp(1.0, 64.0);
                let size = if size.is_finite() { size } else { 2.0 };
                if !self.embedded {
                    gl.enable(glow::PROGRAM_POINT_SIZE);
                }
                gl.use_program(Some(p.program));
                gl.uniform_matrix_4_f32_slice(
                    p.clip_from_world.as_ref(),
                    false,
                    clip_from_world.as_slice(),
                );
                gl.uniform_1_f32(p.size_px.as_ref(), size * ppp);
                gl.bind_vertex_array(Some(self.points.vao));
                gl.draw_arrays(glow::POINTS, 0, self.points.count);
                if !self.embedded {
                    gl.disable(glow::PROGRAM_POINT_SIZE);
                }
            }

            // Opaque: shaded meshes, spheres, probe.
            let s = &self.programs.shaded;
            gl.use_program(Some(s.program));
            gl.uniform_matrix_4_f32_slice(
                s.clip_from_world.as_ref(),
                false,
                clip_from_world.as_slice(),
            );
            gl.uniform_3_f32(s.eye_m.as_ref(), eye_m.x, eye_m.y, eye_m.z);
            let identity = Matrix4::<f32>::identity();
            for (layer, slot) in frame.meshes.iter().zip(&self.meshes) {
                let c = unmultiplied(layer.colour);
                if c[3] >= 0.999 && slot.mesh.count > 0 {
                    draw_shaded(
                        gl,
                        s,
                        &slot.mesh,
                        &identity,
                        [c[0], c[1], c[2], 1.0],
                        0,
                        None,
                    );
                }
            }
            for sphere in &frame.spheres {
                let r = sphere.radius_m;
                let centre = Vector3::from(sphere.centre_m);
                if !(r.is_finite() && r > 0.0 && centre.iter().all(|v| v.is_finite())) {
                    continue;
                }
                let model = Matrix4::new_translation(&centre) * Matrix4::new_scaling(r);
                let c = unmultiplied(sphere.colour);
                draw_shaded(
                    gl,
                    s,
                    &self.sphere,
                    &model,
                    [c[0], c[1], c[2], 1.0],
                    0,
                    None,
                );
            }
            if let Some(world_from_probe_tip) = &frame.probe {
                let model = world_from_probe_tip.to_homogeneous();
                if finite_matrix(&model) {
                    for part in &self.probe_parts {
                        let [r, g, b] = part.colour_linear;
                        draw_shaded(
                            gl,
                            s,
                            &self.probe,
                            &model,
                            [r, g, b, 1.0],
                            part.first_index,
                            Some(part.index_count),
                        );
                    }
                }
            }

            // Lines: depth-tested (the cloud and opaque meshes hide them), blended so
            // translucent colours work.
            gl.enable(glow::BLEND);
            gl.blend_equation(glow::FUNC_ADD);
            gl.blend_func_separate(
                glow::ONE,
                glow::ONE_MINUS_SRC_ALPHA,
                glow::ONE_MINUS_DST_ALPHA,
                glow::ONE,
            );
            if self.lines.count > 0 {
                let l = &self.programs.lines;
                gl.use_program(Some(l.program));
                gl.uniform_matrix_4_f32_slice(
                    l.clip_from_world.as_ref(),
                    false,
                    clip_from_world.as_slice(),
                );
                gl.uniform_2_f32(l.viewport_px.as_ref(), w_px, h_px);
                gl.uniform_1_f32(l.half_width_px.as_ref(), 0.5 * frame.line_width_px * ppp);
                gl.bind_vertex_array(Some(self.lines.vao));
                gl.draw_arrays(glow::TRIANGLES, 0, self.lines.count);
            }

            // Transparent meshes last, far to near, without writing depth: they tint what
            // is behind them but hide nothing. Two passes each (back faces, then front)
            // give one closed mesh a stable look without sorting triangles.
            let mut transparent: Vec<(f32, usize)> = frame
                .meshes
                .iter()
                .zip(&self.meshes)
                .enumerate()
                .filter(|(_, (layer, slot))| {
                    let a = unmultiplied(layer.colour)[3];
                    a < 0.999 && a > 0.0 && slot.mesh.count > 0
                })
                .map(|(i, (_, slot))| ((slot.centre_m - eye_m).norm_squared(), i))
                .collect();
            if !transparent.is_empty() {
                transparent.sort_by(|a, b| b.0.total_cmp(&a.0));
                gl.use_program(Some(s.program));
                gl.depth_mask(false);
                gl.enable(glow::CULL_FACE);
                for (_, i) in transparent {
                    let (Some(layer), Some(slot)) = (frame.meshes.get(i), self.meshes.get(i))
                    else {
                        continue;
                    };
                    let c = unmultiplied(layer.colour);
                    for cull in [glow::FRONT, glow::BACK] {
                        gl.cull_face(cull);
                        draw_shaded(gl, s, &slot.mesh, &identity, c, 0, None);
                    }
                }
                gl.cull_face(glow::BACK);
                gl.disable(glow::CULL_FACE);
            }

            // Put back what egui_glow does not reset.
            gl.depth_mask(true);
            gl.depth_func(glow::LESS);
            gl.disable(glow::DEPTH_TEST);
            gl.bind_vertex_array(None);
            gl.bind_buffer(glow::ARRAY_BUFFER, None);
            gl.use_program(None);
        }
    }
}

fn finite_matrix(m: &Matrix4<f32>) -> bool {
    m.iter().all(|v| v.is_finite())
}

/// Linear unmultiplied RGB and alpha from egui's premultiplied linear colour; bad values
/// become opaque grey.
fn unmultiplied(colour: egui::Rgba) -> [f32; 4] {
    let c = colour.to_rgba_unmultiplied();
    if c.iter().all(|v| v.is_finite()) {
        c.map(|v| v.clamp(0.0, 1.0))
    } else {
        [0.5, 0.5, 0.5, 1.0]
    }
}

/// Draws an indexed shaded mesh (or `index_count` indices from `first_index`) with the
/// shaded program already in use.
fn draw_shaded(
    gl: &glow::Context,
    program: &ShadedProgram,
    mesh: &GpuMesh,
    world_from_model: &Matrix4<f32>,
    colour: [f32; 4],
    first_index: usize,
    index_count: Option<usize>,
) {
    let total = usize::try_from(mesh.count).unwrap_or(0);
    let count = index_count.unwrap_or(total);
    if first_index.saturating_add(count) > total || count == 0 {
        return;
    }
    let (Ok(count), Ok(offset)) = (i32::try_from(count), i32::try_from(first_index * 4)) else {
        return;
    };
    // SAFETY: current context (inside the paint callback); the index range was checked
    // against the uploaded index count above.
    unsafe {
        gl.uniform_matrix_4_f32_slice(
            program.world_from_model.as_ref(),
            false,
            world_from_model.as_slice(),
        );
        gl.uniform_4_f32(
            program.colour.as_ref(),
            colour[0],
            colour[1],
            colour[2],
            colour[3],
        );
        gl.bind_vertex_array(Some(mesh.vao));
        gl.draw_elements(glow::TRIANGLES, count, glow::UNSIGNED_INT, offset);
    }
}
