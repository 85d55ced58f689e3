//! Codec parameters and the derivation of quantisation bits from a precision.

use crate::error::CodecError;

/// Smallest quantisation bit count Draco accepts.
pub const MIN_QUANTISATION_BITS: u32 = 1;
/// Largest quantisation bit count Draco accepts (`AttributeQuantizationTransform`).
pub const MAX_QUANTISATION_BITS: u32 = 30;
/// Most points one cloud may hold, on encode and (by default) on decode. Draco counts points
/// in `int32`; this is far below that and far above a fused multi-camera frame.
pub const MAX_POINTS: usize = 8_000_000;
/// The encode speed that selects Draco's sequential, order-preserving coder.
pub const SEQUENTIAL_SPEED: u8 = 10;
/// Draco's largest speed setting.
const MAX_SPEED: u8 = 10;

/// How to encode a cloud.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DracoParams {
    /// The quantisation step we must not exceed, in metres (default 1 mm). Each decoded
    /// coordinate is within half a step of the original.
    pub precision_m: f64,
    /// Draco encode speed 0..=10. 10 selects the sequential coder, which keeps point order;
    /// 0..=9 select the kd-tree coder (lower is smaller and slower), which reorders points.
    pub encode_speed: u8,
    /// Draco decode speed 0..=10 (lets the encoder pick cheaper prediction schemes).
    pub decode_speed: u8,
    /// Encode the per-point colours. With `false`, colours passed to [`crate::encode`] are
    /// ignored; with `true` they are required.
    pub colour: bool,
    /// Use exactly this many quantisation bits instead of deriving them from `precision_m`
    /// (for the settings sweep). The precision is then not enforced.
    pub bits_override: Option<u32>,
}

impl Default for DracoParams {
    /// 1 mm, sequential (order-preserving) coder, colours on.
    fn default() -> Self {
        Self {
            precision_m: 0.001,
            encode_speed: SEQUENTIAL_SPEED,
            decode_speed: SEQUENTIAL_SPEED,
            colour: true,
            bits_override: None,
        }
    }
}

impl DracoParams {
    /// Checks every field's range.
    pub fn validate(&self) -> Result<(), CodecError> {
        if !(self.precision_m.is_finite() && self.precision_m > 0.0) {
            return Err(CodecError::InvalidPrecision {
                precision_m: self.precision_m,
            });
        }
        for (which, speed) in [("encode", self.encode_speed), ("decode", self.decode_speed)] {
            if speed > MAX_SPEED {
                return Err(CodecError::InvalidSpeed { which, speed });
            }
        }
        if let Some(bits) = self.bits_override {
            check_bits(bits)?;
        }
        Ok(())
    }

    /// True when these parameters keep point order on decode (the sequential coder).
    pub fn preserves_order(&self) -> bool {
        self.encode_speed == SEQUENTIAL_SPEED
    }

    /// The quantisation bits to use for a cloud whose bounding cube has side `extent_m`.
    pub fn bits_for_extent(&self, extent_m: f64) -> Result<u32, CodecError> {
        self.validate()?;
        match self.bits_override {
            Some(bits) => Ok(bits),
            None => quantisation_bits_for(extent_m, self.precision_m),
        }
    }
}

fn check_bits(bits: u32) -> Result<(), CodecError> {
    if (MIN_QUANTISATION_BITS..=MAX_QUANTISATION_BITS).contains(&bits) {
        Ok(())
    } else {
        Err(CodecError::InvalidBits {
            bits,
            min: MIN_QUANTISATION_BITS,
            max: MAX_QUANTISATION_BITS,
        })
    }
}

/// Largest side of the axis-aligned bounding cube of `points_m`, computed the way Draco does
/// (per-axis `max - min` in `f32`). Returns 0 for an empty cloud; non-finite input gives a
/// non-finite result.
pub fn cube_extent_m(points_m: &[[f32; 3]]) -> f64 {
    let Some(first) = points_m.first() else {
        return 0.0;
    };
    let mut min = *first;
    let mut max = *first;
    for p in points_m {
        for axis in 0..3 {
            min[axis] = min[axis].min(p[axis]);
            max[axis] = max[axis].max(p[axis]);
        }
    }
    (0..3)
        .map(|axis| f64::from(max[axis] - min[axis]))
        .fold(0.0, f64::max)
}

