//! The generic XCDR1 codec: one writer, one reader, and the [`CdrType`] trait that each
//! field type implements once; message structs get their codec from
//! [`ros_message!`](crate::ros_message).
//!
//! What each ROS 2 field type looks like on the wire (offsets count from the first byte
//! after the 4-byte encapsulation header; a value of alignment `n` starts at a multiple of
//! `n`, zero bytes padding the gap):
//!
//! | ROS 2 type | Rust type | wire form | alignment |
//! |---|---|---|---|
//! | `bool` | `bool` | 1 byte, 0 or 1 | 1 |
//! | `byte`, `char`, `uint8` / `int8` | `u8` / `i8` | 1 byte | 1 |
//! | `uint16` / `int16` | `u16` / `i16` | 2 bytes | 2 |
//! | `uint32` / `int32` / `float32` | `u32` / `i32` / `f32` | 4 bytes | 4 |
//! | `uint64` / `int64` / `float64` | `u64` / `i64` / `f64` | 8 bytes | 8 |
//! | `string` | `String`, `Cow<'static, str>` | `uint32` length counting the NUL, the UTF-8 bytes, a NUL | 4 |
//! | `T[]` | `Vec<T>` | `uint32` element count, then the elements | 4, then `T`'s |
//! | `T[N]` | `[T; N]` | the `N` elements, no count | `T`'s |
//! | a message | a struct from [`ros_message!`](crate::ros_message) | its fields in order, no tags | its first field's |
//!
//! An empty sequence is its count alone: the first element's alignment padding is written
//! only when there is a first element (as Fast-CDR and rosbags do). Bytes (`Vec<u8>`,
//! `[u8; N]`) are copied as one block, not element by element.
//!
//! There is no `Option`, enum, map or `wstring`: ROS 2 messages have none, and a field of
//! a type without a [`CdrType`] implementation does not compile.

mod de;
mod error;
mod macros;
mod ser;
mod types;

#[cfg(test)]
mod tests;

pub use de::CdrReader;
pub use error::{CdrError, FieldFault, StringFault};
pub use ser::CdrWriter;

/// Encapsulation header for little-endian XCDR1 (`CDR_LE`): the header we write.
pub const CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Encapsulation header for big-endian XCDR1 (`CDR_BE`): accepted when decoding.
pub const CDR_BE: [u8; 4] = [0x00, 0x00, 0x00, 0x00];

/// Size of the encapsulation header.
pub const ENCAPSULATION_LEN: usize = 4;

/// Trailing bytes tolerated after the last field (DDS implementations may pad a sample to
/// a multiple of 4).
pub const MAX_TRAILING_PADDING: usize = 3;

/// Longest `frame_id` accepted, in bytes of UTF-8 (the NUL terminator not counted): the
/// string limit of [`CdrLimits::DEFAULT`].
///
/// Frame ids are short names such as `probe_tip`; the bound keeps a hostile length field
/// from making the decoder allocate.
pub const MAX_FRAME_ID_LEN: usize = 256;

/// Bounds on the variable-length fields of one message type, enforced the same way by the
/// encoder and the decoder ([`CdrMessage::LIMITS`]). They bound what a hostile length
/// field can make the decoder do; in addition the decoder never reserves room for more
/// elements than the remaining bytes can hold, so a decoded message never takes much more
/// memory than its bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CdrLimits {
    /// Longest `string`, in bytes of UTF-8 (the NUL terminator not counted).
    pub max_string_len: usize,
    /// Most elements in one sequence (`T[]`); for `uint8[]` this is bytes.
    pub max_sequence_len: usize,
}

impl CdrLimits {
    /// Limits for small messages (telemetry): strings up to [`MAX_FRAME_ID_LEN`] bytes,
    /// sequences up to 65 536 elements.
    pub const DEFAULT: CdrLimits = CdrLimits {
        max_string_len: MAX_FRAME_ID_LEN,
        max_sequence_len: 1 << 16,
    };
}

impl Default for CdrLimits {
    fn default() -> Self {
        CdrLimits::DEFAULT
    }
}

