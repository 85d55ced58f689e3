//! Gamepad sticks and triggers to rates (sans-IO, unit-testable without a pad).

use nalgebra::Vector3;

/// Default stick deadzone: worn sticks rest up to about 0.1 off centre.
pub const DEFAULT_DEADZONE: f64 = 0.12;

/// One reading of a gamepad's analog controls, each in -1..1 (triggers 0..1); stick y
/// is positive up, as gilrs reports it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GamepadAxes {
    /// Left stick, right positive.
    pub left_x: f64,
    /// Left stick, up positive.
    pub left_y: f64,
    /// Right stick, right positive.
    pub right_x: f64,
    /// Right stick, up positive.
    pub right_y: f64,
    /// Left analog trigger, 0 released to 1 fully pulled.
    pub left_trigger: f64,
    /// Right analog trigger, 0 released to 1 fully pulled.
    pub right_trigger: f64,
}

/// Normalised rates from a gamepad reading, ready for [`crate::RateIntegrator::step`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GamepadRates {
    /// Translation rates, -1..1 per device axis.
    pub linear: Vector3<f64>,
    /// Rotation rates, -1..1 per device axis.
    pub angular: Vector3<f64>,
}

/// Maps a reading to rates: left stick x/y to translation x/y, right stick y plus
/// (right trigger − left trigger) to z, right stick x to yaw (pushing right turns
/// clockwise seen from +z). Each control goes through [`apply_deadzone`]; non-finite
/// readings count as centred.
pub fn gamepad_rates(axes: &GamepadAxes, deadzone: f64) -> GamepadRates {
    let dz = |v: f64| apply_deadzone(v, deadzone);
    let z = dz(axes.right_y) + dz(axes.right_trigger) - dz(axes.left_trigger);
    GamepadRates {
        linear: Vector3::new(dz(axes.left_x), dz(axes.left_y), z.clamp(-1.0, 1.0)),
        angular: Vector3::new(0.0, 0.0, -dz(axes.right_x)),
    }
}

/// Zero within `deadzone` of centre, then rescaled so the output still spans 0..1
/// (no step at the deadzone edge); clamped to -1..1; non-finite input gives 0.
pub fn apply_deadzone(value: f64, deadzone: f64) -> f64 {
    let dead = if deadzone.is_finite() {
        deadzone.clamp(0.0, 0.99)
    } else {
        0.0
    };
    if !value.is_finite() || value.abs() <= dead {
        return 0.0;
    }
    value.signum() * ((value.abs().min(1.0) - dead) / (1.0 - dead))
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;

    #[test]
    fn deadzone_zeroes_rest_and_rescales() {
        assert_eq!(apply_deadzone(0.1, 0.2), 0.0);
        assert_eq!(apply_deadzone(-0.2, 0.2), 0.0);
        assert!((apply_deadzone(0.6, 0.2) - 0.5).abs() < 1e-12);
        assert_eq!(apply_deadzone(-1.5, 0.2), -1.0);
        assert_eq!(apply_deadzone(f64::NAN, 0.2), 0.0);
    }

    #[test]
    fn axes_to_rates() {
        let axes = GamepadAxes {
            left_x: 1.0,
            left_y: -0.6,
            right_x: 0.6,
            right_y: 0.05,
            left_trigger: 0.0,
            right_trigger: 0.6,
        };
        let r = gamepad_rates(&axes, 0.2);
        assert!((r.linear - Vector3::new(1.0, -0.5, 0.5)).norm() < 1e-12);
        assert!((r.angular - Vector3::new(0.0, 0.0, -0.5)).norm() < 1e-12);
        let rest = gamepad_rates(&GamepadAxes::default(), 0.2);
        assert_eq!(rest, GamepadRates::default());
        let both = GamepadAxes {
            right_y: 1.0,
            right_trigger: 1.0,
            ..GamepadAxes::default()
        };
        assert_eq!(gamepad_rates(&both, 0.2).linear.z, 1.0);
    }
}
