//! A scripted device for tests and demos.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::device::isometry_is_finite;
use crate::{DeviceSample, HapticDevice, HapticError};

/// A scripted device for tests and demos: plays back `(time_s, DeviceSample)` keyframes,
/// interpolating position linearly and rotation by slerp between them, buttons from the
/// latest keyframe at or before the time; records the forces it is given so a test can
/// assert the virtual wall pushed.
///
/// Before the first keyframe it holds the first, after the last it holds the last.
/// Keyframes with non-finite times or poses are dropped; the rest are sorted by time.
#[derive(Clone, Debug)]
pub struct ScriptedDevice {
    keyframes: Vec<(f64, DeviceSample)>,
    forces: Vec<Vector3<f64>>,
}

impl ScriptedDevice {
    /// A device playing `keyframes` (any order).
    pub fn new(keyframes: Vec<(f64, DeviceSample)>) -> Self {
        let mut keyframes: Vec<_> = keyframes
            .into_iter()
            .filter(|(t, s)| t.is_finite() && s.is_finite())
            .collect();
        keyframes.sort_by(|a, b| a.0.total_cmp(&b.0));
        Self {
            keyframes,
            forces: Vec::new(),
        }
    }

    /// Every force passed to `set_force`, in order (device frame, newtons).
    pub fn forces(&self) -> &[Vector3<f64>] {
        &self.forces
    }

    fn sample_at(&self, now_s: f64) -> Option<DeviceSample> {
        let after = self.keyframes.partition_point(|(t, _)| *t <= now_s);
        let Some(before) = after.checked_sub(1) else {
            return self.keyframes.first().map(|(_, s)| *s); // Before the first keyframe.
        };
        let (t0, s0) = *self.keyframes.get(before)?;
        let Some(&(t1, s1)) = self.keyframes.get(after) else {
            return Some(s0); // After the last.
        };
        let f = if t1 > t0 {
            (now_s - t0) / (t1 - t0)
        } else {
            0.0
        };
        let (a, b) = (s0.device_from_handle, s1.device_from_handle);
        let position = a.translation.vector.lerp(&b.translation.vector, f);
        let rotation = slerp(&a.rotation, &b.rotation, f);
        Some(DeviceSample {
            device_from_handle: Isometry3::from_parts(Translation3::from(position), rotation),
            buttons: s0.buttons,
        })
    }
}

/// Slerp that never panics: nearly equal rotations fall back to the nearer end.
fn slerp(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>, f: f64) -> UnitQuaternion<f64> {
    a.try_slerp(b, f, 1e-12)
        .unwrap_or(if f < 0.5 { *a } else { *b })
}

impl HapticDevice for ScriptedDevice {
    fn name(&self) -> &str {
        "Scripted"
    }

    /// The interpolated sample at `now_s`; `None` with no keyframes or a non-finite time.
    fn poll(&mut self, now_s: f64) -> Result<Option<DeviceSample>, HapticError> {
        if !now_s.is_finite() {
            return Ok(None);
        }
        Ok(self
            .sample_at(now_s)
            .filter(|s| isometry_is_finite(&s.device_from_handle)))
    }

    fn has_force_output(&self) -> bool {
        true
    }

    fn set_force(&mut self, force_n: Vector3<f64>) -> Result<(), HapticError> {
        self.forces.push(force_n);
        Ok(())
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;
    use crate::Buttons;

    fn key(t: f64, x: f64, yaw: f64, pick: bool) -> (f64, DeviceSample) {
        (
            t,
            DeviceSample {
                device_from_handle: Isometry3::new(Vector3::new(x, 0.0, 0.0), Vector3::z() * yaw),
                buttons: Buttons {
                    pick,
                    ..Buttons::default()
                },
            },
        )
    }

    #[test]
    fn interpolates_and_holds_the_ends() {
        let mut dev = ScriptedDevice::new(vec![
            key(2.0, 0.3, 1.0, true),
            key(1.0, 0.1, 0.0, false),
            key(f64::NAN, 9.0, 0.0, false),
        ]);
        let before = dev.poll(0.0).unwrap().unwrap();
        assert_eq!(before.device_from_handle.translation.vector.x, 0.1);
        let mid = dev.poll(1.25).unwrap().unwrap();
        assert!((mid.device_from_handle.translation.vector.x - 0.15).abs() < 1e-12);
        assert!((mid.device_from_handle.rotation.angle() - 0.25).abs() < 1e-12);
        assert!(!mid.buttons.pick, "buttons come from the latest keyframe");
        let end = dev.poll(2.0).unwrap().unwrap();
        assert!(end.buttons.pick);
        let after = dev.poll(5.0).unwrap().unwrap();
        assert!((after.device_from_handle.translation.vector.x - 0.3).abs() < 1e-12);
        assert!(dev.poll(f64::NAN).unwrap().is_none());
        assert!(ScriptedDevice::new(vec![]).poll(0.0).unwrap().is_none());
    }

    #[test]
    fn records_forces() {
        let mut dev = ScriptedDevice::new(vec![key(0.0, 0.0, 0.0, false)]);
        assert!(dev.has_force_output());
        dev.set_force(Vector3::new(0.0, 0.0, 1.5)).unwrap();
        dev.set_force(Vector3::zeros()).unwrap();
        assert_eq!(
            dev.forces(),
            &[Vector3::new(0.0, 0.0, 1.5), Vector3::zeros()]
        );
    }
}
