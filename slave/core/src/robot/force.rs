//! Force control along the probe axis in contact: a PI law on the filtered force with a
//! damping term on its rate, acting on the commanded depth (an admittance). Ma et al. set
//! the depth proportionally (eq. 4), which leaves a steady-state error (about 30 % in their
//! experiments) and overshoots by 1 N; integral action removes the error, the damping term
//! and a ramped setpoint keep the overshoot small.
//!
//! The loop's output is a depth rate, and the depth it integrates is only what the arm is
//! commanded if the setpoint shaper passes that rate on unchanged. The shaper holds every
//! command to the contact speed and acceleration limits (30 mm/s, 0.5 m/s²); when a
//! disturbance asks for more, the depth the loop integrated ran up to 2 mm ahead of the
//! command, the shaper then drove the arm after it, overshooting, and the loop rang in a
//! self-sustained ±1.3 N, 3 Hz cycle (a rate limiter's windup). So the controller tells
//! the loop what the shaper really did ([`ForceLoop::carried_out`]): the commanded depth
//! follows the shaper, and the integral stops winding up in the direction it was held.

/// Gains and filters of the force loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceGains {
    /// Depth rate per newton of error, (m/s)/N.
    pub kp_m_per_s_per_n: f64,
    /// Depth rate per newton-second of integrated error, (m/s)/(N s).
    pub ki_m_per_s_per_n_s: f64,
    /// Depth rate subtracted per N/s of force rate, (m/s)/(N/s).
    pub kd_m_per_n: f64,
    /// Cut-off of the force low-pass filter, hertz.
    pub filter_hz: f64,
    /// How fast the setpoint moves to a new target, N/s.
    pub setpoint_ramp_n_per_s: f64,
    /// The integral only accumulates while the error is inside this band, newtons, so the
    /// lag while the setpoint ramps up does not wind it up into an overshoot.
    pub integral_zone_n: f64,
}

impl Default for ForceGains {
    fn default() -> Self {
        ForceGains {
            kp_m_per_s_per_n: 0.03,
            ki_m_per_s_per_n_s: 0.08,
            kd_m_per_n: 0.0004,
            filter_hz: 40.0,
            setpoint_ramp_n_per_s: 15.0,
            integral_zone_n: 0.5,
        }
    }
}

/// A first-order low-pass filter with its derivative.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilteredForce {
    value_n: f64,
    rate_n_per_s: f64,
    primed: bool,
}

impl FilteredForce {
    /// An empty filter; the first sample primes it.
    pub fn new() -> FilteredForce {
        FilteredForce {
            value_n: 0.0,
            rate_n_per_s: 0.0,
            primed: false,
        }
    }

    /// Feeds one sample taken `dt_s` after the previous one.
    pub fn update(&mut self, sample_n: f64, dt_s: f64, cutoff_hz: f64) {
        if !self.primed {
            self.value_n = sample_n;
            self.rate_n_per_s = 0.0;
            self.primed = true;
            return;
        }
        let tau_s = 1.0 / (2.0 * std::f64::consts::PI * cutoff_hz);
        let alpha = dt_s / (dt_s + tau_s);
        let previous = self.value_n;
        self.value_n += alpha * (sample_n - self.value_n);
        let raw_rate = (self.value_n - previous) / dt_s;
        self.rate_n_per_s += alpha * (raw_rate - self.rate_n_per_s);
    }

    /// The filtered force, newtons.
    pub fn value_n(&self) -> f64 {
        self.value_n
    }

    /// The filtered force rate, N/s.
    pub fn rate_n_per_s(&self) -> f64 {
        self.rate_n_per_s
    }
}

impl Default for FilteredForce {
    fn default() -> Self {
        FilteredForce::new()
    }
}

/// The force loop's state while in contact.
#[derive(Debug, Clone, PartialEq)]
pub struct ForceLoop {
    gains: ForceGains,
    target_n: f64,
    setpoint_n: f64,
    integral_n_s: f64,
    /// Which way the last rate was cut short downstream (the shaper's limits): `1.0` if
    /// the command pressed in less than asked, `-1.0` if it lifted less, `0.0` if it moved
    /// as asked.
    held_sign: f64,
}

impl ForceLoop {
    /// A loop that starts regulating at the currently sensed force `start_n` and ramps to
    /// `target_n`.
    pub fn new(gains: ForceGains, start_n: f64, target_n: f64) -> ForceLoop {
        ForceLoop {
            gains,
            target_n,
            setpoint_n: start_n.max(0.0),
            integral_n_s: 0.0,
            held_sign: 0.0,
        }
    }

    /// The force the loop is ramping to, newtons.
    pub fn target_n(&self) -> f64 {
        self.target_n
    }

