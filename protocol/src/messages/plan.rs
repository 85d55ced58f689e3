//! Motion plans the console proposes and the operator approves, and the hash approvals bind to.

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::types::{PlanId, Pose};
use crate::validate::{self, MAX_WAYPOINTS, Problem, Validate, ValidationError};

/// A timed probe path in the robot base frame, ending at a landing pose on the patient.
///
/// Layout: `plan_id` varint u64, `label` string, `waypoints` varint count then each
/// [`Waypoint`], `goal` [`Pose`], `contact_force_n` f64 LE, `max_speed_m_per_s` f64 LE,
/// `scan` varint count then each [`ScanPoint`], `force_band_n` f64 LE.
/// [`PlanHash::of`] hashes exactly these bytes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// Console-chosen identifier, unique within the session.
    pub plan_id: PlanId,
    /// What the plan is for (e.g. `FAST RUQ`), for the operator and the logs.
    pub label: String,
    /// The free-motion path, at least one point, times strictly increasing from 0.
    pub waypoints: Vec<Waypoint>,
    /// The landing pose: probe tip on the skin, z axis along the inward surface normal.
    pub robot_base_from_goal: Pose,
    /// Contact force setpoint along the probe axis once landed, newtons.
    pub contact_force_n: f64,
    /// The highest Cartesian probe speed the path may use, m/s (the ambulance enforces its
    /// own lower cap as well).
    pub max_speed_m_per_s: f64,
    /// After landing, a scan across the skin (Yang et al.): points in the landing pose's
    /// x-y plane, timed from when the contact force has settled. Empty: land and hold.
    pub scan: Vec<ScanPoint>,
    /// Half-width `f` of the force band `[F - f, F + f]` the scan keeps (Yang et al.),
    /// newtons.
    pub force_band_n: f64,
}

/// One timed point of a scan path.
///
/// Layout: `time_from_start_s` f64 LE, `offset_m` 2 f64 LE.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "arbitrary", derive(arbitrary::Arbitrary))]
pub struct ScanPoint {
    /// When the probe should be here, seconds after the scan starts.
    pub time_from_start_s: f64,
    /// Offset from the landing point along the landing pose's x and y axes (across the
    /// skin), metres.
    pub offset_m: [f64; 2],
}

/// One timed pose on a plan's path.
///
/// Layout: `time_from_start_s` f64 LE, `robot_base_from_probe_tip` [`Pose`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "arbitrary", derive(arbitrary::Arbitrary))]
pub struct Waypoint {
    /// When the probe should be here, seconds after the plan starts.
    pub time_from_start_s: f64,
    /// Where the probe tip should be, in the robot base frame.
    pub robot_base_from_probe_tip: Pose,
}

/// SHA-256 of a plan's encoded bytes. An [`crate::Approval`] names the hash of the exact plan
/// the operator saw; the ambulance runs a plan only if its own hash of the plan it holds
/// matches. Layout: 32 raw bytes.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "arbitrary", derive(arbitrary::Arbitrary))]
pub struct PlanHash(pub [u8; 32]);

impl PlanHash {
    /// Hashes the plan's canonical encoding: what the console puts inside the
    /// [`crate::Command`] frame (postcard encodes a nested struct as its own bytes). The
    /// ambulance hashes its re-encoding of the plan it decoded, so both sides hash the same
    /// canonical bytes even if a sender were to use non-minimal varints.
    pub fn of(plan: &Plan) -> Result<PlanHash, postcard::Error> {
        let bytes = postcard::to_allocvec(plan)?;
        Ok(PlanHash(Sha256::digest(&bytes).into()))
    }
}

impl std::fmt::Debug for PlanHash {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "PlanHash({self})")
    }
}

impl std::fmt::Display for PlanHash {
    /// The first 8 bytes in hex, enough to tell plans apart in logs.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for byte in self.0.iter().take(8) {
            write!(f, "{byte:02x}")?;
        }
        Ok(())
    }
}

