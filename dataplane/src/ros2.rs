//! ROS 2 message types for the zenoh data plane, encoded as CDR so ROS 2 tools can read them.
//!
//! The ambulance publishes its high-rate telemetry (docs/wire.md, "Data plane (zenoh)") as
//! `geometry_msgs/msg/PoseStamped` and `geometry_msgs/msg/WrenchStamped`, byte for byte what
//! a ROS 2 Humble node would put on DDS. This module has plain structs mirroring those
//! messages and a hand-written codec for them; nothing here depends on a ROS install.
//!
//! # Encoding
//!
//! XCDR1 ("plain CDR", the ROS 2 default) as described in OMG DDS-XTypes 1.3 §7.4.3:
//!
//! - A 4-byte encapsulation header: representation id (2 bytes, big-endian) then 2 option
//!   bytes. We write [`CDR_LE`] (`00 01 00 00`); decoding also accepts [`CDR_BE`]
//!   (`00 00 ..`), since other tools may send big-endian, and ignores the option bytes.
//! - Fields follow in declaration order with no tags or lengths. A primitive of size `n`
//!   (4 for `int32`/`uint32`, 8 for `float64`) starts at an offset that is a multiple of
//!   `n`, counted from the first byte **after** the encapsulation header; zero padding
//!   fills the gap.
//! - A `string` is a `uint32` length that counts the terminating NUL, then the UTF-8 bytes,
//!   then one NUL. The empty string is length 1 followed by a single NUL.
//!
//! # Strictness
//!
//! [`decode_cdr`](PoseStamped::decode_cdr) accepts exactly what
//! [`encode_cdr`](PoseStamped::encode_cdr) can produce, plus big-endian input and up to 3
//! trailing bytes (DDS implementations may pad a sample to a multiple of 4). It refuses
//! non-finite numbers, `nanosec >= 1e9`, and a `frame_id` that is empty-length, unterminated,
//! not UTF-8, contains a NUL, or is longer than [`MAX_FRAME_ID_LEN`]. The encoder refuses
//! the same values, so a sample that encodes always decodes. Hostile bytes produce a
//! [`CdrError`], never a panic.

use std::borrow::Cow;

/// Encapsulation header for little-endian XCDR1 (`CDR_LE`): the header we write.
pub const CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Encapsulation header for big-endian XCDR1 (`CDR_BE`): accepted when decoding.
pub const CDR_BE: [u8; 4] = [0x00, 0x00, 0x00, 0x00];

/// Longest `frame_id` accepted, in bytes of UTF-8 (the NUL terminator not counted).
///
/// Frame ids are short names such as `probe_tip`; the bound keeps a hostile length field
/// from making the decoder allocate.
pub const MAX_FRAME_ID_LEN: usize = 256;

/// Trailing bytes tolerated after the last field (padding to a multiple of 4).
const MAX_TRAILING_PADDING: usize = 3;

/// Size of the encapsulation header.
const ENCAPSULATION_LEN: usize = 4;

/// Why a CDR message could not be decoded (or a value could not be encoded).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CdrError {
    /// The message ends before a field does. `needed` and `len` count whole-message bytes,
    /// encapsulation header included.
    #[error("CDR message truncated: a field needs {needed} bytes, the message has {len}")]
    Truncated {
        /// Bytes the next field needs the message to have.
        needed: usize,
        /// Bytes the message has.
        len: usize,
    },
    /// The encapsulation header is not XCDR1 (`00 01` little-endian or `00 00` big-endian).
    #[error("unsupported CDR encapsulation {id:02x?} (expected 00 01 or 00 00)")]
    BadEncapsulation {
        /// The representation id found (the first two bytes).
        id: [u8; 2],
    },
    /// The `frame_id` string is malformed or too long.
    #[error("bad frame_id string: {0}")]
    BadString(StringFault),
    /// More bytes follow the last field than padding explains.
    #[error("{count} unexpected bytes after the last field")]
    TrailingBytes {
        /// How many bytes follow the last field.
        count: usize,
    },
    /// A `float64` field is NaN or infinite.
    #[error("field {field} is not finite")]
    NonFinite {
        /// The field's path, e.g. `pose.position.x`.
        field: &'static str,
    },
    /// `header.stamp.nanosec` is 1e9 or more (a normalised ROS time has it below 1e9).
    #[error("header.stamp.nanosec {nanosec} is not below 1e9")]
    BadNanosec {
        /// The value found.
        nanosec: u32,
    },
}

/// What is wrong with a CDR string (see [`CdrError::BadString`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum StringFault {
    /// The length field is 0, which leaves no room for the NUL terminator.
    #[error("length 0 (the length counts the NUL terminator)")]
    ZeroLength,
    /// The string is longer than [`MAX_FRAME_ID_LEN`] bytes.
    #[error("{len} bytes, more than {MAX_FRAME_ID_LEN}")]
    TooLong {
        /// Length in bytes, NUL terminator not counted.
        len: usize,
    },
    /// The last byte counted by the length is not NUL.
    #[error("missing NUL terminator")]
    NotTerminated,
    /// A NUL appears before the terminator.
    #[error("NUL inside the string")]
    InteriorNul,
    /// The bytes are not UTF-8.
    #[error("not UTF-8")]
    NotUtf8,
}

