//! Google's Draco point-cloud coder, compiled from vendored sources with the `cc` crate,
//! behind a small C shim (cpp/teleecho_draco.h) and this safe API.
//!
//! * [`encode`] turns positions (f32 x3) and optional RGB colours (u8 x3) into a plain Draco
//!   point-cloud bitstream with the given quantisation bits, speeds and coder;
//! * [`PointCloud::decode`] parses a bitstream, describes its attributes
//!   ([`PointCloud::attributes`]) and copies any of them out ([`PointCloud::read`]).
//!
//! The Draco sources are version 1.5.7, unmodified (vendor/README.md says where they come
//! from), so streams are bit-for-bit those of Draco 1.5.7 with the same settings.
//!
//! # Failures
//!
//! Every error is a [`DracoError`]: the shim catches all C++ exceptions (including
//! `std::bad_alloc`) and checks attribute reads against Draco's buffers, so no input makes
//! this crate unwind into Rust or read out of bounds. Draco itself still trusts a stream's
//! announced sizes when it allocates: callers that decode untrusted bytes should bound the
//! point count first (teleecho-cloud reads the header in Rust before calling in).

mod ffi;

use thiserror::Error;

/// Draco's attribute type of positions (`GeometryAttribute::POSITION`).
pub const ATTRIBUTE_POSITION: i32 = 0;
/// Draco's attribute type of normals (`GeometryAttribute::NORMAL`).
pub const ATTRIBUTE_NORMAL: i32 = 1;
/// Draco's attribute type of colours (`GeometryAttribute::COLOR`).
pub const ATTRIBUTE_COLOR: i32 = 2;
/// Draco's data type id of `uint8` (`DT_UINT8`).
pub const DT_UINT8: i32 = 2;
/// Draco's data type id of `float32` (`DT_FLOAT32`).
pub const DT_FLOAT32: i32 = 9;
/// Most quantisation bits Draco accepts for an attribute.
pub const MAX_QUANTIZATION_BITS: u32 = 30;
/// Draco's largest encode or decode speed.
pub const MAX_SPEED: u8 = 10;

/// Why Draco could not encode or decode.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[non_exhaustive]
pub enum DracoError {
    /// An argument was out of range (empty cloud, colour count, bits, speeds, attribute).
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    /// Draco's encoder or decoder returned an error status, with Draco's message.
    #[error("{0}")]
    Draco(String),
    /// Draco (or the copy out of a decoded cloud) ran out of memory.
    #[error("out of memory")]
    OutOfMemory,
    /// Draco threw a C++ exception other than `std::bad_alloc`.
    #[error("C++ exception: {0}")]
    Exception(String),
    /// [`PointCloud::read`] asked for a type or component count the attribute does not
    /// have, or Draco's buffer for it is not what it describes.
    #[error(
        "attribute {attribute} is {num_components} x data type {data_type}, not what was asked"
    )]
    AttributeMismatch {
        /// The attribute's id.
        attribute: usize,
        /// Its Draco data type id.
        data_type: i32,
        /// Its component count.
        num_components: i32,
    },
}

impl From<ffi::RawError> for DracoError {
    fn from(e: ffi::RawError) -> Self {
        match e.code {
            ffi::STATUS_ERROR => DracoError::Draco(e.message),
            ffi::INVALID_ARGUMENT => DracoError::InvalidArgument(e.message),
            ffi::OUT_OF_MEMORY => DracoError::OutOfMemory,
            ffi::EXCEPTION => DracoError::Exception(e.message),
            code => DracoError::Exception(format!("status {code}: {}", e.message)),
        }
    }
}

/// Which point-cloud coder [`encode`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Draco's sequential coder: decoded points come back in input order.
    Sequential,
    /// Draco's kd-tree coder: smaller for unordered clouds; decoded order is the tree's.
    KdTree,
}

/// Settings for [`encode`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EncodeOptions {
    /// Position quantisation bits, 1..=[`MAX_QUANTIZATION_BITS`].
    pub quantization_bits: u32,
    /// Encode speed 0..=[`MAX_SPEED`] (lower is smaller and slower).
    pub encode_speed: u8,
    /// Decode speed 0..=[`MAX_SPEED`].
    pub decode_speed: u8,
    /// The coder; `None` lets Draco choose from the encode speed (10 sequential, else
    /// kd-tree), as Draco's own tools do.
    pub method: Option<Method>,
}

