//! Encoding to and decoding from Draco point-cloud bitstreams through draco-rs.
//!
//! The encoder writes a plain Draco bitstream (no metadata) that any Draco decoder reads:
//! one float32 x3 POSITION attribute quantised to the derived bits and, optionally, one
//! uint8 x3 COLOR attribute.
//!
//! # Hostile input
//!
//! Draco's C++ decoder has no Rust-side safety net: a crash there aborts the process. Before
//! any byte reaches it, [`decode`] caps the payload size, reads the header and attribute
//! descriptors in Rust ([`crate::parse_stream_info`]) and refuses bad magic, meshes, unknown
//! versions or methods, metadata, point counts over the limit, duplicate attribute ids and
//! attribute layouts we could not copy out safely. After Draco decodes, the cloud's point
//! and attribute counts and attribute ids are cross-checked against the descriptors before
//! any value is read (draco-rs looks attributes up by a unique id taken from the stream and
//! copies as many bytes as the attribute holds: an unchecked stream could make it read a
//! missing attribute or overrun our buffer).
//!
//! Measured on Draco 1.5.7 (through DracoPy, which turns C++ exceptions into Python ones):
//! 40,000 random corruptions, every truncation and random payloads behind valid headers
//! gave decode errors or (for most corruptions of the payload) a different but well-formed
//! cloud, never a crash. The one failure mode was a corrupted header point count (e.g.
//! 2^31 - 1): Draco then throws `std::bad_alloc`, which across draco-rs's FFI would
//! terminate the process; the point-count cap refuses those before Draco runs. Draco has
//! no checksum, so a flipped payload bit usually decodes to slightly different points:
//! integrity is the transport's job.

use draco_rs::pointcloud::{PointCloud, PointCloudBuilder};
use draco_rs::prelude::ffi::draco::{DataType, GeometryAttribute_Type};
use draco_rs::prelude::{AttrId, Decoder, DecoderBuffer, Encoder, GetDracoInner};

use crate::bitstream::{
    ATTR_COLOR, ATTR_POSITION, DT_FLOAT32, DT_UINT8, EncodingMethod, StreamInfo, parse_stream_info,
};
use crate::error::CodecError;
use crate::params::{DracoParams, MAX_POINTS, cube_extent_m, step_for_bits};

/// A cloud encoded as a Draco bitstream, with what a receiver needs to know about it.
#[derive(Debug, Clone, PartialEq)]
pub struct EncodedCloud {
    /// The Draco bitstream.
    pub bytes: Vec<u8>,
    /// Position quantisation bits used.
    pub quantisation_bits: u32,
    /// Quantisation step in metres (`extent / (2^bits - 1)`); decoded coordinates are within
    /// half of it.
    pub step_m: f64,
    /// Points encoded.
    pub point_count: usize,
    /// Whether the stream carries colours.
    pub has_colour: bool,
    /// Encode speed used.
    pub encode_speed: u8,
    /// Decode speed used.
    pub decode_speed: u8,
    /// Whether decoding returns the points in input order (sequential coder).
    pub order_preserved: bool,
}

/// A decoded cloud.
#[derive(Debug, Clone, PartialEq)]
pub struct DecodedCloud {
    /// Positions in metres, in the frame they were encoded in.
    pub points_m: Vec<[f32; 3]>,
    /// One RGB colour per point if the stream has a uint8 colour attribute (an alpha
    /// channel, as DracoPy may write, is dropped).
    pub colours: Option<Vec<[u8; 3]>>,
    /// The coder that wrote the stream: [`EncodingMethod::Sequential`] keeps input order.
    pub method: EncodingMethod,
}

/// Bounds applied by [`decode_with_limits`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DecodeLimits {
    /// Largest payload accepted, in bytes.
    pub max_bytes: usize,
    /// Largest point count accepted.
    pub max_points: usize,
}

impl Default for DecodeLimits {
    /// 64 MiB and [`MAX_POINTS`].
    fn default() -> Self {
        Self {
            max_bytes: 64 << 20,
            max_points: MAX_POINTS,
        }
    }
}