/// `builtin_interfaces/msg/Time`: a point in time as seconds and nanoseconds.
///
/// Layout: `sec` int32 (aligned to 4), `nanosec` uint32 (aligned to 4). 8 bytes.
///
/// TeleEcho stamps telemetry with the ambulance's link clock (microseconds since its epoch,
/// see [`Time::from_micros`]), not with Unix time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct Time {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds past `sec`, below 1e9.
    pub nanosec: u32,
}

impl Time {
    /// A time from microseconds since an epoch (the link clock's `*_us` fields).
    ///
    /// Saturates at `i32::MAX` seconds plus 999 999 999 ns (about 68 years).
    pub fn from_micros(micros: u64) -> Time {
        match i32::try_from(micros / 1_000_000) {
            Ok(sec) => Time {
                sec,
                // < 1e6 * 1000 = 1e9, fits in u32.
                nanosec: u32::try_from(micros % 1_000_000).map_or(0, |us| us * 1000),
            },
            Err(_) => Time {
                sec: i32::MAX,
                nanosec: 999_999_999,
            },
        }
    }

    /// Microseconds since the epoch, dropping sub-microsecond digits; `None` for a negative
    /// time or one with `nanosec >= 1e9`.
    pub fn to_micros(&self) -> Option<u64> {
        let sec = u64::try_from(self.sec).ok()?;
        if self.nanosec >= 1_000_000_000 {
            return None;
        }
        Some(sec * 1_000_000 + u64::from(self.nanosec / 1000))
    }

    fn check(&self) -> Result<(), CdrError> {
        if self.nanosec >= 1_000_000_000 {
            return Err(CdrError::BadNanosec {
                nanosec: self.nanosec,
            });
        }
        Ok(())
    }
}

/// `std_msgs/msg/Header`: when a sample was taken and in which frame.
///
/// Layout: `stamp` [`Time`] (8 bytes), then `frame_id` string: uint32 length counting the
/// NUL (aligned to 4), the UTF-8 bytes, a NUL.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default)]
pub struct Header {
    /// When the sample was measured.
    pub stamp: Time,
    /// The coordinate frame of the data, e.g. `probe_tip` (docs/frames.md). A `Cow` so a
    /// real-time loop can publish a `&'static str` without allocating; decoding yields
    /// `Cow::Owned`.
    pub frame_id: Cow<'static, str>,
}

impl Header {
    /// Checks what the encoder and decoder both require: `nanosec < 1e9` and a `frame_id`
    /// of at most [`MAX_FRAME_ID_LEN`] bytes without NUL.
    pub fn check(&self) -> Result<(), CdrError> {
        self.stamp.check()?;
        check_frame_id(&self.frame_id)
    }
}

/// `geometry_msgs/msg/Point`: a position, metres. Layout: `x`, `y`, `z` float64.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Point {
    /// X coordinate.
    pub x: f64,
    /// Y coordinate.
    pub y: f64,
    /// Z coordinate.
    pub z: f64,
}

/// `geometry_msgs/msg/Vector3`: a free vector. Layout: `x`, `y`, `z` float64.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Vector3 {
    /// X component.
    pub x: f64,
    /// Y component.
    pub y: f64,
    /// Z component.
    pub z: f64,
}

/// `geometry_msgs/msg/Quaternion`: an orientation. Layout: `x`, `y`, `z`, `w` float64.
///
/// The codec does not check the norm (ROS does not either); finiteness is checked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quaternion {
    /// X (vector part).
    pub x: f64,
    /// Y (vector part).
    pub y: f64,
    /// Z (vector part).
    pub z: f64,
    /// W (scalar part).
    pub w: f64,
}

impl Quaternion {
    /// The identity rotation (0, 0, 0, 1), ROS's default value.
    pub const IDENTITY: Quaternion = Quaternion {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    };
}

impl Default for Quaternion {
    fn default() -> Self {
        Quaternion::IDENTITY
    }
}

/// `geometry_msgs/msg/Pose`: a position and an orientation.
///
/// Layout: `position` [`Point`] (3 float64), `orientation` [`Quaternion`] (4 float64).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose {
    /// Position, metres.
    pub position: Point,
    /// Orientation.
    pub orientation: Quaternion,
}

impl From<teleecho_protocol::Pose> for Pose {
    fn from(pose: teleecho_protocol::Pose) -> Self {
        let [x, y, z] = pose.translation_m;
        let [qx, qy, qz, qw] = pose.rotation_xyzw;
        Pose {
            position: Point { x, y, z },
            orientation: Quaternion {
                x: qx,
                y: qy,
                z: qz,
                w: qw,
            },
        }
    }
}

impl From<Pose> for teleecho_protocol::Pose {
    fn from(pose: Pose) -> Self {
        let Pose {
            position: p,
            orientation: q,
        } = pose;
        teleecho_protocol::Pose {
            translation_m: [p.x, p.y, p.z],
            rotation_xyzw: [q.x, q.y, q.z, q.w],
        }
    }
}

