//! 6-DoF input for the console: the haptic device trait and its implementations.
//!
//! A device (mouse and keyboard, SpaceMouse, scripted, and gamepads with the `gamepad`
//! feature) is polled with the caller's clock and yields a [`DeviceSample`];
//! [`CursorMapping`] turns device motion into the cursor pose in the scene (scale, axis
//! alignment, clutch);
//! [`TriangleSurface`] snaps the cursor to the fitted patient surface and
//! [`probe_pose_at`] turns the snapped point into a landing goal; [`VirtualWall`] gives
//! devices with force output the surface to feel. Everything but the device shells is
//! sans-IO.

mod device;
pub mod devices;
mod error;
mod mapping;
mod probe;
mod rate;
mod surface;
mod wall;

pub use device::{Buttons, DeviceSample, HapticDevice};
#[cfg(feature = "gamepad")]
pub use devices::gamepad::Gamepad;
pub use devices::gamepad_map::{GamepadAxes, GamepadRates, apply_deadzone, gamepad_rates};
pub use devices::mouse_keyboard::{KeyboardMouseInput, MouseKeyboard};
pub use devices::scripted::ScriptedDevice;
pub use devices::spacemouse::{DEFAULT_SPNAV_SOCKET, SpaceMouse, spnav_socket_path};
pub use devices::spacemouse_map::{SpaceMouseConfig, SpaceMouseState};
pub use devices::spnav::{SPNAV_RECORD_BYTES, SpnavDecoder, SpnavEvent, encode_record};
pub use error::HapticError;
pub use mapping::CursorMapping;
pub use probe::probe_pose_at;
pub use rate::{
    DEFAULT_MAX_DT_S, DEFAULT_RATE_RAD_PER_S, DEFAULT_SPEED_M_PER_S, DEFAULT_WORKSPACE_HALF_M,
    RateIntegrator,
};
pub use surface::{SurfacePoint, TriangleSurface};
pub use wall::VirtualWall;

/// Whether this build has the gamepad device (`Gamepad`, through gilrs): the `gamepad`
/// feature, off by default because gilrs links libudev.
pub const GAMEPAD_SUPPORTED: bool = cfg!(feature = "gamepad");