impl Validate for Plan {
    fn validate(&self) -> Result<(), ValidationError> {
        validate::text("plan.label", &self.label)?;
        validate::max_len("plan.waypoints", self.waypoints.len(), MAX_WAYPOINTS)?;
        if self.waypoints.is_empty() {
            return Err(ValidationError {
                field: "plan.waypoints",
                problem: Problem::Empty,
            });
        }
        if self.waypoints.first().map(|w| w.time_from_start_s) != Some(0.0) {
            return Err(ValidationError {
                field: "plan.waypoints.time_from_start_s",
                problem: Problem::OutOfRange {
                    value: self
                        .waypoints
                        .first()
                        .map_or(f64::NAN, |w| w.time_from_start_s),
                    min: 0.0,
                    max: 0.0,
                },
            });
        }
        let mut previous_s = f64::NEG_INFINITY;
        for waypoint in &self.waypoints {
            let t = waypoint.time_from_start_s;
            validate::in_range("plan.waypoints.time_from_start_s", t, 0.0, 3600.0)?;
            if t <= previous_s {
                return Err(ValidationError {
                    field: "plan.waypoints.time_from_start_s",
                    problem: Problem::NotIncreasing,
                });
            }
            previous_s = t;
            validate::pose(
                "plan.waypoints.robot_base_from_probe_tip",
                &waypoint.robot_base_from_probe_tip,
            )?;
        }
        validate::pose("plan.robot_base_from_goal", &self.robot_base_from_goal)?;
        validate::in_range("plan.contact_force_n", self.contact_force_n, 0.0, 1000.0)?;
        validate::in_range("plan.max_speed_m_per_s", self.max_speed_m_per_s, 0.0, 10.0)?;
        validate::in_range("plan.force_band_n", self.force_band_n, 0.0, 100.0)?;
        validate::max_len("plan.scan", self.scan.len(), MAX_WAYPOINTS)?;
        let mut previous_s = f64::NEG_INFINITY;
        for (i, point) in self.scan.iter().enumerate() {
            let t = point.time_from_start_s;
            if i == 0 {
                // A scan starts where the landing settled.
                validate::in_range("plan.scan.time_from_start_s", t, 0.0, 0.0)?;
            }
            validate::in_range("plan.scan.time_from_start_s", t, 0.0, 3600.0)?;
            if t <= previous_s {
                return Err(ValidationError {
                    field: "plan.scan.time_from_start_s",
                    problem: Problem::NotIncreasing,
                });
            }
            previous_s = t;
            validate::finite("plan.scan.offset_m", &point.offset_m)?;
            for offset in point.offset_m {
                validate::in_range("plan.scan.offset_m", offset, -1.0, 1.0)?;
            }
        }
        Ok(())
    }
}

#[cfg(feature = "arbitrary")]
impl<'a> arbitrary::Arbitrary<'a> for Plan {
    /// Mostly valid plans (short labels, increasing times, forces and speeds in range) with
    /// the occasional invalid one, so round trips exercise both paths.
    fn arbitrary(u: &mut arbitrary::Unstructured<'a>) -> arbitrary::Result<Self> {
        let count = u.int_in_range(0..=40usize)?;
        let mut time_s = 0.0;
        let mut waypoints = Vec::with_capacity(count);
        for _ in 0..count {
            waypoints.push(Waypoint {
                time_from_start_s: time_s,
                robot_base_from_probe_tip: Pose::arbitrary(u)?,
            });
            time_s += f64::from(u.int_in_range(1..=1000u16)?) / 100.0;
        }
        Ok(Plan {
            plan_id: PlanId(u.arbitrary()?),
            label: u.arbitrary()?,
            waypoints,
            robot_base_from_goal: Pose::arbitrary(u)?,
            contact_force_n: f64::from(u.int_in_range(0..=2000u16)?) / 100.0,
            max_speed_m_per_s: f64::from(u.int_in_range(0..=500u16)?) / 1000.0,
            scan: {
                let count = u.int_in_range(0..=5usize)?;
                (0..count)
                    .map(|i| ScanPoint {
                        time_from_start_s: i as f64,
                        offset_m: [f64::from(i as u8) * 0.005, 0.0],
                    })
                    .collect()
            },
            force_band_n: f64::from(u.int_in_range(0..=300u16)?) / 100.0,
        })
    }
}
