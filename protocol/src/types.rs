//! Small value types the messages share: roles, identifiers, poses.

use serde::{Deserialize, Serialize};

/// What a peer is allowed to be on the control link. The ambulance maps each console's
/// certificate subject (its `OU`) to one of these; a peer never chooses its own role.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "arbitrary", derive(arbitrary::Arbitrary))]
pub enum Role {
    /// The ambulance agent: owns the robot and its safety limits. Tag 0.
    Ambulance,
    /// A sonographer's console: may command the robot (one console at a time). Tag 1.
    Console,
    /// A watching console (a supervisor, a student): receives telemetry, may not command. Tag 2.
    Observer,
}

impl Role {
    /// The lower-case name used in certificate subjects and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Ambulance => "ambulance",
            Role::Console => "console",
            Role::Observer => "observer",
        }
    }

    /// Parses the lower-case name used in certificate subjects; `None` for anything else.
    pub fn from_name(name: &str) -> Option<Role> {
        match name {
            "ambulance" => Some(Role::Ambulance),
            "console" => Some(Role::Console),
            "observer" => Some(Role::Observer),
            _ => None,
        }
    }
}

impl std::fmt::Display for Role {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Random 128-bit value the ambulance draws for each control session and sends in
/// [`crate::HelloAck`]. Every command carries it, so a command recorded on one session
/// cannot be replayed on another. Layout: 16 raw bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "arbitrary", derive(arbitrary::Arbitrary))]
pub struct SessionNonce(pub [u8; 16]);

/// Identifier of a plan, chosen by the console, unique within a session. Layout: varint u64.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[cfg_attr(feature = "arbitrary", derive(arbitrary::Arbitrary))]
pub struct PlanId(pub u64);

impl std::fmt::Display for PlanId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "plan#{}", self.0)
    }
}

/// A rigid transform `a_from_b` (docs/frames.md): maps coordinates in frame `b` to frame `a`.
/// The frame names live in the field that holds the pose, e.g. `robot_base_from_probe_tip`.
///
/// Layout: `translation_m` as three little-endian f64 (metres), then `rotation_xyzw` as four
/// little-endian f64, a unit quaternion (x, y, z, w). Validation requires finite values and a
/// quaternion norm within 1e-6 of 1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Translation of `b`'s origin in `a`, metres.
    pub translation_m: [f64; 3],
    /// Rotation from `b` to `a` as a unit quaternion `[x, y, z, w]`.
    pub rotation_xyzw: [f64; 4],
}

impl Pose {
    /// The identity transform.
    pub const IDENTITY: Pose = Pose {
        translation_m: [0.0; 3],
        rotation_xyzw: [0.0, 0.0, 0.0, 1.0],
    };

    /// A pure translation, metres.
    pub fn from_translation(translation_m: [f64; 3]) -> Pose {
        Pose {
            translation_m,
            ..Pose::IDENTITY
        }
    }
}

#[cfg(feature = "arbitrary")]
impl<'a> arbitrary::Arbitrary<'a> for Pose {
    /// Poses within ±10 m with a normalised rotation, so random messages are mostly valid.
    fn arbitrary(u: &mut arbitrary::Unstructured<'a>) -> arbitrary::Result<Self> {
        let mut unit = || -> arbitrary::Result<f64> {
            Ok(f64::from(u.int_in_range(-1_000_000i32..=1_000_000)?) / 1_000_000.0)
        };
        let translation_m = [unit()? * 10.0, unit()? * 10.0, unit()? * 10.0];
        let mut q = [unit()?, unit()?, unit()?, unit()?];
        let norm = q.iter().map(|c| c * c).sum::<f64>().sqrt();
        if norm < 1e-3 {
            q = [0.0, 0.0, 0.0, 1.0];
        } else {
            q.iter_mut().for_each(|c| *c /= norm);
        }
        Ok(Pose {
            translation_m,
            rotation_xyzw: q,
        })
    }
}
