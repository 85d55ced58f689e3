//! Plausibility checks on the F/T sensor, run on every sample before the controller uses it:
//! non-finite values, a stuck sensor, single-sample spikes, and an implausible bias at tare.

use nalgebra::Vector3;

use super::driver::WrenchReading;

/// Thresholds of the sensor checks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorLimits {
    /// This many bit-identical samples in a row mean the sensor is stuck (a live sensor
    /// always shows noise).
    pub stuck_samples: u32,
    /// A sample this far (N) from both its predecessor and the recent trend is a force spike.
    pub spike_n: f64,
    /// This many spikes within `spike_window_samples` make the sensor untrustworthy.
    pub spikes_fault: u32,
    /// Window for counting spikes, samples.
    pub spike_window_samples: u32,
    /// The largest bias the tare may remove, newtons; more means a faulty sensor.
    pub max_bias_n: f64,
}

impl Default for SensorLimits {
    fn default() -> Self {
        SensorLimits {
            stuck_samples: 20,
            spike_n: 2.0,
            spikes_fault: 3,
            spike_window_samples: 100,
            max_bias_n: 1.5,
        }
    }
}

/// What a sample turned out to be.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SampleVerdict {
    /// Plausible: use it.
    Good(WrenchReading),
    /// A lone force spike: ignore it and use the previous good sample (given here).
    Spike(WrenchReading),
    /// The sensor cannot be trusted any more.
    Faulty(SensorFault),
}

/// Why the sensor is no longer trusted.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum SensorFault {
    /// A component is NaN or infinite.
    #[error("F/T sample is not a finite number")]
    NonFinite,
    /// The same bits for too many samples.
    #[error("F/T sensor stuck: {samples} identical samples")]
    Stuck {
        /// How many.
        samples: u32,
    },
    /// Spikes keep coming.
    #[error("F/T sensor noisy: {spikes} spikes in {window} samples")]
    Spikes {
        /// How many spikes.
        spikes: u32,
        /// In how many samples.
        window: u32,
    },
    /// The unloaded reading at tare is too far from zero.
    #[error("F/T bias {bias_n:.2} N at tare exceeds {max_n} N: sensor offset")]
    Offset {
        /// The measured bias norm.
        bias_n: f64,
        /// The limit.
        max_n: f64,
    },
}

/// Checks each sample against the previous ones. Sans-IO: feed it samples in order.
#[derive(Debug, Clone)]
pub struct SensorCheck {
    limits: SensorLimits,
    last: Option<WrenchReading>,
    last_good: WrenchReading,
    identical: u32,
    spike_ages: Vec<u32>,
    pending: Option<WrenchReading>,
    samples: u32,
}

impl SensorCheck {
    /// A check with no history.
    pub fn new(limits: SensorLimits) -> SensorCheck {
        SensorCheck {
            limits,
            last: None,
            last_good: WrenchReading::ZERO,
            identical: 0,
            spike_ages: Vec::with_capacity(8),
            pending: None,
            samples: 0,
        }
    }

    /// The thresholds in use.
    pub fn limits(&self) -> &SensorLimits {
        &self.limits
    }

    /// Judges one sample.
    pub fn check(&mut self, sample: &WrenchReading) -> SampleVerdict {
        self.samples = self.samples.wrapping_add(1);
        if !sample.is_finite() {
            return SampleVerdict::Faulty(SensorFault::NonFinite);
        }
        if self
            .last
            .as_ref()
            .is_some_and(|last| same_bits(last, sample))
        {
            self.identical += 1;
            if self.identical + 1 >= self.limits.stuck_samples {
                return SampleVerdict::Faulty(SensorFault::Stuck {
                    samples: self.identical + 1,
                });
            }
        } else {
            self.identical = 0;
        }
        self.last = Some(*sample);
        let window = self.limits.spike_window_samples;
        let now = self.samples;
        self.spike_ages.retain(|&at| now.wrapping_sub(at) < window);
        let jump_n = (sample.force_n - self.last_good.force_n).norm();
        if jump_n > self.limits.spike_n && self.samples > 1 {
            // A real step (contact, impact) persists; a force spike is gone the next sample.
            // Two jumped samples in a row that agree with each other are a real step.
            let confirmed = self
                .pending
                .is_some_and(|p| (sample.force_n - p.force_n).norm() <= self.limits.spike_n);
            if confirmed {
                self.spike_ages.pop();
            } else {
                self.spike_ages.push(now);
                self.pending = Some(*sample);
                let spikes = u32::try_from(self.spike_ages.len()).unwrap_or(u32::MAX);
                if spikes >= self.limits.spikes_fault {
                    return SampleVerdict::Faulty(SensorFault::Spikes { spikes, window });
                }
                return SampleVerdict::Spike(self.last_good);
            }
        }
        self.pending = None;
        self.last_good = *sample;
        SampleVerdict::Good(*sample)
    }

