//! Encoding to and decoding from Draco point-cloud bitstreams through teleecho-draco (Draco
//! 1.5.7 compiled from vendored sources).
//!
//! The encoder writes a plain Draco bitstream (no metadata) that any Draco decoder reads:
//! one float32 x3 POSITION attribute quantised to the derived bits and, optionally, one
//! uint8 x3 COLOR attribute.
//!
//! # Hostile input
//!
//! Before any byte reaches Draco's C++, [`decode`] caps the payload size, reads the header
//! and attribute descriptors in Rust ([`crate::parse_stream_info`]) and refuses bad magic,
//! meshes, unknown versions or methods, metadata, point counts over the limit, duplicate
//! attribute ids and attribute layouts we could not copy out safely. After Draco decodes,
//! the cloud's point count and every attribute's type, data type, component count and
//! unique id are cross-checked against the descriptors before any value is read, and
//! teleecho-draco checks each read against Draco's buffers.
//!
//! Measured on Draco 1.5.7 (through DracoPy, which turns C++ exceptions into Python ones):
//! 40,000 random corruptions, every truncation and random payloads behind valid headers
//! gave decode errors or (for most corruptions of the payload) a different but well-formed
//! cloud, never a crash. The one failure mode was a corrupted header point count (e.g.
//! 2^31 - 1): Draco then throws `std::bad_alloc`. teleecho-draco's shim turns that into an
//! error too, but only after Draco has tried to allocate, so the point-count cap still
//! refuses such streams before Draco runs. Draco has no checksum, so a flipped payload bit
//! usually decodes to slightly different points: integrity is the transport's job.

use teleecho_draco::{EncodeOptions, PointCloud};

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

    // `bits` and the speeds are validated small integers; Draco picks the coder from the
    // encode speed (10 sequential, else kd-tree), as it always has for our streams.
    let options = EncodeOptions {
        quantization_bits: bits,
        encode_speed: params.encode_speed,
        decode_speed: params.decode_speed,
        method: None,
    };
    let bytes = teleecho_draco::encode(points_m, colours, &options)
        .map_err(|e| CodecError::Encoder(e.to_string()))?;
    Ok(EncodedCloud {
        bytes,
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

    let cloud = PointCloud::decode(bytes).map_err(|e| CodecError::Decoder(e.to_string()))?;
    check_consistent(&cloud, &info, &layout)?;

    let points_m = cloud
        .read::<f32, 3>(layout.position)
        .map_err(|e| CodecError::Decoder(e.to_string()))?;
    if let Some(index) = points_m
        .iter()
        .position(|p| !p.iter().all(|c| c.is_finite()))
    {
        return Err(CodecError::NonFinitePoint { index });
    }
    let colours = match layout.colour {
        None => None,
        Some((id, 3)) => Some(
            cloud
                .read::<u8, 3>(id)
                .map_err(|e| CodecError::Decoder(e.to_string()))?,
        ),
        Some((id, _)) => Some(
            cloud
                .read::<u8, 4>(id)
                .map_err(|e| CodecError::Decoder(e.to_string()))?
                .into_iter()
                .map(|[r, g, b, _]| [r, g, b])
                .collect(),
        ),
    };
    Ok(DecodedCloud {
        points_m,
        colours,
        method: info.method,
    })
}

/// Which attributes to read, by Draco attribute id (their index in the stream).
struct Layout {
    position: usize,
    colour: Option<(usize, u8)>,
}

impl Layout {
    fn from_info(info: &StreamInfo) -> Result<Self, CodecError> {
        let positions = info.ids_of_type(ATTR_POSITION);
        let &[position] = positions.as_slice() else {
            return Err(CodecError::PositionCount {
                count: positions.len(),
            });
        };
        let p = info.attributes[position];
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
            .enumerate()
            .find(|(_, a)| {
                a.attribute_type == ATTR_COLOR
                    && a.data_type == DT_UINT8
                    && matches!(a.num_components, 3 | 4)
            })
            .map(|(id, a)| (id, a.num_components));
        Ok(Self { position, colour })
    }
}

/// Checks that Draco's decoded cloud is the one the descriptors describe (point count, and
/// each attribute's type, data type, component count and unique id, in order), so that the
/// reads above take the attributes of the layout we checked.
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
    let decoded = cloud.attributes();
    if decoded.len() != info.attributes.len() {
        return Err(CodecError::Inconsistent {
            reason: "attribute count",
        });
    }
    for (d, a) in decoded.iter().zip(&info.attributes) {
        if d.unique_id != a.unique_id {
            return Err(CodecError::Inconsistent {
                reason: "attribute unique ids",
            });
        }
        if d.attribute_type != i32::from(a.attribute_type)
            || d.data_type != i32::from(a.data_type)
            || d.num_components != i32::from(a.num_components)
        {
            return Err(CodecError::Inconsistent {
                reason: "attribute layout",
            });
        }
    }
    let positions = decoded
        .iter()
        .filter(|d| d.attribute_type == teleecho_draco::ATTRIBUTE_POSITION)
        .count();
    if positions != 1
        || decoded.get(layout.position).map(|d| d.attribute_type)
            != Some(teleecho_draco::ATTRIBUTE_POSITION)
    {
        return Err(CodecError::Inconsistent {
            reason: "position attribute",
        });
    }
    Ok(())
}
