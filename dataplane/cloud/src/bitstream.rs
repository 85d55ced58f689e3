//! A Rust reader for the front of a Draco point-cloud bitstream: header, point count and
//! attribute descriptors. [`crate::decode`] runs it before handing bytes to Draco's C++ so
//! that bad magic, meshes, huge point counts and attribute layouts we cannot read safely are
//! refused without touching C++ at all.
//!
//! Layout (Draco bitstream 2.x, point cloud, all integers little-endian):
//!
//! ```text
//! "DRACO"          5 bytes magic
//! version_major    u8   (2)
//! version_minor    u8   (0..=3; Draco 1.5.7 writes 2.3)
//! geometry_type    u8   (0 = point cloud, 1 = mesh)
//! method           u8   (0 = sequential, 1 = kd-tree)
//! flags            u16  (0x8000 = metadata follows; we accept only 0)
//! num_points       i32
//! num_decoders     u8
//! per decoder:
//!   num_attributes varint (LEB128, at most 5 bytes)
//!   per attribute: type u8, data_type u8, num_components u8, normalized u8, unique_id varint
//!   sequential only: one decoder-kind u8 per attribute
//! ... attribute payloads (read by Draco only)
//! ```

use crate::error::CodecError;

const MAGIC: &[u8; 5] = b"DRACO";
const METHOD_SEQUENTIAL: u8 = 0;
const METHOD_KD_TREE: u8 = 1;
/// Draco's named attribute types: POSITION, NORMAL, COLOR, TEX_COORD, GENERIC.
const NAMED_ATTRIBUTE_TYPES: u8 = 5;
/// Draco's `DT_TYPES_COUNT` (`DT_INVALID` is 0).
const DATA_TYPES: u8 = 12;
/// More attributes than any sane point cloud has; bounds the work done here.
const MAX_ATTRIBUTES: usize = 32;

/// Draco attribute type id of positions.
pub(crate) const ATTR_POSITION: u8 = 0;
/// Draco attribute type id of colours.
pub(crate) const ATTR_COLOR: u8 = 2;
/// Draco data type id of `uint8`.
pub(crate) const DT_UINT8: u8 = 2;
/// Draco data type id of `float32`.
pub(crate) const DT_FLOAT32: u8 = 9;

/// Which Draco point-cloud coder wrote a stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EncodingMethod {
    /// Sequential coder (speed 10): decoded order equals input order.
    Sequential,
    /// Kd-tree coder (speeds 0..=9): decoded order is the tree's.
    KdTree,
}

/// One attribute as described in the stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AttributeDescriptor {
    /// Draco attribute type (0 position, 1 normal, 2 colour, 3 tex coord, 4 generic).
    pub attribute_type: u8,
    /// Draco data type id (2 uint8, 9 float32, ...).
    pub data_type: u8,
    /// Components per value.
    pub num_components: u8,
    /// Whether integer values are normalised.
    pub normalized: bool,
    /// The attribute's unique id, which Draco's API uses to look it up.
    pub unique_id: u32,
}

/// What [`parse_stream_info`] learnt from the front of a stream.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StreamInfo {
    /// Bitstream major version.
    pub version_major: u8,
    /// Bitstream minor version.
    pub version_minor: u8,
    /// The coder used.
    pub method: EncodingMethod,
    /// Points announced by the stream.
    pub num_points: u32,
    /// Attributes in the order Draco assigns their ids (0, 1, ...).
    pub attributes: Vec<AttributeDescriptor>,
}

