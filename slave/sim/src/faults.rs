//! Faults the simulator can inject, for the tests that prove each safety reaction.

use nalgebra::Vector3;
use teleecho_robot_model::iiwa::JOINT_LIMITS_RAD;
use teleecho_slave_core::robot::{JOINTS, WrenchReading};

/// One injected fault.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SimFault {
    /// The F/T sensor repeats its current sample forever.
    SensorStuck,
    /// The F/T sensor reports NaN.
    SensorNan,
    /// The next F/T sample carries this extra force along the probe axis, once.
    SensorSpike {
        /// Extra axial force, newtons.
        force_n: f64,
    },
    /// Every F/T sample from now on carries this extra force along the probe axis.
    SensorOffset {
        /// Extra axial force, newtons.
        force_n: f64,
    },
    /// The F/T zero drifts along the probe axis at this rate from now on (thermal drift).
    SensorDrift {
        /// Drift rate, N/s.
        force_n_per_s: f64,
    },
    /// The joint encoder reports joint `joint` (0-based) this close to its upper limit.
    JointNearLimit {
        /// Joint index, 0-based.
        joint: usize,
        /// Distance to the limit, radians.
        distance_rad: f64,
    },
}

/// The faults in effect.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FaultState {
    stuck: Option<Option<WrenchReading>>,
    nan: bool,
    spike_n: Option<f64>,
    offset_n: f64,
    drift_n_per_s: f64,
    joint_near_limit: Option<(usize, f64)>,
}

impl FaultState {
    /// Adds a fault.
    pub fn inject(&mut self, fault: SimFault) {
        match fault {
            SimFault::SensorStuck => self.stuck = Some(None),
            SimFault::SensorNan => self.nan = true,
            SimFault::SensorSpike { force_n } => self.spike_n = Some(force_n),
            SimFault::SensorOffset { force_n } => self.offset_n += force_n,
            SimFault::SensorDrift { force_n_per_s } => self.drift_n_per_s += force_n_per_s,
            SimFault::JointNearLimit {
                joint,
                distance_rad,
            } => self.joint_near_limit = Some((joint, distance_rad)),
        }
    }

    /// What the sensor reports given the clean sample, one sample every `period_s`.
    pub fn apply_to_wrench(&mut self, clean: WrenchReading, period_s: f64) -> WrenchReading {
        self.offset_n += self.drift_n_per_s * period_s;
        let mut sample = clean;
        sample.force_n += Vector3::new(0.0, 0.0, self.offset_n);
        if let Some(extra_n) = self.spike_n.take() {
            sample.force_n.z += extra_n;
        }
        if self.nan {
            sample.force_n.z = f64::NAN;
        }
        match &mut self.stuck {
            Some(Some(frozen)) => *frozen,
            Some(slot) => {
                *slot = Some(sample);
                sample
            }
            None => sample,
        }
    }

    /// What the joint encoders report given the true angles.
    pub fn apply_to_joints(&self, q_rad: &mut [f64; JOINTS]) {
        if let Some((joint, distance_rad)) = self.joint_near_limit
            && let (Some(q), Some(limit)) = (q_rad.get_mut(joint), JOINT_LIMITS_RAD.get(joint))
        {
            *q = limit - distance_rad;
        }
    }
}