impl EncodeOptions {
    fn to_raw(self) -> Result<ffi::RawEncodeOptions, DracoError> {
        if !(1..=MAX_QUANTIZATION_BITS).contains(&self.quantization_bits) {
            return Err(DracoError::InvalidArgument(format!(
                "quantisation bits must be 1..={MAX_QUANTIZATION_BITS}, got {}",
                self.quantization_bits
            )));
        }
        if self.encode_speed > MAX_SPEED || self.decode_speed > MAX_SPEED {
            return Err(DracoError::InvalidArgument(format!(
                "speeds must be 0..={MAX_SPEED}, got {}/{}",
                self.encode_speed, self.decode_speed
            )));
        }
        Ok(ffi::RawEncodeOptions {
            // 1..=30, checked above.
            quantization_bits: self.quantization_bits as i32,
            encode_speed: i32::from(self.encode_speed),
            decode_speed: i32::from(self.decode_speed),
            method: match self.method {
                None => -1,
                Some(Method::Sequential) => 0,
                Some(Method::KdTree) => 1,
            },
        })
    }
}

/// Encodes `positions` (and `colours`, one per point, when given) as a Draco point-cloud
/// bitstream: attribute 0 is the float32 x3 positions quantised to
/// `options.quantization_bits`, attribute 1 (if any) the uint8 x3 colours. No metadata, no
/// deduplication.
pub fn encode(
    positions: &[[f32; 3]],
    colours: Option<&[[u8; 3]]>,
    options: &EncodeOptions,
) -> Result<Vec<u8>, DracoError> {
    let raw = options.to_raw()?;
    if positions.is_empty() {
        return Err(DracoError::InvalidArgument("empty cloud".into()));
    }
    if i32::try_from(positions.len()).is_err() {
        return Err(DracoError::InvalidArgument(format!(
            "{} points, Draco counts in int32",
            positions.len()
        )));
    }
    if let Some(colours) = colours
        && colours.len() != positions.len()
    {
        return Err(DracoError::InvalidArgument(format!(
            "{} colours for {} points",
            colours.len(),
            positions.len()
        )));
    }
    Ok(ffi::encode(positions, colours, &raw)?)
}

/// One attribute of a decoded cloud, as Draco describes it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AttributeInfo {
    /// Draco attribute type ([`ATTRIBUTE_POSITION`], [`ATTRIBUTE_COLOR`], ...).
    pub attribute_type: i32,
    /// Draco data type id ([`DT_FLOAT32`], [`DT_UINT8`], ...).
    pub data_type: i32,
    /// Components per value.
    pub num_components: i32,
    /// The attribute's unique id from the stream.
    pub unique_id: u32,
    /// Bytes per value in Draco's buffer.
    pub byte_stride: i64,
}

mod sealed {
    pub trait Sealed {}
    impl Sealed for u8 {}
    impl Sealed for f32 {}
}

/// A component type [`PointCloud::read`] can copy out: `u8` or `f32`.
pub trait Component: sealed::Sealed + Copy + Default {
    /// Draco's data type id for it.
    const DATA_TYPE: i32;
}

impl Component for u8 {
    const DATA_TYPE: i32 = DT_UINT8;
}

impl Component for f32 {
    const DATA_TYPE: i32 = DT_FLOAT32;
}

/// A decoded Draco point cloud (held by Draco's C++ until dropped).
#[derive(Debug)]
pub struct PointCloud {
    cloud: ffi::Cloud,
    attributes: Vec<AttributeInfo>,
}

impl PointCloud {
    /// Decodes a Draco point-cloud bitstream (any Draco 2.x point cloud). A mesh stream, a
    /// corrupt one or an unsupported feature is [`DracoError::Draco`].
    pub fn decode(bytes: &[u8]) -> Result<Self, DracoError> {
        let cloud = ffi::Cloud::decode(bytes)?;
        let count = cloud.num_attributes().max(0);
        let attributes = (0..count)
            .map(|id| {
                cloud
                    .attribute(id)
                    .map(|a| AttributeInfo {
                        attribute_type: a.attribute_type,
                        data_type: a.data_type,
                        num_components: a.num_components,
                        unique_id: a.unique_id,
                        byte_stride: a.byte_stride,
                    })
                    .ok_or_else(|| DracoError::Draco(format!("attribute {id} is missing")))
            })
            .collect::<Result<_, _>>()?;
        Ok(PointCloud { cloud, attributes })
    }

    /// Points in the cloud.
    pub fn num_points(&self) -> u32 {
        self.cloud.num_points()
    }

    /// The attributes, indexed by Draco's attribute id.
    pub fn attributes(&self) -> &[AttributeInfo] {
        &self.attributes
    }

