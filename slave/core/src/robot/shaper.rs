//! The setpoint shaper: moves the commanded pose towards a desired pose no faster and with
//! no harder acceleration than the mode's limits allow. Every commanded pose the loop sends
//! passes through it, so speed and acceleration limits hold whatever a plan asks.

use nalgebra::{Isometry3, Vector3};

/// How fast the commanded pose closes a remaining offset, 1/s (a 33 ms time constant):
/// slow against the 1 kHz tick, fast against every motion the plans ask for.
const CORRECTION_GAIN_PER_S: f64 = 30.0;

fn cap_norm(v: Vector3<f64>, max: f64) -> Vector3<f64> {
    let norm = v.norm();
    if norm > max && norm > 0.0 {
        v * (max / norm)
    } else {
        v
    }
}

/// Speed and acceleration bounds for one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionBounds {
    /// Largest linear speed, m/s.
    pub speed_m_per_s: f64,
    /// Largest linear acceleration, m/s^2.
    pub accel_m_per_s2: f64,
    /// Largest angular speed, rad/s.
    pub angular_speed_rad_per_s: f64,
}

/// The commanded pose and its velocity, advanced one tick at a time.
#[derive(Debug, Clone, PartialEq)]
pub struct Shaper {
    pose: Isometry3<f64>,
    velocity_m_per_s: Vector3<f64>,
}

impl Shaper {
    /// A shaper at rest at `pose`.
    pub fn at(pose: Isometry3<f64>) -> Shaper {
        Shaper {
            pose,
            velocity_m_per_s: Vector3::zeros(),
        }
    }

    /// The current commanded pose.
    pub fn pose(&self) -> &Isometry3<f64> {
        &self.pose
    }

    /// The current commanded linear velocity, m/s.
    pub fn velocity_m_per_s(&self) -> Vector3<f64> {
        self.velocity_m_per_s
    }

    /// Jumps to `pose` at rest. Used only for safety reactions that must act within one
    /// tick (backing off a force breach); the arm's own impedance smooths the step.
    pub fn jump_to(&mut self, pose: Isometry3<f64>) {
        self.pose = pose;
        self.velocity_m_per_s = Vector3::zeros();
    }

    /// Advances by `dt_s` towards `desired`, which itself moves at `desired_velocity_m_per_s`
    /// (zero for a fixed target). The commanded velocity is that feed-forward plus a
    /// correction proportional to the remaining offset, capped so it can always brake in
    /// time (`sqrt(2 a d)`); the sum is capped at the speed bound and changes by at most
    /// the acceleration bound per tick. Rotation follows a rate-limited slerp.
    pub fn step(
        &mut self,
        desired: &Isometry3<f64>,
        desired_velocity_m_per_s: &Vector3<f64>,
        bounds: MotionBounds,
        dt_s: f64,
    ) {
        if dt_s.is_nan() || dt_s <= 0.0 {
            return;
        }
        let offset_m = desired.translation.vector - self.pose.translation.vector;
        let distance_m = offset_m.norm();
        let correction_speed = (CORRECTION_GAIN_PER_S * distance_m)
            .min((2.0 * bounds.accel_m_per_s2 * distance_m).sqrt());
        let correction = match offset_m.try_normalize(1e-15) {
            Some(direction) => direction * correction_speed,
            None => Vector3::zeros(),
        };
        let target_velocity = cap_norm(desired_velocity_m_per_s + correction, bounds.speed_m_per_s);
        let change = cap_norm(
            target_velocity - self.velocity_m_per_s,
            bounds.accel_m_per_s2 * dt_s,
        );
        self.velocity_m_per_s += change;
        self.pose.translation.vector += self.velocity_m_per_s * dt_s;
        let angle_rad = self.pose.rotation.angle_to(&desired.rotation);
        let max_angle_rad = bounds.angular_speed_rad_per_s * dt_s;
        if angle_rad <= max_angle_rad {
            self.pose.rotation = desired.rotation;
        } else if let Some(rotation) =
            self.pose
                .rotation
                .try_slerp(&desired.rotation, max_angle_rad / angle_rad, 1e-9)
        {
            self.pose.rotation = rotation;
        } else {
            // Exactly opposite orientations have no unique slerp: turn about the probe's x.
            let turn = nalgebra::UnitQuaternion::from_axis_angle(&Vector3::x_axis(), max_angle_rad);
            self.pose.rotation *= turn;
        }
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::Translation3;

    use super::*;

    const BOUNDS: MotionBounds = MotionBounds {
        speed_m_per_s: 0.1,
        accel_m_per_s2: 0.5,
        angular_speed_rad_per_s: 0.5,
    };

    #[test]
    fn reaches_the_target_without_exceeding_speed_or_acceleration() {
        let mut shaper = Shaper::at(Isometry3::identity());
        let target = Isometry3::from_parts(
            Translation3::new(0.2, 0.0, 0.0),
            nalgebra::UnitQuaternion::identity(),
        );
        let mut previous = Vector3::zeros();
        let mut max_overshoot = 0.0_f64;
        for _ in 0..5000 {
            shaper.step(&target, &Vector3::zeros(), BOUNDS, 0.001);
            let v = shaper.velocity_m_per_s();
            assert!(v.norm() <= BOUNDS.speed_m_per_s + 1e-9);
            assert!((v - previous).norm() <= BOUNDS.accel_m_per_s2 * 0.001 + 1e-9);
            previous = v;
            max_overshoot = max_overshoot.max(shaper.pose().translation.x - 0.2);
        }
        assert!((shaper.pose().translation.x - 0.2).abs() < 1e-6);
        assert!(max_overshoot < 1e-4, "overshoot {max_overshoot}");
    }

    #[test]
    fn rotation_is_rate_limited() {
        let mut shaper = Shaper::at(Isometry3::identity());
        let target = Isometry3::rotation(Vector3::new(0.0, 0.0, 1.0));
        shaper.step(&target, &Vector3::zeros(), BOUNDS, 0.01);
        let turned = shaper.pose().rotation.angle();
        assert!((turned - 0.005).abs() < 1e-9);
    }
}