/// The side Draco actually quantises over: it replaces a zero range (all points equal)
/// with 1.
fn draco_range(extent_m: f64) -> f64 {
    if extent_m == 0.0 { 1.0 } else { extent_m }
}

/// The quantisation step Draco uses for a cube of side `extent_m` at `bits`.
pub fn step_for_bits(extent_m: f64, bits: u32) -> f64 {
    let steps = (1u64 << bits.min(63)) - 1;
    draco_range(extent_m) / steps as f64
}

/// The smallest bit count whose step `extent / (2^bits - 1)` is at most `precision_m`.
///
/// An extent of 0 (one distinct point) is treated as 1 m, as Draco does.
pub fn quantisation_bits_for(extent_m: f64, precision_m: f64) -> Result<u32, CodecError> {
    if !(precision_m.is_finite() && precision_m > 0.0) {
        return Err(CodecError::InvalidPrecision { precision_m });
    }
    let unreachable = CodecError::PrecisionUnreachable {
        extent_m,
        precision_m,
        max_bits: MAX_QUANTISATION_BITS,
    };
    if !(extent_m.is_finite() && extent_m >= 0.0) {
        return Err(unreachable);
    }
    (MIN_QUANTISATION_BITS..=MAX_QUANTISATION_BITS)
        .find(|&bits| step_for_bits(extent_m, bits) <= precision_m)
        .ok_or(unreachable)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bits_are_smallest_meeting_precision() {
        // 2 m cube at 1 mm: 2/2047 = 0.977 mm (11 bits), 2/1023 = 1.955 mm (10 bits).
        assert_eq!(quantisation_bits_for(2.0, 0.001).unwrap(), 11);
        // Exactly on the boundary: 1023 mm at 1 mm needs 10 bits.
        assert_eq!(quantisation_bits_for(1.023, 0.001).unwrap(), 10);
        assert_eq!(quantisation_bits_for(1.024, 0.001).unwrap(), 11);
        // A single distinct point: range 1 m, 1 mm -> 10 bits (1/1023).
        assert_eq!(quantisation_bits_for(0.0, 0.001).unwrap(), 10);
        assert_eq!(quantisation_bits_for(0.5, 1.0).unwrap(), 1);
    }

    #[test]
    fn unreachable_and_invalid_precision() {
        assert!(matches!(
            quantisation_bits_for(1000.0, 1e-9),
            Err(CodecError::PrecisionUnreachable { .. })
        ));
        assert!(matches!(
            quantisation_bits_for(1.0, 0.0),
            Err(CodecError::InvalidPrecision { .. })
        ));
        assert!(matches!(
            quantisation_bits_for(f64::NAN, 0.001),
            Err(CodecError::PrecisionUnreachable { .. })
        ));
    }

    #[test]
    fn validate_ranges() {
        assert!(DracoParams::default().validate().is_ok());
        let bad_speed = DracoParams {
            encode_speed: 11,
            ..DracoParams::default()
        };
        assert!(matches!(
            bad_speed.validate(),
            Err(CodecError::InvalidSpeed {
                which: "encode",
                ..
            })
        ));
        let bad_bits = DracoParams {
            bits_override: Some(31),
            ..DracoParams::default()
        };
        assert!(matches!(
            bad_bits.validate(),
            Err(CodecError::InvalidBits { .. })
        ));
        let bad_precision = DracoParams {
            precision_m: f64::INFINITY,
            ..DracoParams::default()
        };
        assert!(bad_precision.validate().is_err());
    }

    #[test]
    fn extent_is_largest_axis() {
        let pts = [[0.0, 0.0, 0.0], [1.0, -2.0, 0.5], [0.5, 1.0, 0.25]];
        assert_eq!(cube_extent_m(&pts), 3.0);
        assert_eq!(cube_extent_m(&[]), 0.0);
    }
}
