//! What the controller is tuned with: the limits, the sensor checks, the force loop, the
//! impedances and the timings of each phase.

use crate::robot::driver::Stiffness;
use crate::robot::force::ForceGains;
use crate::robot::limits::RobotLimits;
use crate::robot::sensor::SensorLimits;

/// Everything the controller is tuned with.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerConfig {
    /// The limits held at every tick.
    pub limits: RobotLimits,
    /// F/T plausibility thresholds.
    pub sensor: SensorLimits,
    /// Force loop gains.
    pub gains: ForceGains,
    /// Nominal tick period, seconds (1 kHz).
    pub period_s: f64,
    /// Impedance in free motion: stiff, for accurate paths.
    pub free_stiffness: Stiffness,
    /// Impedance in contact: compliant, so the tissue meets a soft arm.
    pub contact_stiffness: Stiffness,
    /// Filtered axial force that counts as touching the skin, newtons.
    pub touch_n: f64,
    /// How long the sensor is averaged at the entry pose to remove its bias, seconds.
    pub tare_s: f64,
    /// Force within this of the setpoint for `settle_s` counts as landed, newtons.
    pub settle_band_n: f64,
    /// See `settle_band_n`, seconds.
    pub settle_s: f64,
    /// How long past the plan's end the entry pose may take to reach, seconds.
    pub reach_timeout_s: f64,
    /// Distance lifted along the probe axis by a retraction that has no entry pose (after
    /// a restart), metres.
    pub retract_distance_m: f64,
    /// Distance jumped back along the probe axis when the force cap is breached, metres.
    pub back_off_m: f64,
    /// While scanning, the probe tilts about its y axis towards the end of the face that
    /// presses harder (Yang et al.'s fine adjustment) at this rate per N m of torque, rad/s.
    pub scan_tilt_gain_rad_per_s_per_n_m: f64,
    /// Fastest tilt while scanning, rad/s (Yang et al. adjust by at most 0.2 degrees a step).
    pub scan_tilt_rate_rad_per_s: f64,
    /// Largest total tilt a scan may add, radians.
    pub scan_max_tilt_rad: f64,
    /// Torque below which the face counts as evenly pressed, N m (above the sensor noise).
    pub scan_tilt_deadband_n_m: f64,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        ControllerConfig {
            limits: RobotLimits::default(),
            sensor: SensorLimits::default(),
            gains: ForceGains::default(),
            period_s: 0.001,
            free_stiffness: Stiffness {
                translational_n_per_m: 3000.0,
                rotational_n_m_per_rad: 200.0,
            },
            contact_stiffness: Stiffness {
                translational_n_per_m: 1000.0,
                rotational_n_m_per_rad: 100.0,
            },
            touch_n: 0.5,
            tare_s: 0.1,
            settle_band_n: 0.5,
            settle_s: 0.2,
            reach_timeout_s: 5.0,
            retract_distance_m: 0.03,
            back_off_m: 0.005,
            scan_tilt_gain_rad_per_s_per_n_m: 1.0,
            scan_tilt_rate_rad_per_s: 2f64.to_radians(),
            scan_max_tilt_rad: 10f64.to_radians(),
            scan_tilt_deadband_n_m: 0.004,
        }
    }
}
