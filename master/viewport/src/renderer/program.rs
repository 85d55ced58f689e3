//! The shader programs: the GLSL sources of the points, shaded and lines programs,
//! compiling and linking them, and their uniform locations.

#![allow(unsafe_code)]

use glow::HasContext as _;

use super::error::{ViewportError, created};

/// The cloud's program: coloured points of a set size.
pub(super) struct PointsProgram {
    pub(super) program: glow::Program,
    pub(super) clip_from_world: Option<glow::UniformLocation>,
    pub(super) size_px: Option<glow::UniformLocation>,
}

/// The meshes', spheres' and probe's program: one colour, lit by a headlight.
pub(super) struct ShadedProgram {
    pub(super) program: glow::Program,
    pub(super) clip_from_world: Option<glow::UniformLocation>,
    pub(super) world_from_model: Option<glow::UniformLocation>,
    pub(super) eye_m: Option<glow::UniformLocation>,
    pub(super) colour: Option<glow::UniformLocation>,
}

/// The polylines' program: screen-facing strips of a set width.
pub(super) struct LinesProgram {
    pub(super) program: glow::Program,
    pub(super) clip_from_world: Option<glow::UniformLocation>,
    pub(super) viewport_px: Option<glow::UniformLocation>,
    pub(super) half_width_px: Option<glow::UniformLocation>,
}

/// The three programs, linked, with their uniform locations.
pub(super) struct Programs {
    pub(super) points: PointsProgram,
    pub(super) shaded: ShadedProgram,
    pub(super) lines: LinesProgram,
}

impl Programs {
    /// Compiles and links the programs (GLSL `330 core` on desktop GL, `300 es` on GLES)
    /// and looks up their uniforms.
    pub(super) fn new(gl: &glow::Context) -> Result<Programs, ViewportError> {
        let points = program(gl, "points", POINTS_VS, POINTS_FS)?;
        let shaded = program(gl, "shaded", SHADED_VS, SHADED_FS)?;
        let lines = program(gl, "lines", LINES_VS, LINES_FS)?;
        // SAFETY: current context; the programs were just linked.
        let (points, shaded, lines) = unsafe {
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
        Ok(Programs {
            points,
            shaded,
            lines,
        })
    }

    /// Deletes the programs (once: `Gpu::destroy` sets `destroyed`).
    pub(super) fn delete(&self, gl: &glow::Context) {
        // SAFETY: current context; the programs are ours and deleted once.
        unsafe {
            gl.delete_program(self.points.program);
            gl.delete_program(self.shaded.program);
            gl.delete_program(self.lines.program);
        }
    }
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
