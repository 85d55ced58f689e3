//! ROS 2 message types for the zenoh data plane, encoded as CDR so ROS 2 tools can read them.
//!
//! The ambulance publishes its high-rate telemetry (docs/wire.md, "Data plane (zenoh)") as
//! `geometry_msgs/msg/PoseStamped` and `geometry_msgs/msg/WrenchStamped`, byte for byte what
//! a ROS 2 Humble node would put on DDS; camera frames fit `sensor_msgs/msg/CompressedImage`
//! and `foxglove_msgs/msg/CompressedVideo`. This module has plain structs mirroring those
//! messages ([`messages`]) and one generic codec for all of them ([`cdr`]); nothing here
//! depends on a ROS install.
//!
//! # Design
//!
//! A message type is its struct definition inside [`ros_message!`](crate::ros_message),
//! its ROS type name and, where it has them, its limits and a type-level check. The macro
//! implements [`CdrType`] (field by field, in declaration order) and [`CdrMessage`] (the
//! whole-message `encode_cdr` / `decode_cdr`). Each field type implements [`CdrType`] once,
//! in [`cdr`]: the primitives, strings, `Vec<T>`, `[T; N]`, and every message struct.
//!
//! A trait of our own rather than a `serde` data format, because the strictness below is
//! the point of the codec and serde's model fights it: serde would accept `Option`,
//! enums and maps at compile time and fail at run time, where here a field of a type
//! without a CDR form does not compile; its `Vec<u8>` goes element by element unless every
//! field is annotated; its errors are strings from `Error::custom`, where ours are typed
//! and carry the field's path (`header.stamp.nanosec`); and per-type checks such as a
//! time's `nanosec < 1e9` would need a hand-written `Deserialize` each. The trait gives
//! `u8` a block-copy fast path for `uint8[]` through overridable slice methods, and one
//! writer both counts and writes, so the exact size, the checks and the bytes come from
//! the same code.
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
//! - A sequence `T[]` is a `uint32` element count then the elements; a fixed array `T[N]`
//!   is its elements alone. The [`cdr`] module docs list every type's wire form.
//!
//! # Strictness
//!
//! [`decode_cdr`](CdrMessage::decode_cdr) accepts exactly what
//! [`encode_cdr`](CdrMessage::encode_cdr) can produce, plus big-endian input and up to
//! [`MAX_TRAILING_PADDING`] trailing bytes (DDS implementations may pad a sample to a
//! multiple of 4). It refuses non-finite floats, a time with `nanosec >= 1e9`, a `bool`
//! byte other than 0 or 1, a string that is empty-length, unterminated, not UTF-8,
//! contains a NUL, or is longer than the message's [`CdrLimits::max_string_len`]
//! ([`MAX_FRAME_ID_LEN`] by default), and a sequence longer than
//! [`CdrLimits::max_sequence_len`] or than the remaining bytes can hold. The encoder
//! refuses the same values, so a message that encodes always decodes to an equal one.
//! Hostile bytes produce a [`CdrError`], never a panic, and never an allocation much
//! larger than the bytes themselves.

pub mod cdr;
pub mod messages;

#[cfg(test)]
mod tests;

pub use cdr::{
    CDR_BE, CDR_LE, CdrError, CdrLimits, CdrMessage, CdrReader, CdrType, CdrWriter,
    ENCAPSULATION_LEN, FieldFault, MAX_FRAME_ID_LEN, MAX_TRAILING_PADDING, StringFault,
};
pub use messages::{
    CompressedImage, CompressedVideo, Header, IMAGE_LIMITS, MAX_IMAGE_BYTES, Point, Pose,
    PoseStamped, Quaternion, Time, Vector3, Wrench, WrenchStamped,
};
