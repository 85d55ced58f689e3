//! Mouse and keyboard in the viewport as a 6-DoF device.

use nalgebra::Vector3;

use crate::{Buttons, DeviceSample, HapticDevice, HapticError, RateIntegrator};

/// Default pointer drag gain: 0.5 mm per pixel, a 600 px drag crosses a torso.
pub const DEFAULT_M_PER_PX: f64 = 0.0005;

/// Mouse and keyboard in the viewport. Platform-neutral input (the egui app converts its
/// events into this): no egui dependency.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct KeyboardMouseInput {
    /// Translation rate from held keys, -1..1 per device axis (e.g. A/D → x, W/S → y,
    /// Q/E → z).
    pub translate: Vector3<f64>,
    /// Rotation rate from held keys, -1..1 per device axis.
    pub rotate: Vector3<f64>,
    /// Pointer motion since the previous input, in pixels (x right, y down as screens
    /// report it).
    pub pointer_delta_px: [f64; 2],
    /// Whether the pointer is dragged with the cursor modifier held; only then does
    /// pointer motion move the cursor (plain drags belong to the camera).
    pub dragging_with_modifier: bool,
    /// Semantic buttons from keys or mouse buttons.
    pub buttons: Buttons,
}

/// The viewport's mouse and keyboard as a velocity device: held keys are rates
/// integrated into a pose, a modifier-drag moves the pose in the device x/y plane
/// directly (pointer right → +x, pointer up → +y).
#[derive(Clone, Debug)]
pub struct MouseKeyboard {
    integrator: RateIntegrator,
    /// Metres of device motion per pixel of modifier-drag.
    pub m_per_px: f64,
    translate: Vector3<f64>,
    rotate: Vector3<f64>,
    pending_drag_px: [f64; 2],
    buttons: Buttons,
}

impl MouseKeyboard {
    /// A mouse/keyboard device moving at `speed_m_per_s` and turning at `rate_rad_per_s`
    /// with keys fully held.
    pub fn new(speed_m_per_s: f64, rate_rad_per_s: f64) -> Self {
        Self {
            integrator: RateIntegrator::new(speed_m_per_s, rate_rad_per_s),
            m_per_px: DEFAULT_M_PER_PX,
            translate: Vector3::zeros(),
            rotate: Vector3::zeros(),
            pending_drag_px: [0.0; 2],
            buttons: Buttons::default(),
        }
    }

    /// Feeds the latest input. Rates and buttons replace the previous ones; drag deltas
    /// add up until the next poll. Non-finite numbers count as zero.
    pub fn feed(&mut self, input: &KeyboardMouseInput) {
        let finite_or_zero = |v: f64| if v.is_finite() { v } else { 0.0 };
        self.translate = input.translate.map(finite_or_zero);
        self.rotate = input.rotate.map(finite_or_zero);
        self.buttons = input.buttons;
        if input.dragging_with_modifier {
            for (sum, delta) in self.pending_drag_px.iter_mut().zip(input.pointer_delta_px) {
                *sum += finite_or_zero(delta);
            }
        }
    }
}

impl HapticDevice for MouseKeyboard {
    fn name(&self) -> &str {
        "Mouse and keyboard"
    }

    fn poll(&mut self, now_s: f64) -> Result<Option<DeviceSample>, HapticError> {
        let [dx_px, dy_px] = std::mem::take(&mut self.pending_drag_px);
        self.integrator
            .displace(&(Vector3::new(dx_px, -dy_px, 0.0) * self.m_per_px));
        let pose = self.integrator.step(now_s, &self.translate, &self.rotate);
        Ok(Some(DeviceSample {
            device_from_handle: pose,
            buttons: self.buttons,
        }))
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;

    #[test]
    fn keys_integrate_and_drags_displace() {
        let mut dev = MouseKeyboard::new(0.2, 1.0);
        dev.poll(0.0).unwrap();
        dev.feed(&KeyboardMouseInput {
            translate: Vector3::new(0.0, 0.0, 1.0),
            buttons: Buttons {
                pick: true,
                ..Buttons::default()
            },
            ..KeyboardMouseInput::default()
        });
        let s = dev.poll(0.05).unwrap().unwrap();
        assert!((s.device_from_handle.translation.vector.z - 0.01).abs() < 1e-12);
        assert!(s.buttons.pick);

        let drag = KeyboardMouseInput {
            pointer_delta_px: [10.0, 20.0],
            dragging_with_modifier: true,
            ..KeyboardMouseInput::default()
        };
        dev.feed(&drag);
        dev.feed(&drag);
        // A plain drag (camera orbit) does not move the cursor.
        dev.feed(&KeyboardMouseInput {
            pointer_delta_px: [500.0, 500.0],
            ..KeyboardMouseInput::default()
        });
        let p = dev
            .poll(0.05)
            .unwrap()
            .unwrap()
            .device_from_handle
            .translation
            .vector;
        assert!((p - Vector3::new(0.01, -0.02, 0.01)).norm() < 1e-12);
    }

    #[test]
    fn nan_input_is_ignored() {
        let mut dev = MouseKeyboard::new(0.2, 1.0);
        dev.poll(0.0).unwrap();
        dev.feed(&KeyboardMouseInput {
            translate: Vector3::new(f64::NAN, 1.0, 0.0),
            rotate: Vector3::new(0.0, f64::INFINITY, 0.0),
            pointer_delta_px: [f64::NAN, 4.0],
            dragging_with_modifier: true,
            ..KeyboardMouseInput::default()
        });
        let pose = dev.poll(0.1).unwrap().unwrap().device_from_handle;
        assert!(crate::device::isometry_is_finite(&pose));
        let p = pose.translation.vector;
        assert!((p - Vector3::new(0.0, 0.02 - 0.002, 0.0)).norm() < 1e-12);
        assert_eq!(pose.rotation, nalgebra::UnitQuaternion::identity());
    }
}
