//! The console's 3-D viewport: an orbit camera and an OpenGL scene renderer drawn inside
//! egui through a glow paint callback.