/// `geometry_msgs/msg/Wrench`: force and torque.
///
/// Layout: `force` [`Vector3`] (newtons), `torque` [`Vector3`] (newton metres).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Wrench {
    /// Force, newtons.
    pub force: Vector3,
    /// Torque, newton metres.
    pub torque: Vector3,
}

/// `geometry_msgs/msg/PoseStamped`: a pose with a header. Published on
/// `teleecho/<fleet>/<ambulance>/probe_pose` (the probe tip in the robot base frame).
///
/// Layout after the 4-byte encapsulation header (offsets from its end):
///
/// | offset | field |
/// |---|---|
/// | 0 | `header.stamp.sec` int32 |
/// | 4 | `header.stamp.nanosec` uint32 |
/// | 8 | `header.frame_id` length `L` (uint32, counts the NUL) |
/// | 12 | `L` bytes: frame id, NUL |
/// | 12 + L | zero padding up to a multiple of 8 (`P`) |
/// | P | `pose.position` x, y, z float64 |
/// | P + 24 | `pose.orientation` x, y, z, w float64 |
///
/// `P + 56` bytes in all, plus the header: 84 bytes for a 5-character frame id.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PoseStamped {
    /// When and in which frame.
    pub header: Header,
    /// The pose.
    pub pose: Pose,
}

/// `geometry_msgs/msg/WrenchStamped`: a wrench with a header. Published on
/// `teleecho/<fleet>/<ambulance>/wrench` (force/torque at the probe tip, probe tip frame).
///
/// Layout after the 4-byte encapsulation header (offsets from its end):
///
/// | offset | field |
/// |---|---|
/// | 0 | `header.stamp.sec` int32 |
/// | 4 | `header.stamp.nanosec` uint32 |
/// | 8 | `header.frame_id` length `L` (uint32, counts the NUL) |
/// | 12 | `L` bytes: frame id, NUL |
/// | 12 + L | zero padding up to a multiple of 8 (`P`) |
/// | P | `wrench.force` x, y, z float64 |
/// | P + 24 | `wrench.torque` x, y, z float64 |
///
/// `P + 48` bytes in all, plus the header: 76 bytes for `probe_tip`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct WrenchStamped {
    /// When and in which frame.
    pub header: Header,
    /// The wrench.
    pub wrench: Wrench,
}

impl PoseStamped {
    /// The ROS 2 type name, `geometry_msgs/msg/PoseStamped`.
    pub const TYPE_NAME: &'static str = "geometry_msgs/msg/PoseStamped";

    /// Checks what encoding requires: a valid [`Header`] and finite numbers.
    pub fn check(&self) -> Result<(), CdrError> {
        self.header.check()?;
        let Pose {
            position: p,
            orientation: q,
        } = &self.pose;
        check_finite(&[
            (p.x, "pose.position.x"),
            (p.y, "pose.position.y"),
            (p.z, "pose.position.z"),
            (q.x, "pose.orientation.x"),
            (q.y, "pose.orientation.y"),
            (q.z, "pose.orientation.z"),
            (q.w, "pose.orientation.w"),
        ])
    }

    /// Encodes as little-endian CDR with the encapsulation header, in a new exactly-sized
    /// buffer. Fails when [`check`](Self::check) does.
    pub fn encode_cdr(&self) -> Result<Vec<u8>, CdrError> {
        let mut out = Vec::with_capacity(encoded_len(&self.header, 7));
        self.encode_cdr_into(&mut out)?;
        Ok(out)
    }

    /// Clears `out` and encodes into it (reuse one buffer to avoid allocating). On error
    /// `out` is left empty.
    pub fn encode_cdr_into(&self, out: &mut Vec<u8>) -> Result<(), CdrError> {
        out.clear();
        self.check()?;
        let mut w = Writer::start(out);
        w.header(&self.header);
        let Pose {
            position: p,
            orientation: q,
        } = &self.pose;
        for v in [p.x, p.y, p.z, q.x, q.y, q.z, q.w] {
            w.f64(v);
        }
        Ok(())
    }

    /// Decodes CDR (little- or big-endian encapsulation); see the module docs for what is
    /// refused.
    pub fn decode_cdr(bytes: &[u8]) -> Result<PoseStamped, CdrError> {
        let mut r = Reader::start(bytes)?;
        let header = r.header()?;
        let position = Point {
            x: r.f64("pose.position.x")?,
            y: r.f64("pose.position.y")?,
            z: r.f64("pose.position.z")?,
        };
        let orientation = Quaternion {
            x: r.f64("pose.orientation.x")?,
            y: r.f64("pose.orientation.y")?,
            z: r.f64("pose.orientation.z")?,
            w: r.f64("pose.orientation.w")?,
        };
        r.finish()?;
        Ok(PoseStamped {
            header,
            pose: Pose {
                position,
                orientation,
            },
        })
    }
}

impl WrenchStamped {
    /// The ROS 2 type name, `geometry_msgs/msg/WrenchStamped`.
    pub const TYPE_NAME: &'static str = "geometry_msgs/msg/WrenchStamped";