/// Encodes `points_m` (and `colours`, one per point, when `params.colour`) as a Draco
/// point-cloud bitstream.
///
/// Quantisation bits come from `params` and the cloud's bounding cube
/// ([`DracoParams::bits_for_extent`]). Refuses empty clouds ([`CodecError::EmptyCloud`]),
/// more than [`MAX_POINTS`] points and NaN or infinite coordinates. Point order on decode:
/// kept at encode speed 10, not kept at 0..=9 (see the crate docs).
pub fn encode(
    points_m: &[[f32; 3]],
    colours: Option<&[[u8; 3]]>,
    params: &DracoParams,
) -> Result<EncodedCloud, CodecError> {
    params.validate()?;
    let colours = if params.colour {
        let colours = colours.ok_or(CodecError::MissingColours)?;
        if colours.len() != points_m.len() {
            return Err(CodecError::ColourCountMismatch {
                points: points_m.len(),
                colours: colours.len(),
            });
        }
        Some(colours)
    } else {
        None
    };
    if points_m.is_empty() {
        return Err(CodecError::EmptyCloud);
    }
    if points_m.len() > MAX_POINTS {
        return Err(CodecError::TooManyPoints {
            count: points_m.len() as u64,
            max: MAX_POINTS as u64,
        });
    }
    if let Some(index) = points_m
        .iter()
        .position(|p| !p.iter().all(|c| c.is_finite()))
    {
        return Err(CodecError::NonFinitePoint { index });
    }
    let extent_m = cube_extent_m(points_m);
    let bits = params.bits_for_extent(extent_m)?;

    // MAX_POINTS < u32::MAX, checked above.
    let count = points_m.len() as u32;
    let mut builder = PointCloudBuilder::new(count);
    let position_id =
        builder.add_attribute(GeometryAttribute_Type::POSITION, 3, DataType::DT_FLOAT32);
    // Each value handed to the builder is exactly the attribute's size: 3 x f32, 3 x u8.
    for (i, p) in (0..count).zip(points_m) {
        builder.add_point(position_id, i, &p[..]);
    }
    if let Some(colours) = colours {
        let colour_id = builder.add_attribute(GeometryAttribute_Type::COLOR, 3, DataType::DT_UINT8);
        for (i, c) in (0..count).zip(colours) {
            builder.add_point(colour_id, i, &c[..]);
        }
    }
    // No deduplication: the point count and (at speed 10) the order are the caller's.
    let cloud = builder.build(false);

    // `bits` and the speeds are validated small integers.
    let mut encoder = Encoder::new()
        .set_speed_options(
            i32::from(params.encode_speed),
            i32::from(params.decode_speed),
        )
        .set_attribute_quantization(GeometryAttribute_Type::POSITION, bits as i32);
    let buffer = cloud
        .to_buffer(&mut encoder)
        .map_err(|status| CodecError::Encoder(status.to_string()))?;
    Ok(EncodedCloud {
        bytes: buffer.as_slice().to_vec(),
        quantisation_bits: bits,
        step_m: step_for_bits(extent_m, bits),
        point_count: points_m.len(),
        has_colour: colours.is_some(),
        encode_speed: params.encode_speed,
        decode_speed: params.decode_speed,
        order_preserved: params.preserves_order(),
    })
}

/// Decodes a Draco point-cloud bitstream with the default [`DecodeLimits`].
///
/// Any Draco 2.x point cloud with one float32 x3 position attribute is accepted (other
/// attributes besides a uint8 x3 or x4 colour are ignored). Corrupt or hostile input gives
/// an error (see the module docs for what is checked before Draco's C++ sees the bytes).
pub fn decode(bytes: &[u8]) -> Result<DecodedCloud, CodecError> {
    decode_with_limits(bytes, &DecodeLimits::default())
}