impl StreamInfo {
    /// Ids (positions in [`Self::attributes`]) of the attributes of a given type.
    pub(crate) fn ids_of_type(&self, attribute_type: u8) -> Vec<usize> {
        self.attributes
            .iter()
            .enumerate()
            .filter(|(_, a)| a.attribute_type == attribute_type)
            .map(|(id, _)| id)
            .collect()
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize, section: &'static str) -> Result<&'a [u8], CodecError> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|&end| end <= self.bytes.len())
            .ok_or(CodecError::Truncated { section })?;
        let out = &self.bytes[self.pos..end];
        self.pos = end;
        Ok(out)
    }

    fn u8(&mut self, section: &'static str) -> Result<u8, CodecError> {
        Ok(self.take(1, section)?[0])
    }

    fn array<const N: usize>(&mut self, section: &'static str) -> Result<[u8; N], CodecError> {
        let mut out = [0u8; N];
        out.copy_from_slice(self.take(N, section)?);
        Ok(out)
    }

    /// Draco's unsigned varint for `u32`: LEB128, at most 5 bytes, high bits dropped as
    /// Draco's shifts drop them.
    fn varint_u32(&mut self, section: &'static str) -> Result<u32, CodecError> {
        let mut value: u64 = 0;
        for i in 0..5 {
            let byte = self.u8(section)?;
            value |= u64::from(byte & 0x7f) << (7 * i);
            if byte & 0x80 == 0 {
                return Ok((value & u64::from(u32::MAX)) as u32);
            }
        }
        Err(CodecError::MalformedAttributes {
            reason: "varint longer than 5 bytes",
        })
    }
}

