//! Gamepads through gilrs: the thin shell around [`super::gamepad_map`].

use gilrs::{Axis, Button, Gilrs};

use super::gamepad_map::{DEFAULT_DEADZONE, GamepadAxes, gamepad_rates};
use crate::rate::{DEFAULT_RATE_RAD_PER_S, DEFAULT_SPEED_M_PER_S};
use crate::{Buttons, DeviceSample, HapticDevice, HapticError, RateIntegrator};

/// Gamepads through gilrs: left stick x/y → translation x/y, right stick y and the
/// triggers → z, right stick x → yaw; South = pick, East = snap, left shoulder (gilrs
/// `LeftTrigger`) = clutch, North held = approve_hold.
///
/// Uses the first connected pad. With no pad connected `poll` returns `Ok(None)` and the
/// pose holds, so plugging one in later just works.
pub struct Gamepad {
    gilrs: Gilrs,
    integrator: RateIntegrator,
    /// Stick deadzone (fraction of full deflection).
    pub deadzone: f64,
}

impl Gamepad {
    /// Opens gilrs. No udev or an unsupported platform is
    /// [`HapticError::Unavailable`]; zero pads is fine.
    pub fn open() -> Result<Gamepad, HapticError> {
        let gilrs = Gilrs::new().map_err(|e| HapticError::Unavailable(format!("gilrs: {e}")))?;
        Ok(Gamepad {
            gilrs,
            integrator: RateIntegrator::new(DEFAULT_SPEED_M_PER_S, DEFAULT_RATE_RAD_PER_S),
            deadzone: DEFAULT_DEADZONE,
        })
    }

    /// The rate integrator, to tune speeds and the workspace.
    pub fn integrator_mut(&mut self) -> &mut RateIntegrator {
        &mut self.integrator
    }
}

impl HapticDevice for Gamepad {
    fn name(&self) -> &str {
        "Gamepad"
    }

    fn poll(&mut self, now_s: f64) -> Result<Option<DeviceSample>, HapticError> {
        // Drain events so gilrs updates its cached state.
        while self.gilrs.next_event().is_some() {}
        let Some((_, pad)) = self.gilrs.gamepads().next() else {
            // Keep the time base current so reconnecting does not integrate a stale gap.
            self.integrator.step(
                now_s,
                &nalgebra::Vector3::zeros(),
                &nalgebra::Vector3::zeros(),
            );
            return Ok(None);
        };
        let trigger = |b: Button| pad.button_data(b).map_or(0.0, |d| f64::from(d.value()));
        let axes = GamepadAxes {
            left_x: f64::from(pad.value(Axis::LeftStickX)),
            left_y: f64::from(pad.value(Axis::LeftStickY)),
            right_x: f64::from(pad.value(Axis::RightStickX)),
            right_y: f64::from(pad.value(Axis::RightStickY)),
            left_trigger: trigger(Button::LeftTrigger2),
            right_trigger: trigger(Button::RightTrigger2),
        };
        let buttons = Buttons {
            pick: pad.is_pressed(Button::South),
            snap: pad.is_pressed(Button::East),
            clutch: pad.is_pressed(Button::LeftTrigger),
            approve_hold: pad.is_pressed(Button::North),
        };
        let rates = gamepad_rates(&axes, self.deadzone);
        let pose = self.integrator.step(now_s, &rates.linear, &rates.angular);
        Ok(Some(DeviceSample {
            device_from_handle: pose,
            buttons,
        }))
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;

    #[test]
    fn open_does_not_panic_without_hardware() {
        match Gamepad::open() {
            Ok(mut pad) => {
                // CI has no pads: no sample, no error.
                let polled = pad.poll(0.0);
                assert!(polled.is_ok());
                assert_eq!(pad.name(), "Gamepad");
            }
            Err(e) => assert!(matches!(e, HapticError::Unavailable(_)), "{e:?}"),
        }
    }
}
