//! Typed codec errors. Decoding never panics and never allocates beyond the frame limit:
//! every malformed input maps to one of these.

use crate::validate::ValidationError;

/// Why bytes could not be decoded into a [`crate::Message`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DecodeError {
    /// Fewer bytes than the header or the announced payload needs.
    #[error("truncated frame: need {needed} bytes, have {have}")]
    Truncated {
        /// Bytes needed to go on.
        needed: usize,
        /// Bytes available.
        have: usize,
    },
    /// The frame does not start with the `TE` magic: not a TeleEcho stream, or framing lost.
    #[error("bad magic {found:02x?}: not a TeleEcho control frame")]
    BadMagic {
        /// The two bytes found.
        found: [u8; 2],
    },
    /// The frame's wire version is not one this build speaks.
    #[error("wire version {found} not supported (this build speaks {supported})")]
    UnsupportedVersion {
        /// Version byte found.
        found: u8,
        /// Version this build speaks.
        supported: u8,
    },
    /// Reserved header flags were set.
    #[error("reserved flags {found:#04x} set")]
    ReservedFlags {
        /// Flag byte found.
        found: u8,
    },
    /// The announced payload is larger than [`crate::MAX_PAYLOAD_LEN`]; nothing was allocated.
    #[error("frame payload of {announced} bytes exceeds the {max}-byte limit")]
    TooLarge {
        /// Announced length.
        announced: u32,
        /// The limit.
        max: u32,
    },
    /// The payload is not a valid encoding of a message.
    #[error("malformed payload: {0}")]
    Malformed(#[from] postcard::Error),
    /// The payload decoded but left bytes over.
    #[error("{extra} trailing bytes after the message")]
    TrailingBytes {
        /// Bytes left over.
        extra: usize,
    },
    /// The payload decoded into a message with a meaningless value.
    #[error("invalid message: {0}")]
    Invalid(#[from] ValidationError),
}

/// Why a message could not be encoded. Encoding refuses what decoding would refuse, so a
/// side never puts a frame on the wire that its peer must reject.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EncodeError {
    /// The message holds a meaningless value.
    #[error("invalid message: {0}")]
    Invalid(#[from] ValidationError),
    /// The encoded message exceeds [`crate::MAX_PAYLOAD_LEN`].
    #[error("encoded message of {len} bytes exceeds the {max}-byte frame limit")]
    TooLarge {
        /// Encoded length.
        len: usize,
        /// The limit.
        max: u32,
    },
    /// The serializer failed (it cannot for these types, but the error is not swallowed).
    #[error("serializer failed: {0}")]
    Serialize(#[from] postcard::Error),
}