/// A type with an XCDR1 wire form: a primitive, a string, a sequence, an array or a
/// message struct (see the table in the [module docs](self)).
///
/// `write` refuses exactly the values `read` refuses, so whatever encodes decodes to an
/// equal value. Implemented for the primitives, strings, `Vec<T>` and `[T; N]` here, and
/// for each struct by [`ros_message!`](crate::ros_message).
pub trait CdrType: Sized {
    /// The fewest bytes one value takes on the wire, alignment padding not counted. The
    /// reader refuses a sequence count that the remaining bytes cannot hold before it
    /// allocates anything.
    const MIN_WIRE_LEN: usize;

    /// Appends the value, aligned; fails on a value the decoder would refuse.
    fn write(&self, w: &mut CdrWriter<'_>) -> Result<(), CdrError>;

    /// Reads one value, aligned; fails on bytes the encoder cannot produce.
    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError>;

    /// Writes the elements of a sequence or an array (its count, if any, is already
    /// written). `u8` overrides this to copy the bytes at once.
    fn write_all(items: &[Self], w: &mut CdrWriter<'_>) -> Result<(), CdrError> {
        for (index, item) in items.iter().enumerate() {
            item.write(w).map_err(|e| e.at_index(index))?;
        }
        Ok(())
    }

    /// Reads `count` elements of a sequence, `count` already checked against the limits
    /// and the remaining bytes. `u8` overrides this to copy the bytes at once.
    fn read_vec(count: usize, r: &mut CdrReader<'_>) -> Result<Vec<Self>, CdrError> {
        let mut items = Vec::with_capacity(count);
        for index in 0..count {
            items.push(Self::read(r).map_err(|e| e.at_index(index))?);
        }
        Ok(items)
    }

    /// Reads the elements of a fixed-size array into `slots`. `u8` overrides this to copy
    /// the bytes at once.
    fn read_all(slots: &mut [Self], r: &mut CdrReader<'_>) -> Result<(), CdrError> {
        for (index, slot) in slots.iter_mut().enumerate() {
            *slot = Self::read(r).map_err(|e| e.at_index(index))?;
        }
        Ok(())
    }
}

/// A ROS 2 message type that is published on its own: its type name, its limits and the
/// whole-message codec (encapsulation header, body, trailing padding). Implemented by
/// [`ros_message!`](crate::ros_message).
pub trait CdrMessage: CdrType {
    /// The ROS 2 type name, e.g. `geometry_msgs/msg/PoseStamped` (the zenoh schema).
    const TYPE_NAME: &'static str;

    /// Bounds on the strings and sequences of the message, nested fields included.
    const LIMITS: CdrLimits = CdrLimits::DEFAULT;

    /// Checks what encoding requires (finite numbers, valid times, strings and sequences
    /// within [`LIMITS`](Self::LIMITS)), writing nothing.
    fn check(&self) -> Result<(), CdrError> {
        self.encoded_len().map(|_| ())
    }

    /// The encoded size in bytes, encapsulation header included; fails when
    /// [`check`](Self::check) does.
    fn encoded_len(&self) -> Result<usize, CdrError> {
        let mut w = CdrWriter::counting(Self::LIMITS);
        self.write(&mut w)?;
        Ok(ENCAPSULATION_LEN + w.position())
    }

    /// Encodes as little-endian CDR with the encapsulation header, in a new exactly-sized
    /// buffer. Fails when [`check`](Self::check) does.
    fn encode_cdr(&self) -> Result<Vec<u8>, CdrError> {
        let mut out = Vec::with_capacity(self.encoded_len()?);
        self.encode_cdr_into(&mut out)?;
        Ok(out)
    }

    /// Clears `out` and encodes into it (reuse one buffer to avoid allocating). On error
    /// `out` is left empty.
    fn encode_cdr_into(&self, out: &mut Vec<u8>) -> Result<(), CdrError> {
        out.clear();
        let written = self.write(&mut CdrWriter::new(out, Self::LIMITS));
        if written.is_err() {
            out.clear();
        }
        written
    }

    /// Decodes CDR (little- or big-endian encapsulation, up to
    /// [`MAX_TRAILING_PADDING`] trailing bytes); see the [`ros2`](crate::ros2) module docs
    /// for what is refused.
    fn decode_cdr(bytes: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::start(bytes, Self::LIMITS)?;
        let value = Self::read(&mut r)?;
        r.finish()?;
        Ok(value)
    }
}
