//! The OpenGL side: shaders, buffers and the egui_glow paint callback. The only module
//! that calls GL, so the only one allowed `unsafe` (every glow call is `unsafe`).
//!
//! GL state on entering the callback (measured in the spike, issue 6): depth test and cull
//! off, scissor on at the clip rect, premultiplied blending on, the viewport set to the
//! callback's rect. egui_glow restores scissor, cull enable, depth test enable, blending,
//! viewport, its program and its vertex array after the callback, but not the depth mask,
//! depth function, `PROGRAM_POINT_SIZE`, cull mode or buffer bindings: the callback puts
//! those back itself.

#![allow(unsafe_code)]

use std::sync::{Arc, Mutex, PoisonError};

use eframe::egui;
use glow::HasContext as _;
use nalgebra::{Isometry3, Matrix4, Point3, Vector3};

use crate::camera::OrbitCamera;
use crate::geometry::{self, ProbePart, ShadedMesh};
use crate::scene::{LineLayer, MeshLayer, PointLayer, Scene, Sphere};

/// Width of the scene's polylines (egui points, scaled by pixels per point): core-profile
/// GL only promises 1 px for `GL_LINES`, too thin to see on the skin, so lines are drawn as
/// screen-facing strips.
pub const DEFAULT_LINE_WIDTH_PX: f32 = 3.0;

/// Icosphere subdivisions for [`Sphere`]s: 320 triangles, round at cursor sizes.
const SPHERE_SUBDIVISIONS: u32 = 2;

/// What can go wrong creating the viewport's GL objects.
#[derive(Debug, thiserror::Error)]
pub enum ViewportError {
    /// The driver refused to create an object (out of memory, lost context).
    #[error("could not create a GL {what}: {message}")]
    Create {
        /// Which kind of object ("buffer", "vertex array", "shader", "program").
        what: &'static str,
        /// The driver's message.
        message: String,
    },
    /// A shader did not compile (a driver without GLSL 3.30 core / 3.00 es).
    #[error("the {stage} shader of the {program} program did not compile: {log}")]
    ShaderCompile {
        /// Which program ("points", "shaded", "lines").
        program: &'static str,
        /// "vertex" or "fragment".
        stage: &'static str,
        /// The compiler's log.
        log: String,
    },
    /// A program did not link.
    #[error("the {program} program did not link: {log}")]
    ProgramLink {
        /// Which program.
        program: &'static str,
        /// The linker's log.
        log: String,
    },
}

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

/// What one frame's callback draws: the camera and the scene's layers (big arrays shared
/// through their `Arc`s, not copied).
struct FrameData {
    camera: OrbitCamera,
    points: Option<PointLayer>,
    meshes: Vec<MeshLayer>,
    lines: Vec<LineLayer>,
    spheres: Vec<Sphere>,
    probe: Option<Isometry3<f32>>,
    line_width_px: f32,
}

/// Identifies uploaded data: the layer's version and its arrays' allocations, so a
/// different `Arc` is uploaded even if the app forgot to bump the version.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct UploadKey {
    version: u64,
    first: usize,
    second: usize,
}

struct PointsProgram {
    program: glow::Program,
    clip_from_world: Option<glow::UniformLocation>,
    size_px: Option<glow::UniformLocation>,
}

struct ShadedProgram {
    program: glow::Program,
    clip_from_world: Option<glow::UniformLocation>,
    world_from_model: Option<glow::UniformLocation>,
    eye_m: Option<glow::UniformLocation>,
    colour: Option<glow::UniformLocation>,
}

struct LinesProgram {
    program: glow::Program,
    clip_from_world: Option<glow::UniformLocation>,
    viewport_px: Option<glow::UniformLocation>,
    half_width_px: Option<glow::UniformLocation>,
}

/// A vertex array with its buffers and how many vertices or indices to draw.
struct GpuMesh {
    vao: glow::VertexArray,
    vbo: glow::Buffer,
    ibo: Option<glow::Buffer>,
    count: i32,
}