    /// Checks what encoding requires: a valid [`Header`] and finite numbers.
    pub fn check(&self) -> Result<(), CdrError> {
        self.header.check()?;
        let Wrench {
            force: f,
            torque: t,
        } = &self.wrench;
        check_finite(&[
            (f.x, "wrench.force.x"),
            (f.y, "wrench.force.y"),
            (f.z, "wrench.force.z"),
            (t.x, "wrench.torque.x"),
            (t.y, "wrench.torque.y"),
            (t.z, "wrench.torque.z"),
        ])
    }

    /// Encodes as little-endian CDR with the encapsulation header, in a new exactly-sized
    /// buffer. Fails when [`check`](Self::check) does.
    pub fn encode_cdr(&self) -> Result<Vec<u8>, CdrError> {
        let mut out = Vec::with_capacity(encoded_len(&self.header, 6));
        self.encode_cdr_into(&mut out)?;
        Ok(out)
    }

    /// Clears `out` and encodes into it (reuse one buffer to avoid allocating). On error
    /// `out` is left empty.
    pub fn encode_cdr_into(&self, out: &mut Vec<u8>) -> Result<(), CdrError> {
        out.clear();
        self.check()?;
        let mut w = Writer::start(out);
        w.header(&self.header);
        let Wrench {
            force: f,
            torque: t,
        } = &self.wrench;
        for v in [f.x, f.y, f.z, t.x, t.y, t.z] {
            w.f64(v);
        }
        Ok(())
    }

    /// Decodes CDR (little- or big-endian encapsulation); see the module docs for what is
    /// refused.
    pub fn decode_cdr(bytes: &[u8]) -> Result<WrenchStamped, CdrError> {
        let mut r = Reader::start(bytes)?;
        let header = r.header()?;
        let force = Vector3 {
            x: r.f64("wrench.force.x")?,
            y: r.f64("wrench.force.y")?,
            z: r.f64("wrench.force.z")?,
        };
        let torque = Vector3 {
            x: r.f64("wrench.torque.x")?,
            y: r.f64("wrench.torque.y")?,
            z: r.f64("wrench.torque.z")?,
        };
        r.finish()?;
        Ok(WrenchStamped {
            header,
            wrench: Wrench { force, torque },
        })
    }
}

fn check_frame_id(frame_id: &str) -> Result<(), CdrError> {
    if frame_id.len() > MAX_FRAME_ID_LEN {
        return Err(CdrError::BadString(StringFault::TooLong {
            len: frame_id.len(),
        }));
    }
    if frame_id.as_bytes().contains(&0) {
        return Err(CdrError::BadString(StringFault::InteriorNul));
    }
    Ok(())
}

