//! The plan envelope: limits a plan must respect before the ambulance will even hold it
//! for approval. The robot loop enforces its own limits again at every tick
//! (docs/safety.md); this check refuses, up front and with a reason, what could never run.

use teleecho_protocol::{Plan, Pose};

/// The highest force cap the configuration may set, newtons. ISO/TS 15066 puts the
/// transient pressure threshold for the chest near 25 N/mm over small areas; sonography
/// uses 2-10 N, so 20 N leaves margin above practice and below harm.
pub const MAX_FORCE_CAP_N: f64 = 20.0;

/// Limits on plans, in the robot base frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Envelope {
    /// Lower corner of the workspace box the probe tip must stay in, metres.
    pub workspace_min_m: [f64; 3],
    /// Upper corner of the workspace box, metres.
    pub workspace_max_m: [f64; 3],
    /// Hard cap on the contact force setpoint, newtons (at most [`MAX_FORCE_CAP_N`]).
    pub force_cap_n: f64,
    /// Fastest Cartesian probe speed in free motion, m/s.
    pub max_free_speed_m_per_s: f64,
    /// Longest plan, seconds.
    pub max_duration_s: f64,
}

impl Default for Envelope {
    fn default() -> Self {
        Envelope {
            workspace_min_m: [-0.2, -0.8, -0.1],
            workspace_max_m: [1.0, 0.8, 0.9],
            force_cap_n: 15.0,
            max_free_speed_m_per_s: 0.15,
            max_duration_s: 120.0,
        }
    }
}

/// Which limit a plan breaks, with the numbers. Sent to the console in a Nack.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EnvelopeViolation {
    /// The contact force setpoint exceeds the cap.
    #[error("contact force {requested_n} N exceeds the {cap_n} N cap")]
    Force {
        /// Requested setpoint.
        requested_n: f64,
        /// The cap.
        cap_n: f64,
    },
    /// A pose lies outside the workspace box.
    #[error("{what} at {position_m:?} m is outside the workspace box")]
    Workspace {
        /// Which pose (`waypoint 3`, `goal`).
        what: String,
        /// Its position.
        position_m: [f64; 3],
    },
    /// A segment would move faster than allowed.
    #[error(
        "segment {segment} moves at {speed_m_per_s:.3} m/s, above the {limit_m_per_s} m/s limit"
    )]
    Speed {
        /// Index of the segment's first waypoint.
        segment: usize,
        /// Its speed.
        speed_m_per_s: f64,
        /// The limit (the plan's own or the envelope's, whichever is lower).
        limit_m_per_s: f64,
    },
    /// The plan lasts too long.
    #[error("plan lasts {duration_s} s, longer than {max_s} s")]
    Duration {
        /// Its duration.
        duration_s: f64,
        /// The limit.
        max_s: f64,
    },
}

impl Envelope {
    /// Checks the whole plan; the first violation found is returned.
    pub fn check(&self, plan: &Plan) -> Result<(), EnvelopeViolation> {
        let cap_n = self.force_cap_n.min(MAX_FORCE_CAP_N);
        if plan.contact_force_n > cap_n {
            return Err(EnvelopeViolation::Force {
                requested_n: plan.contact_force_n,
                cap_n,
            });
        }
        for (i, waypoint) in plan.waypoints.iter().enumerate() {
            self.inside(
                &format!("waypoint {i}"),
                &waypoint.robot_base_from_probe_tip,
            )?;
        }
        self.inside("goal", &plan.robot_base_from_goal)?;
        let limit_m_per_s = plan.max_speed_m_per_s.min(self.max_free_speed_m_per_s);
        for (segment, pair) in plan.waypoints.windows(2).enumerate() {
            if let [a, b] = pair {
                let distance_m =
                    distance(&a.robot_base_from_probe_tip, &b.robot_base_from_probe_tip);
                let speed_m_per_s = distance_m / (b.time_from_start_s - a.time_from_start_s);
                // One per cent allows for rounding in the planner's time parameterisation.
                if speed_m_per_s > limit_m_per_s * 1.01 {
                    return Err(EnvelopeViolation::Speed {
                        segment,
                        speed_m_per_s,
                        limit_m_per_s,
                    });
                }
            }
        }
        let duration_s = plan.waypoints.last().map_or(0.0, |w| w.time_from_start_s);
        if duration_s > self.max_duration_s {
            return Err(EnvelopeViolation::Duration {
                duration_s,
                max_s: self.max_duration_s,
            });
        }
        Ok(())
    }