struct UploadedMesh {
    mesh: GpuMesh,
    key: Option<UploadKey>,
    /// Centre of the mesh's bounding box (world, m), for sorting transparent meshes.
    centre_m: Point3<f32>,
}

struct Gpu {
    embedded: bool,
    destroyed: bool,
    points_program: PointsProgram,
    shaded_program: ShadedProgram,
    lines_program: LinesProgram,
    points: GpuMesh,
    points_key: Option<UploadKey>,
    lines: GpuMesh,
    sphere: GpuMesh,
    probe: GpuMesh,
    probe_parts: Vec<ProbePart>,
    meshes: Vec<UploadedMesh>,
}

const POINTS_VS: &str = r#"
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec4 a_colour;
uniform mat4 u_clip_from_world;
uniform float u_size_px;
out vec4 v_colour;
void main() {
    gl_Position = u_clip_from_world * vec4(a_pos, 1.0);
    gl_PointSize = u_size_px;
    v_colour = a_colour;
}
"#;

const POINTS_FS: &str = r#"
in vec4 v_colour;
out vec4 o_colour;
void main() { o_colour = vec4(v_colour.rgb, 1.0); }
"#;

const SHADED_VS: &str = r#"
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec3 a_normal;
uniform mat4 u_clip_from_world;
uniform mat4 u_world_from_model;
out vec3 v_normal_world;
out vec3 v_pos_world;
void main() {
    vec4 world = u_world_from_model * vec4(a_pos, 1.0);
    gl_Position = u_clip_from_world * world;
    v_pos_world = world.xyz;
    v_normal_world = mat3(u_world_from_model) * a_normal;
}
"#;

// Lambert with a light at the eye (a headlight), two-sided so open meshes light from
// inside too; lit in linear space, written gamma-encoded and premultiplied as egui does.
const SHADED_FS: &str = r#"
in vec3 v_normal_world;
in vec3 v_pos_world;
uniform vec3 u_eye_m;
uniform vec4 u_colour;
out vec4 o_colour;
vec3 srgb_from_linear(vec3 c) {
    c = clamp(c, 0.0, 1.0);
    return mix(c * 12.92, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(vec3(0.0031308), c));
}
void main() {
    vec3 n = normalize(v_normal_world);
    vec3 towards_eye = normalize(u_eye_m - v_pos_world);
    float lambert = abs(dot(n, towards_eye));
    vec3 lit = u_colour.rgb * (0.2 + 0.8 * lambert);
    o_colour = vec4(srgb_from_linear(lit) * u_colour.a, u_colour.a);
}
"#;

// Each vertex knows its segment's other end and pushes itself sideways, perpendicular to
// the segment on screen, by half the width.
const LINES_VS: &str = r#"
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec3 a_other;
layout(location = 2) in float a_side;
layout(location = 3) in vec4 a_colour;
uniform mat4 u_clip_from_world;
uniform vec2 u_viewport_px;
uniform float u_half_width_px;
out vec4 v_colour;
void main() {
    vec4 here = u_clip_from_world * vec4(a_pos, 1.0);
    vec4 there = u_clip_from_world * vec4(a_other, 1.0);
    vec2 here_px = here.xy / max(abs(here.w), 1e-6) * u_viewport_px;
    vec2 there_px = there.xy / max(abs(there.w), 1e-6) * u_viewport_px;
    vec2 d = there_px - here_px;
    float len = length(d);
    vec2 dir = len > 1e-6 ? d / len : vec2(1.0, 0.0);
    vec2 normal = vec2(-dir.y, dir.x);
    here.xy += normal * a_side * u_half_width_px * 2.0 / u_viewport_px * here.w;
    gl_Position = here;
    v_colour = a_colour;
}
"#;

const LINES_FS: &str = r#"
in vec4 v_colour;
out vec4 o_colour;
void main() { o_colour = v_colour; }
"#;

fn created<T>(what: &'static str, r: Result<T, String>) -> Result<T, ViewportError> {
    r.map_err(|message| ViewportError::Create { what, message })
}

fn bytes<T: bytemuck::Pod>(data: &[T]) -> &[u8] {
    bytemuck::cast_slice(data)
}

