//! Device motion to scene motion: scale, axis alignment and the clutch.

use nalgebra::{Isometry3, Translation3};

use crate::DeviceSample;

/// Maps device motion to the scene with a scale and a clutch.
///
/// While `clutch` is held the cursor stays put and the device can be re-centred
/// (standard haptic indexing). The mapping is incremental: each sample moves the cursor
/// by the device's motion since the previous sample, so changing `scale` or calling
/// [`CursorMapping::set_cursor`] never makes the cursor jump. Rotation maps 1:1 (or
/// scaled by `rotation_scale`), translation is scaled by `scale` (scene metres per device
/// metre).
#[derive(Clone, Debug)]
pub struct CursorMapping {
    /// Scene metres per device metre (e.g. 2.0 to cover a torso with a small stylus).
    pub scale: f64,
    /// Aligns device axes with the scene or view; only its rotation part is used
    /// because the mapping is relative.
    pub scene_from_device: Isometry3<f64>,
    /// Fraction of the device's rotation applied to the cursor (1.0 = 1:1).
    pub rotation_scale: f64,
    scene_from_cursor: Isometry3<f64>,
    last_device_from_handle: Option<Isometry3<f64>>,
    clutched: bool,
}

impl CursorMapping {
    /// A mapping with the cursor starting at `start_scene_from_cursor`; the first sample
    /// fed only anchors the device (the cursor does not jump to the device's pose).
    pub fn new(
        scale: f64,
        scene_from_device: Isometry3<f64>,
        start_scene_from_cursor: Isometry3<f64>,
    ) -> CursorMapping {
        CursorMapping {
            scale,
            scene_from_device,
            rotation_scale: 1.0,
            scene_from_cursor: start_scene_from_cursor,
            last_device_from_handle: None,
            clutched: false,
        }
    }

    /// Feeds one sample; returns the cursor pose in the scene.
    ///
    /// Samples with non-finite numbers are ignored (the cursor stays where it was).
    pub fn update(&mut self, sample: &DeviceSample) -> Isometry3<f64> {
        if !sample.is_finite() {
            return self.scene_from_cursor;
        }
        let now = sample.device_from_handle;
        self.clutched = sample.buttons.clutch;
        if let Some(last) = self.last_device_from_handle
            && !self.clutched
        {
            self.apply_motion(&last, &now);
        }
        self.last_device_from_handle = Some(now);
        self.scene_from_cursor
    }

    fn apply_motion(&mut self, last: &Isometry3<f64>, now: &Isometry3<f64>) {
        let align = self.scene_from_device.rotation;
        let scale = if self.scale.is_finite() {
            self.scale
        } else {
            0.0
        };
        let delta_device_m = now.translation.vector - last.translation.vector;
        let delta_scene_m = align * delta_device_m * scale;
        // The handle's rotation since the last sample, expressed about device axes, then
        // about scene axes.
        let turn_device = now.rotation * last.rotation.inverse();
        let turn_scene = align * turn_device * align.inverse();
        let rotation_scale = if self.rotation_scale.is_finite() {
            self.rotation_scale
        } else {
            0.0
        };
        let turn_scene = turn_scene.powf(rotation_scale);
        let moved = Isometry3::from_parts(
            Translation3::from(self.scene_from_cursor.translation.vector + delta_scene_m),
            turn_scene * self.scene_from_cursor.rotation,
        );
        if crate::device::isometry_is_finite(&moved) {
            self.scene_from_cursor = moved;
        }
    }

    /// The cursor pose in the scene.
    pub fn cursor(&self) -> Isometry3<f64> {
        self.scene_from_cursor
    }

    /// Moves the cursor (e.g. after a snap or a click-pick in the viewport); later device
    /// motion continues from here. Non-finite poses are ignored.
    pub fn set_cursor(&mut self, scene_from_cursor: Isometry3<f64>) {
        if crate::device::isometry_is_finite(&scene_from_cursor) {
            self.scene_from_cursor = scene_from_cursor;
        }
    }

