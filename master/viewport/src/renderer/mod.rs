//! The OpenGL side: shaders, buffers and the egui_glow paint callback. The only part of
//! the crate that calls GL, so the only one allowed `unsafe` (every glow call is `unsafe`).
//!
//! # Modules
//!
//! - `viewport`: [`Viewport3d`], the face the app holds: it shares the GL objects with
//!   the paint callback and hands each frame's camera and scene to it. No GL calls.
//! - `gpu`: every GL object the viewport owns, and what each frame uploads (only what
//!   changed). No GL calls of its own.
//! - `program`: the GLSL sources, compiling and linking them, their uniforms.
//! - `mesh`: vertex arrays and buffers, their attribute layouts and uploads.
//! - `paint`: one frame's drawing inside the callback, layer by layer.
//! - `error`: [`ViewportError`].
//!
//! # Where `unsafe` is allowed
//!
//! The crate denies `unsafe_code` (master/viewport/Cargo.toml). Exactly the three modules
//! that call GL, `program`, `mesh` and `paint`, allow it with `#![allow(unsafe_code)]` at
//! their top, and every `unsafe` block in them carries a `SAFETY:` note (clippy's
//! `undocumented_unsafe_blocks` holds that). A GL call anywhere else does not compile.
//!
//! # GL state in the callback
//!
//! On entering the callback, as measured: depth test and cull off, scissor on at the clip
//! rect, premultiplied blending on, the viewport set to the callback's rect. egui_glow
//! restores scissor, cull enable, depth test enable, blending, viewport, its program and
//! its vertex array after the callback, but not the depth mask, depth function,
//! `PROGRAM_POINT_SIZE`, cull mode or buffer bindings: the callback puts those back itself
//! (`paint`).

mod error;
mod gpu;
mod mesh;
mod paint;
mod program;
mod viewport;

pub use error::ViewportError;
pub use viewport::{DEFAULT_LINE_WIDTH_PX, Viewport3d};