/// Compiles and links one program; on failure deletes what it made.
fn program(
    gl: &glow::Context,
    name: &'static str,
    vertex: &str,
    fragment: &str,
) -> Result<glow::Program, ViewportError> {
    let header = if gl.version().is_embedded {
        "#version 300 es\nprecision highp float;\n"
    } else {
        "#version 330 core\n"
    };
    // SAFETY: `gl` is the current context (eframe hands it out on the UI thread with the
    // context current); every object used here is created here and deleted on failure.
    unsafe {
        let program = created("program", gl.create_program())?;
        let mut shaders = Vec::new();
        for (kind, stage, source) in [
            (glow::VERTEX_SHADER, "vertex", vertex),
            (glow::FRAGMENT_SHADER, "fragment", fragment),
        ] {
            let shader = match created("shader", gl.create_shader(kind)) {
                Ok(s) => s,
                Err(e) => {
                    shaders.iter().for_each(|&s| gl.delete_shader(s));
                    gl.delete_program(program);
                    return Err(e);
                }
            };
            gl.shader_source(shader, &format!("{header}{source}"));
            gl.compile_shader(shader);
            shaders.push(shader);
            if !gl.get_shader_compile_status(shader) {
                let log = gl.get_shader_info_log(shader);
                shaders.iter().for_each(|&s| gl.delete_shader(s));
                gl.delete_program(program);
                return Err(ViewportError::ShaderCompile {
                    program: name,
                    stage,
                    log,
                });
            }
            gl.attach_shader(program, shader);
        }
        gl.link_program(program);
        let linked = gl.get_program_link_status(program);
        for &s in &shaders {
            gl.detach_shader(program, s);
            gl.delete_shader(s);
        }
        if !linked {
            let log = gl.get_program_info_log(program);
            gl.delete_program(program);
            return Err(ViewportError::ProgramLink { program: name, log });
        }
        Ok(program)
    }
}

/// A float attribute at `offset` bytes in an interleaved vertex of `stride` bytes.
struct Attribute {
    location: u32,
    components: i32,
    kind: u32,
    normalized: bool,
    offset: i32,
}

const fn float_attr(location: u32, components: i32, offset: i32) -> Attribute {
    Attribute {
        location,
        components,
        kind: glow::FLOAT,
        normalized: false,
        offset,
    }
}

const fn colour_attr(location: u32, offset: i32) -> Attribute {
    Attribute {
        location,
        components: 4,
        kind: glow::UNSIGNED_BYTE,
        normalized: true,
        offset,
    }
}

/// Creates a vertex array with one interleaved vertex buffer (and an index buffer if
/// `indexed`), both initially empty.
fn gpu_mesh(
    gl: &glow::Context,
    stride: i32,
    attributes: &[Attribute],
    indexed: bool,
) -> Result<GpuMesh, ViewportError> {
    // SAFETY: current context; the vertex array and buffers are created here, bound only
    // while they are set up, and unbound before returning.
    unsafe {
        let vao = created("vertex array", gl.create_vertex_array())?;
        let vbo = created("buffer", gl.create_buffer())?;
        let ibo = if indexed {
            Some(created("buffer", gl.create_buffer())?)
        } else {
            None
        };
        gl.bind_vertex_array(Some(vao));
        gl.bind_buffer(glow::ARRAY_BUFFER, Some(vbo));
        for a in attributes {
            gl.enable_vertex_attrib_array(a.location);
            gl.vertex_attrib_pointer_f32(
                a.location,
                a.components,
                a.kind,
                a.normalized,
                stride,
                a.offset,
            );
        }
        if let Some(ibo) = ibo {
            // Recorded in the vertex array.
            gl.bind_buffer(glow::ELEMENT_ARRAY_BUFFER, Some(ibo));
        }
        gl.bind_vertex_array(None);
        gl.bind_buffer(glow::ARRAY_BUFFER, None);
        Ok(GpuMesh {
            vao,
            vbo,
            ibo,
            count: 0,
        })
    }
}