/// Reads and checks the header, point count and attribute descriptors of a Draco
/// point-cloud bitstream, refusing anything [`crate::decode`] would not hand to Draco.
/// `max_points` bounds the announced point count.
pub fn parse_stream_info(bytes: &[u8], max_points: usize) -> Result<StreamInfo, CodecError> {
    let mut r = Reader { bytes, pos: 0 };
    let magic: [u8; 5] = r.array("magic").map_err(|_| CodecError::NotDraco)?;
    if &magic != MAGIC {
        return Err(CodecError::NotDraco);
    }
    let version_major = r.u8("header")?;
    let version_minor = r.u8("header")?;
    let geometry_type = r.u8("header")?;
    let method = r.u8("header")?;
    let flags = u16::from_le_bytes(r.array("header")?);
    if geometry_type != 0 {
        return Err(CodecError::NotPointCloud { geometry_type });
    }
    if version_major != 2 || version_minor > 3 {
        return Err(CodecError::UnsupportedVersion {
            major: version_major,
            minor: version_minor,
        });
    }
    let method = match method {
        METHOD_SEQUENTIAL => EncodingMethod::Sequential,
        METHOD_KD_TREE => EncodingMethod::KdTree,
        method => return Err(CodecError::UnsupportedMethod { method }),
    };
    if flags != 0 {
        return Err(CodecError::UnsupportedFlags { flags });
    }
    let num_points = i32::from_le_bytes(r.array("point count")?);
    let num_points = u32::try_from(num_points).map_err(|_| CodecError::MalformedAttributes {
        reason: "negative point count",
    })?;
    if num_points as usize > max_points {
        return Err(CodecError::TooManyPoints {
            count: u64::from(num_points),
            max: max_points as u64,
        });
    }
    let num_decoders = r.u8("attribute decoders")?;
    let mut attributes = Vec::new();
    for _ in 0..num_decoders {
        let count = r.varint_u32("attribute descriptors")? as usize;
        if count == 0 {
            return Err(CodecError::MalformedAttributes {
                reason: "attribute decoder with no attributes",
            });
        }
        if attributes.len() + count > MAX_ATTRIBUTES {
            return Err(CodecError::MalformedAttributes {
                reason: "too many attributes",
            });
        }
        for _ in 0..count {
            let [attribute_type, data_type, num_components, normalized] =
                r.array("attribute descriptors")?;
            if attribute_type >= NAMED_ATTRIBUTE_TYPES {
                return Err(CodecError::MalformedAttributes {
                    reason: "unknown attribute type",
                });
            }
            if data_type == 0 || data_type >= DATA_TYPES {
                return Err(CodecError::MalformedAttributes {
                    reason: "unknown data type",
                });
            }
            if num_components == 0 {
                return Err(CodecError::MalformedAttributes {
                    reason: "attribute with zero components",
                });
            }
            let unique_id = r.varint_u32("attribute descriptors")?;
            attributes.push(AttributeDescriptor {
                attribute_type,
                data_type,
                num_components,
                normalized: normalized > 0,
                unique_id,
            });
        }
        if method == EncodingMethod::Sequential {
            // One decoder-kind byte per attribute; Draco validates the values.
            r.take(count, "attribute descriptors")?;
        }
    }
    // Draco's attribute API looks attributes up by unique id and returns the first match:
    // duplicates would let a stream alias one attribute as another.
    for (i, a) in attributes.iter().enumerate() {
        if attributes[..i].iter().any(|b| b.unique_id == a.unique_id) {
            return Err(CodecError::MalformedAttributes {
                reason: "duplicate attribute unique id",
            });
        }
    }
    Ok(StreamInfo {
        version_major,
        version_minor,
        method,
        num_points,
        attributes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(method: u8) -> Vec<u8> {
        let mut b = b"DRACO".to_vec();
        b.extend_from_slice(&[2, 3, 0, method, 0, 0]);
        b
    }

    #[test]
    fn varint_matches_draco() {
        let mut r = Reader {
            bytes: &[
                0x96, 0x01, 0x7f, 0xff, 0xff, 0xff, 0xff, 0x0f, 0x80, 0x80, 0x80, 0x80, 0x80,
            ],
            pos: 0,
        };
        assert_eq!(r.varint_u32("t").unwrap(), 150);
        assert_eq!(r.varint_u32("t").unwrap(), 127);
        assert_eq!(r.varint_u32("t").unwrap(), u32::MAX);
        assert!(r.varint_u32("t").is_err());
    }

    #[test]
    fn parses_a_sequential_descriptor() {
        let mut b = header(0);
        b.extend_from_slice(&5i32.to_le_bytes());
        b.extend_from_slice(&[1, 2, 0, 9, 3, 0, 0, 2, 2, 3, 1, 1, 0, 0]);
        let info = parse_stream_info(&b, 10).unwrap();
        assert_eq!(info.num_points, 5);
        assert_eq!(info.method, EncodingMethod::Sequential);
        assert_eq!(info.attributes.len(), 2);
        assert_eq!(info.attributes[1].attribute_type, ATTR_COLOR);
        assert_eq!(info.ids_of_type(ATTR_POSITION), vec![0]);
    }

    #[test]
    fn refuses_bad_headers() {
        assert!(matches!(
            parse_stream_info(b"DRAC", 10),
            Err(CodecError::NotDraco)
        ));
        assert!(matches!(
            parse_stream_info(b"XRACO\x02\x03", 10),
            Err(CodecError::NotDraco)
        ));
        let mut mesh = header(0);
        mesh[7] = 1;
        assert!(matches!(
            parse_stream_info(&mesh, 10),
            Err(CodecError::NotPointCloud { geometry_type: 1 })
        ));
        let mut v1 = header(0);
        v1[5] = 1;
        assert!(matches!(
            parse_stream_info(&v1, 10),
            Err(CodecError::UnsupportedVersion { .. })
        ));
        let mut meta = header(1);
        meta[10] = 0x80;
        assert!(matches!(
            parse_stream_info(&meta, 10),
            Err(CodecError::UnsupportedFlags { flags: 0x8000 })
        ));
        let mut huge = header(1);
        huge.extend_from_slice(&i32::MAX.to_le_bytes());
        assert!(matches!(
            parse_stream_info(&huge, 10),
            Err(CodecError::TooManyPoints { .. })
        ));
        let mut negative = header(1);
        negative.extend_from_slice(&(-1i32).to_le_bytes());
        assert!(parse_stream_info(&negative, 10).is_err());
    }

    #[test]
    fn refuses_duplicate_unique_ids() {
        let mut b = header(1);
        b.extend_from_slice(&5i32.to_le_bytes());
        b.extend_from_slice(&[1, 2, 0, 9, 3, 0, 7, 2, 2, 3, 0, 7]);
        assert!(matches!(
            parse_stream_info(&b, 10),
            Err(CodecError::MalformedAttributes { .. })
        ));
    }
}
