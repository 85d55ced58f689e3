//! Device implementations, one file each, with their sans-IO mappings split out.

#[cfg(feature = "gamepad")]
pub mod gamepad;
pub mod gamepad_map;
pub mod mouse_keyboard;
pub mod scripted;
pub mod spacemouse;
pub mod spacemouse_map;
pub mod spnav;
