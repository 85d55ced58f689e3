//! SpaceMouse counts and buttons to a device sample (sans-IO).

use std::collections::BTreeSet;

use nalgebra::Vector3;

use super::spnav::SpnavEvent;
use crate::rate::{DEFAULT_RATE_RAD_PER_S, DEFAULT_SPEED_M_PER_S};
use crate::{Buttons, DeviceSample, RateIntegrator};

/// How raw SpaceMouse counts and button numbers turn into rates and semantic buttons.
#[derive(Clone, Debug, PartialEq)]
pub struct SpaceMouseConfig {
    /// Counts that mean full deflection (larger readings are clamped); spacenavd
    /// reports about ±350 on most models.
    pub full_scale_counts: f64,
    /// Readings at or below this magnitude count as zero, so a resting hand does not drift.
    pub deadband_counts: f64,
    /// Linear speed at full deflection (m/s).
    pub speed_m_per_s: f64,
    /// Angular speed at full deflection (rad/s).
    pub rate_rad_per_s: f64,
    /// Button number meaning pick (0 is the left button).
    pub pick_button: i32,
    /// Button number meaning snap.
    pub snap_button: i32,
    /// Button number held for clutch; two-button models have none to spare.
    pub clutch_button: Option<i32>,
    /// Button number held to approve.
    pub approve_button: Option<i32>,
}

impl Default for SpaceMouseConfig {
    fn default() -> Self {
        Self {
            full_scale_counts: 350.0,
            deadband_counts: 10.0,
            speed_m_per_s: DEFAULT_SPEED_M_PER_S,
            rate_rad_per_s: DEFAULT_RATE_RAD_PER_S,
            pick_button: 0,
            snap_button: 1,
            clutch_button: None,
            approve_button: None,
        }
    }
}

/// The SpaceMouse's state between polls: the latest deflection, the buttons held and
/// the integrated pose. Fed [`SpnavEvent`]s, sampled at the caller's time.
#[derive(Clone, Debug)]
pub struct SpaceMouseState {
    config: SpaceMouseConfig,
    linear: Vector3<f64>,
    angular: Vector3<f64>,
    held: BTreeSet<i32>,
    pressed_since_sample: BTreeSet<i32>,
    integrator: RateIntegrator,
}

impl SpaceMouseState {
    /// A state at rest with the given configuration.
    pub fn new(config: SpaceMouseConfig) -> Self {
        let integrator = RateIntegrator::new(config.speed_m_per_s, config.rate_rad_per_s);
        Self {
            config,
            linear: Vector3::zeros(),
            angular: Vector3::zeros(),
            held: BTreeSet::new(),
            pressed_since_sample: BTreeSet::new(),
            integrator,
        }
    }

    /// Applies one event: motion replaces the deflection (spacenavd reports the absolute
    /// deflection, all zero when released), buttons update the held set.
    pub fn apply(&mut self, event: &SpnavEvent) {
        match *event {
            SpnavEvent::Motion {
                translation,
                rotation,
                ..
            } => {
                self.linear = Vector3::from(translation.map(|c| self.normalise(c)));
                self.angular = Vector3::from(rotation.map(|c| self.normalise(c)));
            }
            SpnavEvent::ButtonPress(button) => {
                self.held.insert(button);
                self.pressed_since_sample.insert(button);
            }
            SpnavEvent::ButtonRelease(button) => {
                self.held.remove(&button);
            }
        }
    }

    /// Integrates the current deflection up to `now_s` and returns the sample. A button
    /// pressed and released between two samples still reads as pressed once, so a quick
    /// click is not lost between frames.
    pub fn sample(&mut self, now_s: f64) -> DeviceSample {
        let pose = self.integrator.step(now_s, &self.linear, &self.angular);
        let down = |b: i32| self.held.contains(&b) || self.pressed_since_sample.contains(&b);
        let buttons = Buttons {
            pick: down(self.config.pick_button),
            snap: down(self.config.snap_button),
            clutch: self.config.clutch_button.is_some_and(down),
            approve_hold: self
                .config
                .approve_button
                .is_some_and(|b| self.held.contains(&b)),
        };
        self.pressed_since_sample.clear();
        DeviceSample {
            device_from_handle: pose,
            buttons,
        }
    }

    fn normalise(&self, counts: i32) -> f64 {
        let full = self.config.full_scale_counts.abs();
        let dead = self.config.deadband_counts.abs();
        let magnitude = f64::from(counts).abs();
        if full.is_nan() || dead.is_nan() || full <= dead || magnitude <= dead {
            return 0.0;
        }
        f64::from(counts).signum() * (magnitude.min(full) - dead) / (full - dead)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;

    fn motion(t: [i32; 3], r: [i32; 3]) -> SpnavEvent {
        SpnavEvent::Motion {
            translation: t,
            rotation: r,
            period_ms: 16,
        }
    }

    #[test]
    fn deadband_clamp_and_zero_motion() {
        let mut s = SpaceMouseState::new(SpaceMouseConfig::default());
        s.sample(0.0);
        // Within the deadband on x, beyond full scale on y.
        s.apply(&motion([5, 1000, -180], [0, 0, 0]));
        let p = s.sample(0.1).device_from_handle.translation.vector;
        assert_eq!(p.x, 0.0);
        assert!((p.y - 0.015).abs() < 1e-12);
        assert!((p.z + 0.015 * 170.0 / 340.0).abs() < 1e-12);
        // All-zero motion: the cap was released; the pose stays.
        s.apply(&motion([0; 3], [0; 3]));
        let q = s.sample(0.2).device_from_handle.translation.vector;
        assert_eq!(p, q);
    }

    #[test]
    fn buttons_map_and_a_quick_click_is_latched_once() {
        let mut s = SpaceMouseState::new(SpaceMouseConfig {
            clutch_button: Some(2),
            ..SpaceMouseConfig::default()
        });
        s.apply(&SpnavEvent::ButtonPress(0));
        s.apply(&SpnavEvent::ButtonRelease(0));
        s.apply(&SpnavEvent::ButtonPress(2));
        let b = s.sample(0.0).buttons;
        assert!(b.pick && b.clutch && !b.snap);
        let b = s.sample(0.01).buttons;
        assert!(!b.pick && b.clutch);
    }
}