    fn inside(&self, what: &str, pose: &Pose) -> Result<(), EnvelopeViolation> {
        let p = pose.translation_m;
        let inside = (0..3).all(|i| {
            let (lo, hi) = (self.workspace_min_m.get(i), self.workspace_max_m.get(i));
            matches!((p.get(i), lo, hi), (Some(v), Some(lo), Some(hi)) if (lo..=hi).contains(&v))
        });
        if inside {
            Ok(())
        } else {
            Err(EnvelopeViolation::Workspace {
                what: what.to_owned(),
                position_m: p,
            })
        }
    }
}

fn distance(a: &Pose, b: &Pose) -> f64 {
    a.translation_m
        .iter()
        .zip(b.translation_m.iter())
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

#[cfg(test)]
mod tests {
    use teleecho_protocol::{PlanId, Waypoint};

    use super::*;

    fn plan(points: &[([f64; 3], f64)]) -> Plan {
        Plan {
            plan_id: PlanId(1),
            label: "test".into(),
            waypoints: points
                .iter()
                .map(|&(p, t)| Waypoint {
                    time_from_start_s: t,
                    robot_base_from_probe_tip: Pose::from_translation(p),
                })
                .collect(),
            robot_base_from_goal: Pose::from_translation([0.5, 0.0, 0.3]),
            contact_force_n: 5.0,
            max_speed_m_per_s: 0.1,
            scan: Vec::new(),
            force_band_n: 1.0,
        }
    }

    #[test]
    fn accepts_a_slow_plan_inside_the_box() {
        let ok = plan(&[([0.5, 0.0, 0.5], 0.0), ([0.5, 0.0, 0.4], 1.0)]);
        assert_eq!(Envelope::default().check(&ok), Ok(()));
    }

    #[test]
    fn refuses_force_above_the_cap_workspace_exits_and_speeding() {
        let envelope = Envelope::default();
        let mut strong = plan(&[([0.5, 0.0, 0.5], 0.0)]);
        strong.contact_force_n = 16.0;
        assert!(matches!(
            envelope.check(&strong),
            Err(EnvelopeViolation::Force { .. })
        ));

        let outside = plan(&[([0.5, 0.0, 0.5], 0.0), ([0.5, 0.0, 1.5], 60.0)]);
        assert!(matches!(
            envelope.check(&outside),
            Err(EnvelopeViolation::Workspace { .. })
        ));

        // 0.2 m in 1 s is 0.2 m/s, above the plan's own 0.1 m/s.
        let fast = plan(&[([0.5, 0.0, 0.5], 0.0), ([0.5, 0.2, 0.5], 1.0)]);
        assert!(matches!(
            envelope.check(&fast),
            Err(EnvelopeViolation::Speed { segment: 0, .. })
        ));
    }

    #[test]
    fn a_configured_cap_above_the_maximum_is_clamped() {
        let envelope = Envelope {
            force_cap_n: 100.0,
            ..Envelope::default()
        };
        let mut strong = plan(&[([0.5, 0.0, 0.5], 0.0)]);
        strong.contact_force_n = 25.0;
        assert_eq!(
            envelope.check(&strong),
            Err(EnvelopeViolation::Force {
                requested_n: 25.0,
                cap_n: MAX_FORCE_CAP_N
            })
        );
    }
}