fn shaded_gpu_mesh(gl: &glow::Context) -> Result<GpuMesh, ViewportError> {
    gpu_mesh(gl, 24, &[float_attr(0, 3, 0), float_attr(1, 3, 12)], true)
}

impl GpuMesh {
    /// Replaces the vertex data and sets the draw count to the vertex count.
    fn upload_vertices<T: bytemuck::Pod>(&mut self, gl: &glow::Context, vertices: &[T]) {
        let Ok(count) = i32::try_from(vertices.len()) else {
            self.count = 0;
            return;
        };
        // SAFETY: current context; `vbo` is ours and alive (not destroyed: callers check);
        // `buffer_data` copies the slice before returning.
        unsafe {
            gl.bind_buffer(glow::ARRAY_BUFFER, Some(self.vbo));
            gl.buffer_data_u8_slice(glow::ARRAY_BUFFER, bytes(vertices), glow::DYNAMIC_DRAW);
            gl.bind_buffer(glow::ARRAY_BUFFER, None);
        }
        self.count = count;
    }

    /// Replaces vertices and indices; the draw count becomes the index count. Indices
    /// must be in range (the geometry module guarantees it).
    fn upload_indexed(&mut self, gl: &glow::Context, mesh: &ShadedMesh) {
        let Some(ibo) = self.ibo else { return };
        let Ok(count) = i32::try_from(mesh.indices.len()) else {
            self.count = 0;
            return;
        };
        self.upload_vertices(gl, &mesh.vertices);
        // SAFETY: current context; the element buffer is bound through our vertex array so
        // the binding stays recorded in it; data copied before returning.
        unsafe {
            gl.bind_vertex_array(Some(self.vao));
            gl.bind_buffer(glow::ELEMENT_ARRAY_BUFFER, Some(ibo));
            gl.buffer_data_u8_slice(
                glow::ELEMENT_ARRAY_BUFFER,
                bytes(&mesh.indices),
                glow::DYNAMIC_DRAW,
            );
            gl.bind_vertex_array(None);
        }
        self.count = count;
    }

    fn delete(&self, gl: &glow::Context) {
        // SAFETY: current context; the objects are ours and deleted once (`Gpu::destroy`
        // sets `destroyed`).
        unsafe {
            gl.delete_vertex_array(self.vao);
            gl.delete_buffer(self.vbo);
            if let Some(ibo) = self.ibo {
                gl.delete_buffer(ibo);
            }
        }
    }
}

