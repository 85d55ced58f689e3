//! GL buffers: a vertex array with its interleaved vertex buffer (and index buffer), its
//! attribute layout, and uploads into it.

#![allow(unsafe_code)]

use glow::HasContext as _;

use super::error::{ViewportError, created};
use crate::geometry::ShadedMesh;

/// A vertex array with its buffers and how many vertices or indices to draw.
pub(super) struct GpuMesh {
    pub(super) vao: glow::VertexArray,
    vbo: glow::Buffer,
    ibo: Option<glow::Buffer>,
    pub(super) count: i32,
}

fn bytes<T: bytemuck::Pod>(data: &[T]) -> &[u8] {
    bytemuck::cast_slice(data)
}

/// A float attribute at `offset` bytes in an interleaved vertex of `stride` bytes.
pub(super) struct Attribute {
    location: u32,
    components: i32,
    kind: u32,
    normalized: bool,
    offset: i32,
}

pub(super) const fn float_attr(location: u32, components: i32, offset: i32) -> Attribute {
    Attribute {
        location,
        components,
        kind: glow::FLOAT,
        normalized: false,
        offset,
    }
}

pub(super) const fn colour_attr(location: u32, offset: i32) -> Attribute {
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
pub(super) fn gpu_mesh(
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

/// A vertex array for a [`ShadedMesh`]: position and normal, indexed.
pub(super) fn shaded_gpu_mesh(gl: &glow::Context) -> Result<GpuMesh, ViewportError> {
    gpu_mesh(gl, 24, &[float_attr(0, 3, 0), float_attr(1, 3, 12)], true)
}

impl GpuMesh {
    /// Replaces the vertex data and sets the draw count to the vertex count.
    pub(super) fn upload_vertices<T: bytemuck::Pod>(&mut self, gl: &glow::Context, vertices: &[T]) {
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
    pub(super) fn upload_indexed(&mut self, gl: &glow::Context, mesh: &ShadedMesh) {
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

    /// Deletes the vertex array and its buffers.
    pub(super) fn delete(&self, gl: &glow::Context) {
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
