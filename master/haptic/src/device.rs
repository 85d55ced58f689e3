//! What every device produces and the trait the console polls.

use nalgebra::{Isometry3, Vector3};

use crate::HapticError;

/// Semantic buttons every device maps its raw buttons onto.
///
/// The console reacts to meanings, not to device-specific button numbers, so one code
/// path serves the mouse, gamepads, the SpaceMouse and the scripted test device.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Buttons {
    /// Take the current cursor as the landing goal.
    pub pick: bool,
    /// Held: the cursor is decoupled from the device so the device can be re-centred
    /// (haptic indexing).
    pub clutch: bool,
    /// Snap the cursor onto the fitted surface (the surface normal becomes the probe axis).
    pub snap: bool,
    /// Held while the operator approves a motion (dead-man style confirmation).
    pub approve_hold: bool,
}

/// One reading of a device: its pose in the device's own workspace (metres, radians) and
/// buttons.
///
/// Velocity devices report an integrated pose, so the mapping treats all devices alike.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DeviceSample {
    /// Pose of the handle (stylus, cap, virtual handle) in the device's base frame.
    pub device_from_handle: Isometry3<f64>,
    /// Semantic button state at this reading.
    pub buttons: Buttons,
}

impl DeviceSample {
    /// A sample at the device origin with no buttons held: the rest pose of velocity
    /// devices.
    pub fn rest() -> Self {
        Self {
            device_from_handle: Isometry3::identity(),
            buttons: Buttons::default(),
        }
    }

    /// Whether every number in the pose is finite; non-finite samples are ignored by the
    /// mapping rather than poisoning the cursor.
    pub fn is_finite(&self) -> bool {
        isometry_is_finite(&self.device_from_handle)
    }
}

/// Whether an isometry's translation and rotation quaternion are all finite.
pub(crate) fn isometry_is_finite(pose: &Isometry3<f64>) -> bool {
    pose.translation.vector.iter().all(|v| v.is_finite())
        && pose.rotation.coords.iter().all(|v| v.is_finite())
}

/// A 6-DoF input device.
///
/// Velocity devices (SpaceMouse, gamepad, keyboard) integrate their rates into a pose
/// inside a bounded workspace so every device looks like a position device to the
/// mapping.
pub trait HapticDevice: Send {
    /// A human-readable name for the device picker and logs.
    fn name(&self) -> &str;

    /// The latest state at `now_s` (seconds, caller's monotonic clock), draining pending
    /// input. `None` when no sample yet.
    fn poll(&mut self, now_s: f64) -> Result<Option<DeviceSample>, HapticError>;

    /// Whether [`HapticDevice::set_force`] reaches the operator's hand, so the console
    /// knows whether to compute the virtual wall.
    fn has_force_output(&self) -> bool {
        false
    }

    /// Commands a force on the handle (device frame, newtons); devices without output
    /// ignore it.
    fn set_force(&mut self, force_n: Vector3<f64>) -> Result<(), HapticError> {
        let _ = force_n;
        Ok(())
    }
}