    /// The current (ramped) setpoint, newtons.
    pub fn setpoint_n(&self) -> f64 {
        self.setpoint_n
    }

    /// Sets a new target; the setpoint ramps there.
    pub fn set_target(&mut self, target_n: f64) {
        self.target_n = target_n;
    }

    /// One tick: returns the depth rate along the probe axis, m/s (positive presses in),
    /// at most `max_speed_m_per_s` either way; `may_press` false forbids pressing deeper.
    pub fn update(
        &mut self,
        force: &FilteredForce,
        dt_s: f64,
        max_speed_m_per_s: f64,
        may_press: bool,
    ) -> f64 {
        let ramp = self.gains.setpoint_ramp_n_per_s * dt_s;
        self.setpoint_n += (self.target_n - self.setpoint_n).clamp(-ramp, ramp);
        let error_n = self.setpoint_n - force.value_n();
        let unclamped = self.gains.kp_m_per_s_per_n * error_n
            + self.gains.ki_m_per_s_per_n_s * self.integral_n_s
            - self.gains.kd_m_per_n * force.rate_n_per_s();
        let mut rate = unclamped.clamp(-max_speed_m_per_s, max_speed_m_per_s);
        if !may_press {
            rate = rate.min(0.0);
        }
        // Anti-windup: integrate only near the setpoint, and only while the output is not
        // held at a bound (its own, or the shaper's last tick) in the direction the error
        // pushes.
        let saturated = (rate - unclamped).abs() > 1e-12 && rate.signum() == error_n.signum();
        let held = self.held_sign != 0.0 && self.held_sign == error_n.signum();
        if !saturated && !held && error_n.abs() <= self.gains.integral_zone_n {
            self.integral_n_s += error_n * dt_s;
        }
        rate
    }

    /// Reports how fast the commanded depth really moved after [`ForceLoop::update`] asked
    /// for `requested_m_per_s` (positive presses in): the setpoint shaper may have held it
    /// to the speed or acceleration limit. The caller keeps its commanded depth where the
    /// shaper put it; the loop stops integrating the error that the limit, not the tissue,
    /// leaves.
    pub fn carried_out(&mut self, requested_m_per_s: f64, achieved_m_per_s: f64) {
        /// A shortfall below this is rounding, not a limit, m/s.
        const TOLERANCE_M_PER_S: f64 = 1e-6;
        let shortfall = requested_m_per_s - achieved_m_per_s;
        self.held_sign = if shortfall.abs() > TOLERANCE_M_PER_S {
            shortfall.signum()
        } else {
            0.0
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A spring of 900 N/m (arm impedance in series with tissue) under the loop.
    #[test]
    fn settles_on_a_spring_without_steady_state_error() {
        let gains = ForceGains::default();
        let mut filter = FilteredForce::new();
        let mut force_loop = ForceLoop::new(gains, 0.3, 5.0);
        let stiffness_n_per_m = 900.0;
        let mut depth_m: f64 = 0.3 / stiffness_n_per_m;
        let mut peak_n: f64 = 0.0;
        for _ in 0..3000 {
            let force_n = stiffness_n_per_m * depth_m.max(0.0);
            peak_n = peak_n.max(force_n);
            filter.update(force_n, 0.001, gains.filter_hz);
            depth_m += force_loop.update(&filter, 0.001, 0.03, true) * 0.001;
        }
        let force_n = stiffness_n_per_m * depth_m;
        assert!((force_n - 5.0).abs() < 0.01, "settled at {force_n}");
        assert!(peak_n < 5.5, "peak {peak_n}");
    }

    /// While the shaper holds the rate back, the integral must not grow behind it.
    #[test]
    fn the_integral_does_not_wind_up_while_the_rate_is_held_back() {
        let gains = ForceGains::default();
        let mut filter = FilteredForce::new();
        filter.update(4.7, 0.001, gains.filter_hz);
        let mut force_loop = ForceLoop::new(gains, 5.0, 5.0);
        let first = force_loop.update(&filter, 0.001, 0.03, true);
        for _ in 0..1000 {
            let asked = force_loop.update(&filter, 0.001, 0.03, true);
            // The command pressed in at only half the rate asked.
            force_loop.carried_out(asked, asked / 2.0);
        }
        let held = force_loop.update(&filter, 0.001, 0.03, true);
        assert!((held - first).abs() < 1e-4, "{first} then {held}");
        // Once the command follows again, the integral removes the error.
        for _ in 0..1000 {
            let asked = force_loop.update(&filter, 0.001, 0.03, true);
            force_loop.carried_out(asked, asked);
        }
        let free = force_loop.update(&filter, 0.001, 0.03, true);
        assert!(free > held + 0.01, "{held} then {free}");
    }
}