fn check_finite(values: &[(f64, &'static str)]) -> Result<(), CdrError> {
    match values.iter().find(|(v, _)| !v.is_finite()) {
        Some(&(_, field)) => Err(CdrError::NonFinite { field }),
        None => Ok(()),
    }
}

/// Encoded size of a header followed by `doubles` float64 fields.
fn encoded_len(header: &Header, doubles: usize) -> usize {
    // stamp (8) + length (4) + bytes + NUL, padded to 8, then the doubles.
    let header_len = 8 + 4 + header.frame_id.len() + 1;
    ENCAPSULATION_LEN + header_len.next_multiple_of(8) + 8 * doubles
}

/// Little-endian CDR writer. Only called after the value was checked, so it cannot fail.
struct Writer<'a> {
    out: &'a mut Vec<u8>,
    /// Index of the first byte after the encapsulation header: alignment origin.
    origin: usize,
}

impl<'a> Writer<'a> {
    fn start(out: &'a mut Vec<u8>) -> Writer<'a> {
        out.extend_from_slice(&CDR_LE);
        let origin = out.len();
        Writer { out, origin }
    }

    fn align(&mut self, n: usize) {
        let rel = self.out.len() - self.origin;
        let padding = rel.next_multiple_of(n) - rel;
        self.out.extend(std::iter::repeat_n(0u8, padding));
    }

    fn u32(&mut self, v: u32) {
        self.align(4);
        self.out.extend_from_slice(&v.to_le_bytes());
    }

    fn i32(&mut self, v: i32) {
        self.align(4);
        self.out.extend_from_slice(&v.to_le_bytes());
    }

    fn f64(&mut self, v: f64) {
        self.align(8);
        self.out.extend_from_slice(&v.to_le_bytes());
    }

    fn header(&mut self, header: &Header) {
        self.i32(header.stamp.sec);
        self.u32(header.stamp.nanosec);
        // check_frame_id bounded the length by MAX_FRAME_ID_LEN, so this fits.
        let len = u32::try_from(header.frame_id.len() + 1).unwrap_or(u32::MAX);
        self.u32(len);
        self.out.extend_from_slice(header.frame_id.as_bytes());
        self.out.push(0);
    }
}

/// CDR reader over the bytes after the encapsulation header.
struct Reader<'a> {
    body: &'a [u8],
    pos: usize,
    big_endian: bool,
}

impl<'a> Reader<'a> {
    fn start(bytes: &'a [u8]) -> Result<Reader<'a>, CdrError> {
        let (Some(&[id0, id1, _, _]), body) = (
            bytes.first_chunk::<ENCAPSULATION_LEN>(),
            bytes.get(ENCAPSULATION_LEN..).unwrap_or_default(),
        ) else {
            return Err(CdrError::Truncated {
                needed: ENCAPSULATION_LEN,
                len: bytes.len(),
            });
        };
        let big_endian = match [id0, id1] {
            [0x00, 0x01] => false,
            [0x00, 0x00] => true,
            id => return Err(CdrError::BadEncapsulation { id }),
        };
        Ok(Reader {
            body,
            pos: 0,
            big_endian,
        })
    }

    fn truncated(&self, needed_in_body: usize) -> CdrError {
        CdrError::Truncated {
            needed: ENCAPSULATION_LEN.saturating_add(needed_in_body),
            len: ENCAPSULATION_LEN + self.body.len(),
        }
    }

    /// The next `n` bytes, after aligning to `align`.
    fn take(&mut self, n: usize, align: usize) -> Result<&'a [u8], CdrError> {
        let start = self.pos.next_multiple_of(align);
        let end = start.saturating_add(n);
        let bytes = self
            .body
            .get(start..end)
            .ok_or_else(|| self.truncated(end))?;
        self.pos = end;
        Ok(bytes)
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], CdrError> {
        let bytes = self.take(N, N)?;
        let mut array = [0u8; N];
        array.copy_from_slice(bytes);
        Ok(array)
    }

    fn u32(&mut self) -> Result<u32, CdrError> {
        let b = self.array::<4>()?;
        Ok(if self.big_endian {
            u32::from_be_bytes(b)
        } else {
            u32::from_le_bytes(b)
        })
    }

    fn i32(&mut self) -> Result<i32, CdrError> {
        let b = self.array::<4>()?;
        Ok(if self.big_endian {
            i32::from_be_bytes(b)
        } else {
            i32::from_le_bytes(b)
        })
    }

    fn f64(&mut self, field: &'static str) -> Result<f64, CdrError> {
        let b = self.array::<8>()?;
        let v = if self.big_endian {
            f64::from_be_bytes(b)
        } else {
            f64::from_le_bytes(b)
        };
        if !v.is_finite() {
            return Err(CdrError::NonFinite { field });
        }
        Ok(v)
    }

    fn string(&mut self) -> Result<String, CdrError> {
        let len = usize::try_from(self.u32()?).unwrap_or(usize::MAX);
        let Some(text_len) = len.checked_sub(1) else {
            return Err(CdrError::BadString(StringFault::ZeroLength));
        };
        if text_len > MAX_FRAME_ID_LEN {
            return Err(CdrError::BadString(StringFault::TooLong { len: text_len }));
        }
        let bytes = self.take(len, 1)?;
        let Some((&0, text)) = bytes.split_last() else {
            return Err(CdrError::BadString(StringFault::NotTerminated));
        };
        if text.contains(&0) {
            return Err(CdrError::BadString(StringFault::InteriorNul));
        }
        match std::str::from_utf8(text) {
            Ok(s) => Ok(s.to_owned()),
            Err(_) => Err(CdrError::BadString(StringFault::NotUtf8)),
        }
    }

    fn header(&mut self) -> Result<Header, CdrError> {
        let sec = self.i32()?;
        let nanosec = self.u32()?;
        let stamp = Time { sec, nanosec };
        stamp.check()?;
        let frame_id = Cow::Owned(self.string()?);
        Ok(Header { stamp, frame_id })
    }

    fn finish(self) -> Result<(), CdrError> {
        let count = self.body.len().saturating_sub(self.pos);
        if count > MAX_TRAILING_PADDING {
            return Err(CdrError::TrailingBytes { count });
        }
        Ok(())
    }
}

#[cfg(test)]
#[allow(clippy::indexing_slicing, clippy::unwrap_used, reason = "tests")]
mod tests {
    use super::*;

    fn sample_pose() -> PoseStamped {
        PoseStamped {
            header: Header {
                stamp: Time {
                    sec: 1,
                    nanosec: 500_000_000,
                },
                frame_id: "probe".into(),
            },
            pose: Pose {
                position: Point {
                    x: 1.0,
                    y: -2.5,
                    z: 0.25,
                },
                orientation: Quaternion {
                    x: 0.5,
                    y: -0.5,
                    z: 0.5,
                    w: 0.5,
                },
            },
        }
    }

    fn sample_wrench() -> WrenchStamped {
        WrenchStamped {
            header: Header {
                stamp: Time {
                    sec: 1_700_000_000,
                    nanosec: 123_456_000,
                },
                frame_id: "probe_tip".into(),
            },
            wrench: Wrench {
                force: Vector3 {
                    x: 0.0,
                    y: 0.0,
                    z: 5.0,
                },
                torque: Vector3 {
                    x: 0.125,
                    y: -0.0625,
                    z: 0.0,
                },
            },
        }
    }

    /// Hand-computed. Offsets in the comments count from the byte after the encapsulation
    /// header (the CDR alignment origin). rosbags 0.11.9 (ROS2_HUMBLE store) serialises the
    /// same message to the same 84 bytes.
    #[rustfmt::skip]
    const POSE_BYTES: [u8; 84] = [
        0x00, 0x01, 0x00, 0x00,                         // encapsulation CDR_LE
        0x01, 0x00, 0x00, 0x00,                         //  0: stamp.sec = 1
        0x00, 0x65, 0xcd, 0x1d,                         //  4: stamp.nanosec = 500_000_000 (0x1dcd6500)
        0x06, 0x00, 0x00, 0x00,                         //  8: frame_id length 6 ("probe" + NUL)
        b'p', b'r', b'o', b'b', b'e', 0x00,             // 12: "probe\0"
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00,             // 18: padding to 24 (f64 alignment)
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xf0, 0x3f, // 24: position.x = 1.0
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x04, 0xc0, // 32: position.y = -2.5
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xd0, 0x3f, // 40: position.z = 0.25
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xe0, 0x3f, // 48: orientation.x = 0.5
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xe0, 0xbf, // 56: orientation.y = -0.5
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xe0, 0x3f, // 64: orientation.z = 0.5
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xe0, 0x3f, // 72: orientation.w = 0.5
    ]; // 80: end

    /// Hand-computed, offsets as for [`POSE_BYTES`].
    #[rustfmt::skip]
    const WRENCH_BYTES: [u8; 76] = [
        0x00, 0x01, 0x00, 0x00,                         // encapsulation CDR_LE
        0x00, 0xf1, 0x53, 0x65,                         //  0: stamp.sec = 1_700_000_000 (0x6553f100)
        0x00, 0xca, 0x5b, 0x07,                         //  4: stamp.nanosec = 123_456_000 (0x075bca00)
        0x0a, 0x00, 0x00, 0x00,                         //  8: frame_id length 10 ("probe_tip" + NUL)
        b'p', b'r', b'o', b'b', b'e', b'_', b't', b'i', // 12: "probe_tip\0"
        b'p', 0x00,
        0x00, 0x00,                                     // 22: padding to 24
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, // 24: force.x = 0.0
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, // 32: force.y = 0.0
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x14, 0x40, // 40: force.z = 5.0
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xc0, 0x3f, // 48: torque.x = 0.125
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xb0, 0xbf, // 56: torque.y = -0.0625
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, // 64: torque.z = 0.0
    ]; // 72: end

    /// The same pose, big-endian, as rosbags serialises it with `little_endian=False`.
    #[rustfmt::skip]
    const POSE_BYTES_BE: [u8; 84] = [
        0x00, 0x00, 0x00, 0x00,                         // encapsulation CDR_BE
        0x00, 0x00, 0x00, 0x01,                         //  0: stamp.sec = 1
        0x1d, 0xcd, 0x65, 0x00,                         //  4: stamp.nanosec
        0x00, 0x00, 0x00, 0x06,                         //  8: frame_id length 6
        b'p', b'r', b'o', b'b', b'e', 0x00,             // 12: "probe\0"
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00,             // 18: padding
        0x3f, 0xf0, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, // 24: position.x = 1.0
        0xc0, 0x04, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, // 32: position.y = -2.5
        0x3f, 0xd0, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, // 40: position.z = 0.25
        0x3f, 0xe0, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, // 48: orientation.x = 0.5
        0xbf, 0xe0, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, // 56: orientation.y = -0.5
        0x3f, 0xe0, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, // 64: orientation.z = 0.5
        0x3f, 0xe0, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, // 72: orientation.w = 0.5
    ];

    #[test]
    fn pose_stamped_exact_bytes() {
        let pose = sample_pose();
        assert_eq!(pose.encode_cdr().unwrap(), POSE_BYTES);
        assert_eq!(PoseStamped::decode_cdr(&POSE_BYTES).unwrap(), pose);
    }

    #[test]
    fn wrench_stamped_exact_bytes() {
        let wrench = sample_wrench();
        assert_eq!(wrench.encode_cdr().unwrap(), WRENCH_BYTES);
        assert_eq!(WrenchStamped::decode_cdr(&WRENCH_BYTES).unwrap(), wrench);
    }

    #[test]
    fn big_endian_decodes() {
        assert_eq!(
            PoseStamped::decode_cdr(&POSE_BYTES_BE).unwrap(),
            sample_pose()
        );
    }

    #[test]
    fn encoded_len_is_exact() {
        for frame_id in [
            "",
            "a",
            "abc",
            "probe",
            "abcdefg",
            "probe_tip",
            "x".repeat(256).as_str(),
        ] {
            let mut pose = sample_pose();
            pose.header.frame_id = frame_id.to_owned().into();
            let bytes = pose.encode_cdr().unwrap();
            assert_eq!(bytes.len(), encoded_len(&pose.header, 7), "{frame_id:?}");
            assert_eq!(bytes.capacity(), bytes.len());
            let mut wrench = sample_wrench();
            wrench.header.frame_id = frame_id.to_owned().into();
            let bytes = wrench.encode_cdr().unwrap();
            assert_eq!(bytes.len(), encoded_len(&wrench.header, 6), "{frame_id:?}");
        }
    }

    #[test]
    fn round_trips_over_frame_id_lengths_and_values() {
        let mut buf = Vec::new();
        for len in 0..=40 {
            let frame_id: String = "frameé".chars().cycle().take(len).collect();
            let pose = PoseStamped {
                header: Header {
                    stamp: Time {
                        sec: -7 + len as i32,
                        nanosec: 999_999_999,
                    },
                    frame_id: frame_id.clone().into(),
                },
                pose: Pose {
                    position: Point {
                        x: f64::MAX,
                        y: f64::MIN_POSITIVE,
                        z: -0.0,
                    },
                    orientation: Quaternion {
                        x: 1e-300,
                        y: -1e300,
                        z: len as f64,
                        w: 0.1,
                    },
                },
            };
            pose.encode_cdr_into(&mut buf).unwrap();
            assert_eq!(PoseStamped::decode_cdr(&buf).unwrap(), pose);
            let wrench = WrenchStamped {
                header: pose.header.clone(),
                wrench: Wrench {
                    force: Vector3 {
                        x: 1.5,
                        y: -3.25,
                        z: len as f64,
                    },
                    torque: Vector3 {
                        x: f64::EPSILON,
                        y: 0.0,
                        z: -1e-10,
                    },
                },
            };
            wrench.encode_cdr_into(&mut buf).unwrap();
            assert_eq!(WrenchStamped::decode_cdr(&buf).unwrap(), wrench);
        }
    }

    #[test]
    fn every_truncation_is_an_error() {
        for bytes in [&POSE_BYTES[..], &POSE_BYTES_BE[..]] {
            for len in 0..bytes.len() {
                let err = PoseStamped::decode_cdr(&bytes[..len]).unwrap_err();
                assert!(
                    matches!(err, CdrError::Truncated { len: l, needed } if l == len && needed > len),
                    "len {len}: {err:?}"
                );
            }
        }
        for len in 0..WRENCH_BYTES.len() {
            let err = WrenchStamped::decode_cdr(&WRENCH_BYTES[..len]).unwrap_err();
            assert!(
                matches!(err, CdrError::Truncated { .. }),
                "len {len}: {err:?}"
            );
        }
    }

    #[test]
    fn trailing_padding_tolerated_but_not_more() {
        let mut bytes = WRENCH_BYTES.to_vec();
        for extra in 1..=3 {
            bytes.push(0);
            assert_eq!(
                WrenchStamped::decode_cdr(&bytes).unwrap(),
                sample_wrench(),
                "{extra}"
            );
        }
        bytes.push(0);
        assert_eq!(
            WrenchStamped::decode_cdr(&bytes),
            Err(CdrError::TrailingBytes { count: 4 })
        );
        // A wrench is a pose minus one double: decoding a pose as a wrench leaves 8 bytes.
        assert_eq!(
            WrenchStamped::decode_cdr(&POSE_BYTES),
            Err(CdrError::TrailingBytes { count: 8 })
        );
    }

    #[test]
    fn bad_encapsulation() {
        let mut bytes = POSE_BYTES;
        bytes[1] = 0x07; // XCDR2 little-endian: different alignment rules, refused.
        assert_eq!(
            PoseStamped::decode_cdr(&bytes),
            Err(CdrError::BadEncapsulation { id: [0x00, 0x07] })
        );
        bytes[0] = 0x01;
        bytes[1] = 0x00;
        assert!(matches!(
            PoseStamped::decode_cdr(&bytes),
            Err(CdrError::BadEncapsulation { .. })
        ));
        // Option bytes are ignored.
        let mut bytes = POSE_BYTES;
        bytes[3] = 0x03;
        assert!(PoseStamped::decode_cdr(&bytes).is_ok());
    }

    #[test]
    fn bad_strings() {
        let with_len = |len: u32| {
            let mut b = POSE_BYTES.to_vec();
            b[12..16].copy_from_slice(&len.to_le_bytes());
            b
        };
        assert_eq!(
            PoseStamped::decode_cdr(&with_len(0)),
            Err(CdrError::BadString(StringFault::ZeroLength))
        );
        assert_eq!(
            PoseStamped::decode_cdr(&with_len(u32::MAX)),
            Err(CdrError::BadString(StringFault::TooLong {
                len: u32::MAX as usize - 1
            }))
        );
        assert_eq!(
            PoseStamped::decode_cdr(&with_len(258)),
            Err(CdrError::BadString(StringFault::TooLong { len: 257 }))
        );
        // Length 5 ends the string on 'e', not NUL.
        assert_eq!(
            PoseStamped::decode_cdr(&with_len(5)),
            Err(CdrError::BadString(StringFault::NotTerminated))
        );
        let mut b = POSE_BYTES;
        b[21] = b'!'; // overwrite the NUL terminator
        assert_eq!(
            PoseStamped::decode_cdr(&b),
            Err(CdrError::BadString(StringFault::NotTerminated))
        );
        let mut b = POSE_BYTES;
        b[17] = 0;
        assert_eq!(
            PoseStamped::decode_cdr(&b),
            Err(CdrError::BadString(StringFault::InteriorNul))
        );
        let mut b = POSE_BYTES;
        b[16] = 0xff;
        assert_eq!(
            PoseStamped::decode_cdr(&b),
            Err(CdrError::BadString(StringFault::NotUtf8))
        );
    }

    #[test]
    fn empty_frame_id_is_length_one() {
        let mut pose = sample_pose();
        pose.header.frame_id = "".into();
        let bytes = pose.encode_cdr().unwrap();
        assert_eq!(&bytes[12..17], &[1, 0, 0, 0, 0]);
        assert_eq!(PoseStamped::decode_cdr(&bytes).unwrap(), pose);
    }

    #[test]
    fn encoder_refuses_what_decoder_refuses() {
        let mut buf = vec![1, 2, 3];
        let mut pose = sample_pose();
        pose.pose.orientation.w = f64::NAN;
        assert_eq!(
            pose.encode_cdr_into(&mut buf),
            Err(CdrError::NonFinite {
                field: "pose.orientation.w"
            })
        );
        assert!(buf.is_empty());

        let mut wrench = sample_wrench();
        wrench.wrench.force.z = f64::INFINITY;
        assert_eq!(
            wrench.encode_cdr(),
            Err(CdrError::NonFinite {
                field: "wrench.force.z"
            })
        );

        let mut wrench = sample_wrench();
        wrench.header.stamp.nanosec = 1_000_000_000;
        assert_eq!(
            wrench.encode_cdr(),
            Err(CdrError::BadNanosec {
                nanosec: 1_000_000_000
            })
        );

        let mut wrench = sample_wrench();
        wrench.header.frame_id = "x".repeat(MAX_FRAME_ID_LEN + 1).into();
        assert_eq!(
            wrench.encode_cdr(),
            Err(CdrError::BadString(StringFault::TooLong { len: 257 }))
        );
        wrench.header.frame_id = "a\0b".into();
        assert_eq!(
            wrench.encode_cdr(),
            Err(CdrError::BadString(StringFault::InteriorNul))
        );
    }

    #[test]
    fn decoder_refuses_non_finite_and_bad_nanosec() {
        let mut b = POSE_BYTES;
        b[4 + 32..4 + 40].copy_from_slice(&f64::NAN.to_le_bytes());
        assert_eq!(
            PoseStamped::decode_cdr(&b),
            Err(CdrError::NonFinite {
                field: "pose.position.y"
            })
        );
        let mut b = WRENCH_BYTES;
        b[4 + 64..4 + 72].copy_from_slice(&f64::NEG_INFINITY.to_le_bytes());
        assert_eq!(
            WrenchStamped::decode_cdr(&b),
            Err(CdrError::NonFinite {
                field: "wrench.torque.z"
            })
        );
        let mut b = WRENCH_BYTES;
        b[8..12].copy_from_slice(&1_000_000_000u32.to_le_bytes());
        assert_eq!(
            WrenchStamped::decode_cdr(&b),
            Err(CdrError::BadNanosec {
                nanosec: 1_000_000_000
            })
        );
    }

    /// Cheap deterministic fuzzing: random bytes and random single-byte corruptions of valid
    /// messages must not panic (the result itself is not checked).
    #[test]
    fn hostile_bytes_never_panic() {
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for _ in 0..20_000 {
            let len = (next() % 120) as usize;
            let mut bytes: Vec<u8> = (0..len).map(|_| next() as u8).collect();
            if bytes.len() >= 2 && next() % 2 == 0 {
                bytes[0] = 0;
                bytes[1] = (next() % 2) as u8;
            }
            let _ = PoseStamped::decode_cdr(&bytes);
            let _ = WrenchStamped::decode_cdr(&bytes);
        }
        for base in [&POSE_BYTES[..], &WRENCH_BYTES[..], &POSE_BYTES_BE[..]] {
            for i in 0..base.len() {
                for _ in 0..8 {
                    let mut bytes = base.to_vec();
                    bytes[i] = next() as u8;
                    let _ = PoseStamped::decode_cdr(&bytes);
                    let _ = WrenchStamped::decode_cdr(&bytes);
                }
            }
        }
    }

    #[test]
    fn time_from_and_to_micros() {
        assert_eq!(Time::from_micros(0), Time::default());
        assert_eq!(
            Time::from_micros(1_500_000),
            Time {
                sec: 1,
                nanosec: 500_000_000
            }
        );
        assert_eq!(
            Time::from_micros(1_234_567_891),
            Time {
                sec: 1234,
                nanosec: 567_891_000
            }
        );
        assert_eq!(
            Time::from_micros(u64::MAX),
            Time {
                sec: i32::MAX,
                nanosec: 999_999_999
            }
        );
        for us in [
            0,
            1,
            999_999,
            1_000_000,
            1_234_567_891,
            2_147_483_647_999_999,
        ] {
            assert_eq!(Time::from_micros(us).to_micros(), Some(us));
        }
        assert_eq!(
            Time {
                sec: -1,
                nanosec: 0
            }
            .to_micros(),
            None
        );
        assert_eq!(
            Time {
                sec: 0,
                nanosec: 1_000_000_000
            }
            .to_micros(),
            None
        );
    }

    #[test]
    fn converts_to_and_from_protocol_pose() {
        let pose = teleecho_protocol::Pose {
            translation_m: [0.1, 0.2, 0.3],
            rotation_xyzw: [0.0, 0.6, 0.0, 0.8],
        };
        let ros = Pose::from(pose);
        assert_eq!(
            ros.position,
            Point {
                x: 0.1,
                y: 0.2,
                z: 0.3
            }
        );
        assert_eq!(ros.orientation.w, 0.8);
        assert_eq!(teleecho_protocol::Pose::from(ros), pose);
    }
}
