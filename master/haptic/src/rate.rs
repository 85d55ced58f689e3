//! Integrates the rates of velocity devices into a pose inside a bounded workspace.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// Turns normalised rates (-1..1 per axis) into a handle pose, so a velocity device
/// (SpaceMouse, gamepad, keys) looks like a position device to
/// [`crate::CursorMapping`].
///
/// Sans-IO: time comes in as `now_s`. The step is capped so a stalled UI frame does not
/// make the cursor jump, and the position is clamped to a box so the pose stays in a
/// workspace like a real arm's.
#[derive(Clone, Debug)]
pub struct RateIntegrator {
    /// Linear speed at full deflection (metres per second).
    pub speed_m_per_s: f64,
    /// Angular speed at full deflection (radians per second).
    pub rate_rad_per_s: f64,
    /// Half the side of the workspace cube centred on the device origin (metres).
    pub workspace_half_m: f64,
    /// Longest step integrated at once (seconds); longer gaps count as this.
    pub max_dt_s: f64,
    device_from_handle: Isometry3<f64>,
    last_now_s: Option<f64>,
}

/// Default linear speed at full deflection: 0.15 m/s crosses a torso in about 3 s.
pub const DEFAULT_SPEED_M_PER_S: f64 = 0.15;
/// Default angular speed at full deflection (rad/s).
pub const DEFAULT_RATE_RAD_PER_S: f64 = 1.0;
/// Default workspace half-size (metres): ±0.3 m, larger than a torso at scale 1.
pub const DEFAULT_WORKSPACE_HALF_M: f64 = 0.3;
/// Default cap on one integration step (seconds).
pub const DEFAULT_MAX_DT_S: f64 = 0.1;

impl RateIntegrator {
    /// An integrator at the device origin with the given full-deflection speeds and the
    /// default workspace and step cap.
    pub fn new(speed_m_per_s: f64, rate_rad_per_s: f64) -> Self {
        Self {
            speed_m_per_s,
            rate_rad_per_s,
            workspace_half_m: DEFAULT_WORKSPACE_HALF_M,
            max_dt_s: DEFAULT_MAX_DT_S,
            device_from_handle: Isometry3::identity(),
            last_now_s: None,
        }
    }

    /// The current pose.
    pub fn pose(&self) -> Isometry3<f64> {
        self.device_from_handle
    }

    /// Moves the pose by `displacement_m` (device frame) at once, e.g. for a mouse drag;
    /// non-finite displacements are ignored; the result is clamped to the workspace.
    pub fn displace(&mut self, displacement_m: &Vector3<f64>) {
        if displacement_m.iter().all(|v| v.is_finite()) {
            let moved = self.device_from_handle.translation.vector + displacement_m;
            self.device_from_handle.translation = Translation3::from(self.clamp(moved));
        }
    }

    /// Advances to `now_s` with `linear` and `angular` (each -1..1 per axis, device frame,
    /// clamped) held since the previous step, and returns the new pose.
    ///
    /// The first call only sets the time base. Non-finite or backwards times and
    /// non-finite rates leave the pose unchanged.
    pub fn step(
        &mut self,
        now_s: f64,
        linear: &Vector3<f64>,
        angular: &Vector3<f64>,
    ) -> Isometry3<f64> {
        if !now_s.is_finite() {
            return self.device_from_handle;
        }
        let dt_s = match self.last_now_s {
            Some(last) if now_s > last => (now_s - last).min(self.max_dt_s),
            Some(last) if now_s < last => {
                // Clock went backwards: re-base without moving.
                self.last_now_s = Some(now_s);
                return self.device_from_handle;
            }
            _ => 0.0,
        };
        self.last_now_s = Some(now_s);
        let finite = linear.iter().chain(angular.iter()).all(|v| v.is_finite());
        if dt_s <= 0.0 || !finite {
            return self.device_from_handle;
        }
        let linear = linear.map(|v| v.clamp(-1.0, 1.0));
        let angular = angular.map(|v| v.clamp(-1.0, 1.0));
        let moved =
            self.device_from_handle.translation.vector + linear * (self.speed_m_per_s * dt_s);
        let turn = UnitQuaternion::from_scaled_axis(angular * (self.rate_rad_per_s * dt_s));
        self.device_from_handle = Isometry3::from_parts(
            Translation3::from(self.clamp(moved)),
            turn * self.device_from_handle.rotation,
        );
        self.device_from_handle
    }

    fn clamp(&self, position_m: Vector3<f64>) -> Vector3<f64> {
        let half = self.workspace_half_m.abs();
        position_m.map(|v| v.clamp(-half, half))
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;

    #[test]
    fn integrates_rate_times_dt_and_caps_dt() {
        let mut rate = RateIntegrator::new(0.1, 1.0);
        let x = Vector3::x();
        rate.step(0.0, &x, &Vector3::zeros());
        let pose = rate.step(0.5, &x, &Vector3::zeros());
        // dt capped at 0.1 s: 0.1 m/s * 0.1 s.
        assert!((pose.translation.vector.x - 0.01).abs() < 1e-12);
        let pose = rate.step(0.55, &x, &Vector3::zeros());
        assert!((pose.translation.vector.x - 0.015).abs() < 1e-12);
    }

    #[test]
    fn clamps_to_workspace_and_rates_to_unit() {
        let mut rate = RateIntegrator::new(10.0, 1.0);
        rate.step(0.0, &Vector3::zeros(), &Vector3::zeros());
        let mut now = 0.0;
        for _ in 0..100 {
            now += 0.1;
            rate.step(now, &Vector3::new(5.0, -5.0, 0.0), &Vector3::zeros());
        }
        let p = rate.pose().translation.vector;
        assert_eq!(p, Vector3::new(0.3, -0.3, 0.0));
    }

    #[test]
    fn rotates_about_device_axes() {
        let mut rate = RateIntegrator::new(0.1, 1.0);
        rate.step(0.0, &Vector3::zeros(), &Vector3::zeros());
        let pose = rate.step(0.1, &Vector3::zeros(), &Vector3::z());
        let yaw = pose.rotation.scaled_axis();
        assert!((yaw - Vector3::new(0.0, 0.0, 0.1)).norm() < 1e-12);
    }

    #[test]
    fn non_finite_inputs_are_ignored() {
        let mut rate = RateIntegrator::new(0.1, 1.0);
        rate.step(0.0, &Vector3::zeros(), &Vector3::zeros());
        rate.step(0.05, &Vector3::new(f64::NAN, 0.0, 0.0), &Vector3::zeros());
        rate.step(f64::NAN, &Vector3::x(), &Vector3::zeros());
        rate.step(0.02, &Vector3::x(), &Vector3::zeros()); // backwards
        rate.displace(&Vector3::new(f64::INFINITY, 0.0, 0.0));
        assert_eq!(rate.pose(), Isometry3::identity());
        let pose = rate.step(0.07, &Vector3::x(), &Vector3::zeros());
        assert!((pose.translation.vector.x - 0.005).abs() < 1e-12);
    }
}