    /// Whether the last sample had the clutch held, for the UI to show the cursor as
    /// decoupled.
    pub fn is_clutched(&self) -> bool {
        self.clutched
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;
    use crate::Buttons;
    use nalgebra::{UnitQuaternion, Vector3};

    fn at(x: f64, y: f64, z: f64, clutch: bool) -> DeviceSample {
        DeviceSample {
            device_from_handle: Isometry3::translation(x, y, z),
            buttons: Buttons {
                clutch,
                ..Buttons::default()
            },
        }
    }

    fn pos(pose: &Isometry3<f64>) -> Vector3<f64> {
        pose.translation.vector
    }

    #[test]
    fn first_sample_anchors_then_motion_is_scaled() {
        let start = Isometry3::translation(1.0, 0.0, 0.0);
        let mut map = CursorMapping::new(2.0, Isometry3::identity(), start);
        assert_eq!(pos(&map.update(&at(0.1, 0.1, 0.1, false))), pos(&start));
        let cursor = map.update(&at(0.2, 0.1, 0.05, false));
        assert!((pos(&cursor) - Vector3::new(1.2, 0.0, -0.1)).norm() < 1e-12);
    }

    #[test]
    fn scene_from_device_rotates_motion() {
        // Device x maps to scene y.
        let align = Isometry3::rotation(Vector3::z() * std::f64::consts::FRAC_PI_2);
        let mut map = CursorMapping::new(1.0, align, Isometry3::identity());
        map.update(&at(0.0, 0.0, 0.0, false));
        let cursor = map.update(&at(0.1, 0.0, 0.0, false));
        assert!((pos(&cursor) - Vector3::new(0.0, 0.1, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn clutch_holds_cursor_and_motion_resumes_from_it() {
        let mut map = CursorMapping::new(1.0, Isometry3::identity(), Isometry3::identity());
        map.update(&at(0.0, 0.0, 0.0, false));
        map.update(&at(0.1, 0.0, 0.0, false));
        // Clutched: the device goes back to the centre, the cursor stays at 0.1.
        map.update(&at(0.05, 0.0, 0.0, true));
        let held = map.update(&at(0.0, 0.0, 0.0, true));
        assert!(map.is_clutched());
        assert!((pos(&held) - Vector3::new(0.1, 0.0, 0.0)).norm() < 1e-12);
        // Released: motion adds on from 0.1, not from the device's absolute pose.
        map.update(&at(0.0, 0.0, 0.0, false));
        let cursor = map.update(&at(0.03, 0.0, 0.0, false));
        assert!((pos(&cursor) - Vector3::new(0.13, 0.0, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn rotation_maps_one_to_one_and_scales() {
        let mut map = CursorMapping::new(1.0, Isometry3::identity(), Isometry3::identity());
        map.rotation_scale = 0.5;
        map.update(&at(0.0, 0.0, 0.0, false));
        let turned = DeviceSample {
            device_from_handle: Isometry3::rotation(Vector3::x() * 0.4),
            buttons: Buttons::default(),
        };
        let cursor = map.update(&turned);
        let expected = UnitQuaternion::from_scaled_axis(Vector3::x() * 0.2);
        assert!(cursor.rotation.angle_to(&expected) < 1e-12);
    }

    #[test]
    fn set_cursor_and_nan_samples() {
        let mut map = CursorMapping::new(1.0, Isometry3::identity(), Isometry3::identity());
        map.update(&at(0.0, 0.0, 0.0, false));
        map.set_cursor(Isometry3::translation(0.0, 0.0, 1.0));
        let after_nan = map.update(&at(f64::NAN, 0.0, 0.0, false));
        assert_eq!(pos(&after_nan), Vector3::new(0.0, 0.0, 1.0));
        map.set_cursor(Isometry3::translation(f64::NAN, 0.0, 0.0));
        let cursor = map.update(&at(0.0, 0.02, 0.0, false));
        assert!((pos(&cursor) - Vector3::new(0.0, 0.02, 1.0)).norm() < 1e-12);
    }
}