fn upload_key<A, B>(version: u64, first: &Arc<A>, second: &Arc<B>) -> UploadKey {
    UploadKey {
        version,
        first: Arc::as_ptr(first) as usize,
        second: Arc::as_ptr(second) as usize,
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

impl Gpu {
    fn new(gl: &glow::Context) -> Result<Gpu, ViewportError> {
        let embedded = gl.version().is_embedded;
        let points = program(gl, "points", POINTS_VS, POINTS_FS)?;
        let shaded = program(gl, "shaded", SHADED_VS, SHADED_FS)?;
        let lines = program(gl, "lines", LINES_VS, LINES_FS)?;
        // SAFETY: current context; the programs were just linked.
        let (points_program, shaded_program, lines_program) = unsafe {
            let u = |p, name: &str| gl.get_uniform_location(p, name);
            (
                PointsProgram {
                    program: points,
                    clip_from_world: u(points, "u_clip_from_world"),
                    size_px: u(points, "u_size_px"),
                },
                ShadedProgram {
                    program: shaded,
                    clip_from_world: u(shaded, "u_clip_from_world"),
                    world_from_model: u(shaded, "u_world_from_model"),
                    eye_m: u(shaded, "u_eye_m"),
                    colour: u(shaded, "u_colour"),
                },
                LinesProgram {
                    program: lines,
                    clip_from_world: u(lines, "u_clip_from_world"),
                    viewport_px: u(lines, "u_viewport_px"),
                    half_width_px: u(lines, "u_half_width_px"),
                },
            )
        };
        let points = gpu_mesh(gl, 16, &[float_attr(0, 3, 0), colour_attr(1, 12)], false)?;
        let lines = gpu_mesh(
            gl,
            32,
            &[
                float_attr(0, 3, 0),
                float_attr(1, 3, 12),
                float_attr(2, 1, 24),
                colour_attr(3, 28),
            ],
            false,
        )?;
        let mut sphere = shaded_gpu_mesh(gl)?;
        sphere.upload_indexed(gl, &geometry::icosphere(SPHERE_SUBDIVISIONS));
        let model = geometry::probe_model();
        let mut probe = shaded_gpu_mesh(gl)?;
        probe.upload_indexed(gl, &model.mesh);
        Ok(Gpu {
            embedded,
            destroyed: false,
            points_program,
            shaded_program,
            lines_program,
            points,
            points_key: None,
            lines,
            sphere,
            probe,
            probe_parts: model.parts,
            meshes: Vec::new(),
        })
    }

    fn destroy(&mut self, gl: &glow::Context) {
        if self.destroyed {
            return;
        }
        self.destroyed = true;
        for m in [&self.points, &self.lines, &self.sphere, &self.probe] {
            m.delete(gl);
        }
        for m in &self.meshes {
            m.mesh.delete(gl);
        }
        self.meshes.clear();
        // SAFETY: current context; the programs are ours and deleted once.
        unsafe {
            gl.delete_program(self.points_program.program);
            gl.delete_program(self.shaded_program.program);
            gl.delete_program(self.lines_program.program);
        }
    }

    /// Uploads what changed since the last frame.
    fn upload(&mut self, gl: &glow::Context, frame: &FrameData) {
        match &frame.points {
            Some(layer) => {
                let key = upload_key(layer.version, &layer.positions_m, &layer.colours);
                if self.points_key != Some(key) {
                    let vertices = geometry::point_vertices(&layer.positions_m, &layer.colours);
                    self.points.upload_vertices(gl, &vertices);
                    self.points_key = Some(key);
                }
            }
            None => self.points.count = 0,
        }
        for (i, layer) in frame.meshes.iter().enumerate() {
            if i == self.meshes.len() {
                match shaded_gpu_mesh(gl) {
                    Ok(mesh) => self.meshes.push(UploadedMesh {
                        mesh,
                        key: None,
                        centre_m: Point3::origin(),
                    }),
                    // Out of GL objects: draw the meshes we have.
                    Err(_) => break,
                }
            }
            let Some(slot) = self.meshes.get_mut(i) else {
                break;
            };
            let key = upload_key(layer.version, &layer.positions_m, &layer.triangles);
            if slot.key != Some(key) {
                let shaded = geometry::shade_mesh(&layer.positions_m, &layer.triangles);
                slot.mesh.upload_indexed(gl, &shaded);
                slot.centre_m = bounding_centre(&layer.positions_m);
                slot.key = Some(key);
            }
        }
        let vertices = geometry::line_vertices(
            frame
                .lines
                .iter()
                .map(|l| (&l.points_m[..], &l.colours[..])),
            &frame.camera.view_from_world(),
            frame.camera.clip_planes_m().0,
        );
        self.lines.upload_vertices(gl, &vertices);
    }

    /// Draws one frame; called inside the egui_glow paint callback.
    fn paint(&mut self, gl: &glow::Context, info: &egui::PaintCallbackInfo, frame: &FrameData) {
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
                let p = &self.points_program;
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
            let s = &self.shaded_program;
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
                let l = &self.lines_program;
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

/// Centre of the finite points' bounding box (the origin if there are none).
fn bounding_centre(positions_m: &[[f32; 3]]) -> Point3<f32> {
    let mut lo = Vector3::repeat(f32::INFINITY);
    let mut hi = Vector3::repeat(f32::NEG_INFINITY);
    for p in positions_m
        .iter()
        .filter(|p| p.iter().all(|v| v.is_finite()))
    {
        let p = Vector3::from(*p);
        lo = lo.inf(&p);
        hi = hi.sup(&p);
    }
    if lo.iter().all(|v| v.is_finite()) {
        Point3::from((lo + hi) * 0.5)
    } else {
        Point3::origin()
    }
}
