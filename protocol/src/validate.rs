//! Semantic checks every message passes before it is encoded and after it is decoded.
//!
//! The codec is total (any bytes give a message or a typed error); these checks add what
//! serde cannot express: finite numbers, unit quaternions, bounded text and list lengths,
//! increasing waypoint times. Limits that depend on the robot (force caps, workspace) are
//! not codec business: the slave's plan envelope checks those.

use crate::types::Pose;

/// Longest text field (names, reasons, versions), bytes of UTF-8.
pub const MAX_TEXT_LEN: usize = 256;
/// Most waypoints one plan may carry (at 1 kHz that is 10 s of dense path; arcs need far fewer).
pub const MAX_WAYPOINTS: usize = 10_000;

/// Why a message failed validation: which field, and what is wrong with it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("field `{field}`: {problem}")]
pub struct ValidationError {
    /// Dotted path of the offending field, e.g. `plan.waypoints.time_from_start_s`.
    pub field: &'static str,
    /// What is wrong with it.
    pub problem: Problem,
}

/// The kinds of invalid value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Problem {
    /// A NaN or infinite number.
    #[error("not a finite number")]
    NotFinite,
    /// A rotation quaternion whose norm is not 1.
    #[error("quaternion norm {norm} is not 1")]
    NotUnitQuaternion {
        /// The norm found.
        norm: f64,
    },
    /// A text or list longer than allowed.
    #[error("length {len} exceeds the maximum {max}")]
    TooLong {
        /// Length found.
        len: usize,
        /// Maximum allowed.
        max: usize,
    },
    /// A list that must not be empty is.
    #[error("must not be empty")]
    Empty,
    /// A sequence of times that must strictly increase does not.
    #[error("values must strictly increase")]
    NotIncreasing,
    /// A number outside its meaningful range.
    #[error("value {value} outside {min}..={max}")]
    OutOfRange {
        /// Value found.
        value: f64,
        /// Smallest allowed.
        min: f64,
        /// Largest allowed.
        max: f64,
    },
}

/// Implemented by every wire type: checks the invariants serde cannot.
pub trait Validate {
    /// `Ok(())` if every field holds a meaningful value.
    fn validate(&self) -> Result<(), ValidationError>;
}

/// Fails with `field` unless every value is finite.
pub fn finite(field: &'static str, values: &[f64]) -> Result<(), ValidationError> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(ValidationError {
            field,
            problem: Problem::NotFinite,
        })
    }
}

/// Fails with `field` unless `value` is finite and within `min..=max`.
pub fn in_range(
    field: &'static str,
    value: f64,
    min: f64,
    max: f64,
) -> Result<(), ValidationError> {
    finite(field, &[value])?;
    if (min..=max).contains(&value) {
        Ok(())
    } else {
        Err(ValidationError {
            field,
            problem: Problem::OutOfRange { value, min, max },
        })
    }
}

/// Fails with `field` if `len` exceeds `max`.
pub fn max_len(field: &'static str, len: usize, max: usize) -> Result<(), ValidationError> {
    if len <= max {
        Ok(())
    } else {
        Err(ValidationError {
            field,
            problem: Problem::TooLong { len, max },
        })
    }
}

/// Fails with `field` if the text is longer than [`MAX_TEXT_LEN`] bytes.
pub fn text(field: &'static str, value: &str) -> Result<(), ValidationError> {
    max_len(field, value.len(), MAX_TEXT_LEN)
}

/// Shortens `text` to at most [`MAX_TEXT_LEN`] bytes on a character boundary, so free-form
/// reasons always fit a message.
pub fn truncate_text(text: &str) -> String {
    let mut end = text.len().min(MAX_TEXT_LEN);
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    text.get(..end).unwrap_or_default().to_owned()
}

/// Fails with `field` unless the pose is finite with a unit quaternion.
pub fn pose(field: &'static str, pose: &Pose) -> Result<(), ValidationError> {
    finite(field, &pose.translation_m)?;
    finite(field, &pose.rotation_xyzw)?;
    let norm = pose.rotation_xyzw.iter().map(|c| c * c).sum::<f64>().sqrt();
    if (norm - 1.0).abs() <= 1e-6 {
        Ok(())
    } else {
        Err(ValidationError {
            field,
            problem: Problem::NotUnitQuaternion { norm },
        })
    }
}

impl Validate for Pose {
    fn validate(&self) -> Result<(), ValidationError> {
        pose("pose", self)
    }
}