    /// The value of attribute `attribute` for every point, in point order, as `N`
    /// components of `T`. The attribute must be exactly `N` x `T`
    /// ([`DracoError::AttributeMismatch`] otherwise).
    pub fn read<T: Component, const N: usize>(
        &self,
        attribute: usize,
    ) -> Result<Vec<[T; N]>, DracoError> {
        let info = self.attributes.get(attribute).ok_or_else(|| {
            DracoError::InvalidArgument(format!(
                "attribute {attribute} of {}",
                self.attributes.len()
            ))
        })?;
        let mismatch = DracoError::AttributeMismatch {
            attribute,
            data_type: info.data_type,
            num_components: info.num_components,
        };
        let Ok(components) = i32::try_from(N) else {
            return Err(mismatch);
        };
        if info.data_type != T::DATA_TYPE || info.num_components != components {
            return Err(mismatch);
        }
        let n = self.num_points() as usize;
        let mut values: Vec<[T; N]> = Vec::new();
        values
            .try_reserve_exact(n)
            .map_err(|_| DracoError::OutOfMemory)?;
        values.resize(n, [T::default(); N]);
        // The index fits: it came from the attribute count, an i32.
        self.cloud
            .copy_attribute(
                attribute as i32,
                T::DATA_TYPE,
                components,
                ffi::as_bytes_mut(&mut values),
            )
            .map_err(|_| mismatch)?;
        Ok(values)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;

    fn options(speed: u8, method: Option<Method>) -> EncodeOptions {
        EncodeOptions {
            quantization_bits: 11,
            encode_speed: speed,
            decode_speed: speed,
            method,
        }
    }

    fn line(n: usize) -> (Vec<[f32; 3]>, Vec<[u8; 3]>) {
        let points = (0..n)
            .map(|i| [i as f32 * 0.01, (i % 7) as f32 * 0.02, 0.5])
            .collect();
        let colours = (0..n).map(|i| [i as u8, 255 - i as u8, 7]).collect();
        (points, colours)
    }

    #[test]
    fn sequential_round_trip_keeps_order_and_colours() {
        let (points, colours) = line(200);
        let bytes = encode(&points, Some(&colours), &options(10, None)).unwrap();
        assert_eq!(&bytes[..5], b"DRACO");
        let cloud = PointCloud::decode(&bytes).unwrap();
        assert_eq!(cloud.num_points(), 200);
        let attributes = cloud.attributes();
        assert_eq!(attributes.len(), 2);
        assert_eq!(attributes[0].attribute_type, ATTRIBUTE_POSITION);
        assert_eq!(attributes[1].attribute_type, ATTRIBUTE_COLOR);
        let decoded = cloud.read::<f32, 3>(0).unwrap();
        let step = 1.99 / 2047.0;
        for (a, b) in points.iter().zip(&decoded) {
            for axis in 0..3 {
                assert!(
                    (a[axis] - b[axis]).abs() <= step * 0.5 + 1e-6,
                    "{a:?} {b:?}"
                );
            }
        }
        assert_eq!(cloud.read::<u8, 3>(1).unwrap(), colours);
    }

    #[test]
    fn the_method_can_be_forced() {
        let (points, _) = line(100);
        // Byte 8 of the header is the method: 0 sequential, 1 kd-tree.
        let kd = encode(&points, None, &options(10, Some(Method::KdTree))).unwrap();
        assert_eq!(kd[8], 1);
        let sequential = encode(&points, None, &options(5, Some(Method::Sequential))).unwrap();
        assert_eq!(sequential[8], 0);
        assert_eq!(encode(&points, None, &options(5, None)).unwrap()[8], 1);
        assert_eq!(PointCloud::decode(&kd).unwrap().num_points(), 100);
    }

    #[test]
    fn bad_arguments_are_errors() {
        let (points, colours) = line(10);
        assert!(matches!(
            encode(&[], None, &options(10, None)),
            Err(DracoError::InvalidArgument(_))
        ));
        assert!(matches!(
            encode(&points, Some(&colours[..9]), &options(10, None)),
            Err(DracoError::InvalidArgument(_))
        ));
        let mut bad = options(10, None);
        bad.quantization_bits = 31;
        assert!(encode(&points, None, &bad).is_err());
        bad.quantization_bits = 0;
        assert!(encode(&points, None, &bad).is_err());
        assert!(encode(&points, None, &options(11, None)).is_err());
    }

    #[test]
    fn reads_must_match_the_attribute() {
        let (points, colours) = line(10);
        let bytes = encode(&points, Some(&colours), &options(10, None)).unwrap();
        let cloud = PointCloud::decode(&bytes).unwrap();
        assert!(matches!(
            cloud.read::<u8, 3>(0),
            Err(DracoError::AttributeMismatch { attribute: 0, .. })
        ));
        assert!(cloud.read::<f32, 2>(0).is_err());
        assert!(cloud.read::<u8, 4>(1).is_err());
        assert!(matches!(
            cloud.read::<f32, 3>(2),
            Err(DracoError::InvalidArgument(_))
        ));
    }

    #[test]
    fn garbage_is_an_error_not_a_crash() {
        assert!(matches!(PointCloud::decode(b""), Err(DracoError::Draco(_))));
        assert!(PointCloud::decode(b"DRACO\x02\x02\x00\x00\x00\x00").is_err());
        let (points, _) = line(50);
        let bytes = encode(&points, None, &options(10, None)).unwrap();
        for len in 0..bytes.len() {
            let _ = PointCloud::decode(&bytes[..len]);
        }
    }
}