    /// Checks a tare: the mean unloaded reading must be small, or the sensor is offset.
    pub fn check_bias(&self, bias: &WrenchReading) -> Result<(), SensorFault> {
        let bias_n = bias.force_n.norm();
        if bias_n > self.limits.max_bias_n || !bias_n.is_finite() {
            Err(SensorFault::Offset {
                bias_n,
                max_n: self.limits.max_bias_n,
            })
        } else {
            Ok(())
        }
    }
}

fn same_bits(a: &WrenchReading, b: &WrenchReading) -> bool {
    let bits = |w: &WrenchReading| -> [u64; 6] {
        let f: Vector3<f64> = w.force_n;
        let t: Vector3<f64> = w.torque_n_m;
        [
            f.x.to_bits(),
            f.y.to_bits(),
            f.z.to_bits(),
            t.x.to_bits(),
            t.y.to_bits(),
            t.z.to_bits(),
        ]
    };
    bits(a) == bits(b)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reading(z: f64) -> WrenchReading {
        WrenchReading {
            force_n: Vector3::new(0.0, 0.0, z),
            torque_n_m: Vector3::zeros(),
        }
    }

    fn noisy(i: u32) -> WrenchReading {
        reading(5.0 + 0.01 * f64::from(i % 7))
    }

    #[test]
    fn nan_is_faulty_at_once() {
        let mut check = SensorCheck::new(SensorLimits::default());
        assert!(matches!(check.check(&noisy(0)), SampleVerdict::Good(_)));
        assert_eq!(
            check.check(&reading(f64::NAN)),
            SampleVerdict::Faulty(SensorFault::NonFinite)
        );
    }

    #[test]
    fn identical_samples_mean_stuck() {
        let mut check = SensorCheck::new(SensorLimits::default());
        let mut verdicts = Vec::new();
        for _ in 0..20 {
            verdicts.push(check.check(&reading(5.0)));
        }
        assert!(
            verdicts[..19]
                .iter()
                .all(|v| matches!(v, SampleVerdict::Good(_)))
        );
        assert_eq!(
            verdicts[19],
            SampleVerdict::Faulty(SensorFault::Stuck { samples: 20 })
        );
    }

    #[test]
    fn a_lone_spike_is_ignored_and_a_real_step_accepted() {
        let mut check = SensorCheck::new(SensorLimits::default());
        for i in 0..10 {
            check.check(&noisy(i));
        }
        assert_eq!(check.check(&reading(12.0)), SampleVerdict::Spike(noisy(9)));
        assert!(matches!(check.check(&noisy(11)), SampleVerdict::Good(_)));
        // A step that stays is real after one sample.
        assert!(matches!(
            check.check(&reading(9.0)),
            SampleVerdict::Spike(_)
        ));
        assert_eq!(
            check.check(&reading(9.01)),
            SampleVerdict::Good(reading(9.01))
        );
    }

    #[test]
    fn repeated_spikes_are_a_fault() {
        // Spikes at samples 4, 9 and 14: the third is a fault.
        let mut check = SensorCheck::new(SensorLimits::default());
        let verdicts: Vec<_> = (0..15)
            .map(|i| check.check(&if i % 5 == 4 { reading(20.0) } else { noisy(i) }))
            .collect();
        assert_eq!(
            verdicts[14],
            SampleVerdict::Faulty(SensorFault::Spikes {
                spikes: 3,
                window: 100
            })
        );
    }

    #[test]
    fn a_large_bias_at_tare_is_an_offset() {
        let check = SensorCheck::new(SensorLimits::default());
        assert!(check.check_bias(&reading(0.3)).is_ok());
        assert!(matches!(
            check.check_bias(&reading(2.5)),
            Err(SensorFault::Offset { .. })
        ));
    }
}
