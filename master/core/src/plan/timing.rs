//! Time parameterisation: a trapezoidal velocity profile (accelerate, cruise, decelerate,
//! starting and ending at rest) over a path parameter, and the limits that set it from
//! the Cartesian speed and acceleration, the probe's angular speed and acceleration, and
//! the arc's curvature (the centripetal acceleration `v² / R` stays within the budget).

/// A rest-to-rest trapezoidal profile over a distance `distance` (in the parameter's own
/// units), with rate and acceleration limits. Becomes a triangle when the distance is too
/// short to reach the top rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trapezoid {
    distance: f64,
    accel: f64,
    peak_rate: f64,
    accel_s: f64,
    cruise_s: f64,
}

impl Trapezoid {
    /// The fastest profile covering `distance >= 0` with `|rate| <= max_rate` and
    /// `|accel| <= max_accel` (both positive). `None` for a negative, non-finite distance
    /// or a limit that is not positive and finite.
    pub fn new(distance: f64, max_rate: f64, max_accel: f64) -> Option<Trapezoid> {
        let ok = |v: f64| v.is_finite() && v > 0.0;
        if !(distance.is_finite() && distance >= 0.0 && ok(max_rate) && ok(max_accel)) {
            return None;
        }
        // Distance needed to reach max_rate and stop again.
        let ramps = max_rate * max_rate / max_accel;
        let (peak_rate, cruise_s) = if distance >= ramps {
            (max_rate, (distance - ramps) / max_rate)
        } else {
            ((distance * max_accel).sqrt(), 0.0)
        };
        Some(Trapezoid {
            distance,
            accel: max_accel,
            peak_rate,
            accel_s: peak_rate / max_accel,
            cruise_s,
        })
    }

    /// Total time, seconds.
    pub fn duration_s(&self) -> f64 {
        2.0 * self.accel_s + self.cruise_s
    }

    /// The highest rate reached.
    pub fn peak_rate(&self) -> f64 {
        self.peak_rate
    }

    /// Distance covered at `t_s` (clamped to `[0, duration]`).
    pub fn position_at(&self, t_s: f64) -> f64 {
        let t = t_s.clamp(0.0, self.duration_s());
        let ramp = 0.5 * self.accel * self.accel_s * self.accel_s;
        let position = if t <= self.accel_s {
            0.5 * self.accel * t * t
        } else if t <= self.accel_s + self.cruise_s {
            ramp + self.peak_rate * (t - self.accel_s)
        } else {
            let left = self.duration_s() - t;
            self.distance - 0.5 * self.accel * left * left
        };
        position.clamp(0.0, self.distance)
    }
}

/// Limits for timing one motion segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionLimits {
    /// Cartesian probe-tip speed, m/s.
    pub speed_m_per_s: f64,
    /// Cartesian probe-tip acceleration (tangential and centripetal together), m/s².
    pub accel_m_per_s2: f64,
    /// Angular speed of the probe, rad/s.
    pub angular_speed_rad_per_s: f64,
    /// Angular acceleration of the probe, rad/s².
    pub angular_accel_rad_per_s2: f64,
}

/// The profile over a unit parameter `σ ∈ [0, 1]` for a segment of `length_m` along a
/// path of curvature radius `radius_m` (infinite for straight), turning by `angle_rad`
/// in proportion to `σ`, within `limits`. `None` when the limits are not positive and
/// finite or the inputs are not finite.
pub fn unit_profile(
    length_m: f64,
    radius_m: f64,
    angle_rad: f64,
    limits: &MotionLimits,
) -> Option<Trapezoid> {
    if !(length_m.is_finite() && length_m >= 0.0 && angle_rad.is_finite() && angle_rad >= 0.0) {
        return None;
    }
    // Half the acceleration budget goes to the centripetal part at top speed, the rest
    // (sqrt(1 - 0.5²)) to speeding up and slowing down: their sum stays within the limit.
    let mut speed = limits.speed_m_per_s;
    if radius_m.is_finite() && radius_m > 0.0 {
        speed = speed.min((0.5 * limits.accel_m_per_s2 * radius_m).sqrt());
    }
    let tangential = limits.accel_m_per_s2 * 0.75f64.sqrt();
    let mut rate = f64::INFINITY;
    let mut accel = f64::INFINITY;
    if length_m > 0.0 {
        rate = rate.min(speed / length_m);
        accel = accel.min(tangential / length_m);
    }
    if angle_rad > 0.0 {
        rate = rate.min(limits.angular_speed_rad_per_s / angle_rad);
        accel = accel.min(limits.angular_accel_rad_per_s2 / angle_rad);
    }
    if !rate.is_finite() {
        // Nothing moves: a zero-length profile.
        return Trapezoid::new(0.0, 1.0, 1.0);
    }
    Trapezoid::new(1.0, rate, accel)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trapezoid_respects_its_limits_and_covers_the_distance() {
        for (d, v, a) in [
            (0.8, 0.1, 0.4),
            (0.01, 0.1, 0.4),
            (1.0, 1.0, 1.0),
            (0.0, 0.1, 0.4),
        ] {
            let p = Trapezoid::new(d, v, a).expect("valid");
            if d == 0.0 {
                assert_eq!(p.duration_s(), 0.0);
                assert_eq!(p.position_at(1.0), 0.0);
                continue;
            }
            let n = 4000;
            let dt = p.duration_s() / n as f64;
            let mut last_rate = 0.0;
            for i in 1..=n {
                let (t0, t1) = ((i - 1) as f64 * dt, i as f64 * dt);
                let rate = (p.position_at(t1) - p.position_at(t0)) / dt;
                assert!(rate <= v * (1.0 + 1e-9), "rate {rate} above {v}");
                if i > 1 {
                    let accel = (rate - last_rate) / dt;
                    assert!(
                        accel.abs() <= a * 1.001 + 1e-9,
                        "{d} {v} {a}: accel {accel}"
                    );
                }
                last_rate = rate;
            }
            assert!((p.position_at(p.duration_s()) - d).abs() < 1e-12);
            assert_eq!(p.position_at(0.0), 0.0);
        }
        assert!(Trapezoid::new(-1.0, 1.0, 1.0).is_none());
        assert!(Trapezoid::new(1.0, 0.0, 1.0).is_none());
        assert!(Trapezoid::new(f64::NAN, 1.0, 1.0).is_none());
    }
}