/// [`decode`] with explicit size and point-count limits.
pub fn decode_with_limits(bytes: &[u8], limits: &DecodeLimits) -> Result<DecodedCloud, CodecError> {
    if bytes.len() > limits.max_bytes {
        return Err(CodecError::InputTooLarge {
            len: bytes.len(),
            max: limits.max_bytes,
        });
    }
    let info = parse_stream_info(bytes, limits.max_points)?;
    let layout = Layout::from_info(&info)?;

    let mut buffer = DecoderBuffer::from_buffer(bytes);
    let mut cloud = PointCloud::from_buffer(&mut Decoder::new(), &mut buffer)
        .map_err(|status| CodecError::Decoder(status.to_string()))?;
    check_consistent(&cloud, &info, &layout)?;

    let n = info.num_points;
    let mut points_m = Vec::with_capacity(n as usize);
    for i in 0..n {
        let mut p = [0f32; 3];
        cloud.get_point(layout.position, i, &mut p);
        if !p.iter().all(|c| c.is_finite()) {
            return Err(CodecError::NonFinitePoint { index: i as usize });
        }
        points_m.push(p);
    }
    let colours = layout.colour.map(|(id, components)| {
        let mut out = Vec::with_capacity(n as usize);
        for i in 0..n {
            let mut c = [0u8; 4];
            cloud.get_point(id, i, &mut c[..usize::from(components)]);
            out.push([c[0], c[1], c[2]]);
        }
        out
    });
    Ok(DecodedCloud {
        points_m,
        colours,
        method: info.method,
    })
}

/// Which attributes to read, by the unique ids draco-rs looks them up with.
struct Layout {
    position_index: usize,
    position: AttrId,
    colour: Option<(AttrId, u8)>,
}

impl Layout {
    fn from_info(info: &StreamInfo) -> Result<Self, CodecError> {
        let positions = info.ids_of_type(ATTR_POSITION);
        let &[position_index] = positions.as_slice() else {
            return Err(CodecError::PositionCount {
                count: positions.len(),
            });
        };
        let p = info.attributes[position_index];
        if p.data_type != DT_FLOAT32 || p.num_components != 3 {
            return Err(CodecError::UnsupportedAttribute {
                attribute: "position",
                data_type: p.data_type,
                num_components: p.num_components,
            });
        }
        // The first uint8 colour with 3 or 4 components; other colour layouts are ignored.
        let colour = info
            .attributes
            .iter()
            .find(|a| {
                a.attribute_type == ATTR_COLOR
                    && a.data_type == DT_UINT8
                    && matches!(a.num_components, 3 | 4)
            })
            .map(|a| (attr_id(a.unique_id), a.num_components));
        Ok(Self {
            position_index,
            position: attr_id(p.unique_id),
            colour,
        })
    }
}

/// draco-rs carries unique ids as `i32` and converts back with `as u32`: a bit-for-bit
/// round trip.
fn attr_id(unique_id: u32) -> AttrId {
    AttrId(unique_id as i32)
}

/// Checks that Draco's decoded cloud is the one the descriptors describe, so that every
/// `get_point` below reads an existing attribute of the layout we checked.
fn check_consistent(
    cloud: &PointCloud,
    info: &StreamInfo,
    layout: &Layout,
) -> Result<(), CodecError> {
    if cloud.num_points() != info.num_points {
        return Err(CodecError::Inconsistent {
            reason: "point count",
        });
    }
    let inner = cloud.get_inner();
    let num_attributes = usize::try_from(inner.num_attributes()).unwrap_or(usize::MAX);
    if num_attributes != info.attributes.len() {
        return Err(CodecError::Inconsistent {
            reason: "attribute count",
        });
    }
    for (index, a) in info.attributes.iter().enumerate() {
        let found = inner.GetAttributeIdByUniqueId(a.unique_id);
        if usize::try_from(found).ok() != Some(index) {
            return Err(CodecError::Inconsistent {
                reason: "attribute unique ids",
            });
        }
    }
    if cloud.num_named_attributes(GeometryAttribute_Type::POSITION) != 1
        || cloud
            .get_named_attribute_id(GeometryAttribute_Type::POSITION, 0)
            .map(|id| id.0 as usize)
            != Some(layout.position_index)
    {
        return Err(CodecError::Inconsistent {
            reason: "position attribute",
        });
    }
    Ok(())
}
