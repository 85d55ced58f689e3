//! Length-prefixed frames, one [`Message`] each.
//!
//! ```text
//! offset  size  field
//! 0       2     magic "TE" (0x54 0x45)
//! 2       1     wire version (WIRE_VERSION = 1)
//! 3       1     flags, reserved, must be 0
//! 4       4     payload length n, u32 little-endian, n <= MAX_PAYLOAD_LEN
//! 8       n     payload: the postcard encoding of one Message
//! ```
//!
//! The header is checked before any payload byte is buffered, so a hostile length costs
//! nothing. After a decode error the stream is out of step: the caller closes it.

use crate::error::{DecodeError, EncodeError};
use crate::messages::Message;
use crate::validate::Validate;

/// The two bytes every frame starts with.
pub const MAGIC: [u8; 2] = *b"TE";
/// Version of the framing and encoding rules (the message set has its own
/// [`crate::PROTOCOL_VERSION`], checked in the handshake).
pub const WIRE_VERSION: u8 = 1;
/// Header size in bytes.
pub const HEADER_LEN: usize = 8;
/// Largest payload a frame may carry: 1 MiB, room for a plan of 10,000 waypoints.
pub const MAX_PAYLOAD_LEN: u32 = 1 << 20;

/// A parsed, checked frame header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameHeader {
    /// Payload length in bytes, already checked against [`MAX_PAYLOAD_LEN`].
    pub payload_len: u32,
}

impl FrameHeader {
    /// Checks magic, version, flags and length.
    pub fn parse(bytes: &[u8; HEADER_LEN]) -> Result<FrameHeader, DecodeError> {
        let [m0, m1, version, flags, l0, l1, l2, l3] = *bytes;
        if [m0, m1] != MAGIC {
            return Err(DecodeError::BadMagic { found: [m0, m1] });
        }
        if version != WIRE_VERSION {
            return Err(DecodeError::UnsupportedVersion {
                found: version,
                supported: WIRE_VERSION,
            });
        }
        if flags != 0 {
            return Err(DecodeError::ReservedFlags { found: flags });
        }
        let payload_len = u32::from_le_bytes([l0, l1, l2, l3]);
        if payload_len > MAX_PAYLOAD_LEN {
            return Err(DecodeError::TooLarge {
                announced: payload_len,
                max: MAX_PAYLOAD_LEN,
            });
        }
        Ok(FrameHeader { payload_len })
    }

    /// The header's eight bytes.
    pub fn to_bytes(self) -> [u8; HEADER_LEN] {
        let [l0, l1, l2, l3] = self.payload_len.to_le_bytes();
        let [m0, m1] = MAGIC;
        [m0, m1, WIRE_VERSION, 0, l0, l1, l2, l3]
    }

    /// Payload length as a `usize`.
    pub fn payload_len(self) -> usize {
        // MAX_PAYLOAD_LEN fits every platform's usize.
        self.payload_len as usize
    }
}

/// Validates and encodes one message as a complete frame.
pub fn encode_frame(message: &Message) -> Result<Vec<u8>, EncodeError> {
    message.validate()?;
    let mut frame = vec![0u8; HEADER_LEN];
    frame = postcard::to_extend(message, frame)?;
    let len = frame.len() - HEADER_LEN;
    let payload_len = u32::try_from(len)
        .ok()
        .filter(|&n| n <= MAX_PAYLOAD_LEN)
        .ok_or(EncodeError::TooLarge {
            len,
            max: MAX_PAYLOAD_LEN,
        })?;
    let header = FrameHeader { payload_len }.to_bytes();
    if let Some(head) = frame.get_mut(..HEADER_LEN) {
        head.copy_from_slice(&header);
    }
    Ok(frame)
}

/// Decodes a payload (the bytes after the header): exactly one valid message, no trailing bytes.
pub fn decode_payload(payload: &[u8]) -> Result<Message, DecodeError> {
    let (message, rest) = postcard::take_from_bytes::<Message>(payload)?;
    if !rest.is_empty() {
        return Err(DecodeError::TrailingBytes { extra: rest.len() });
    }
    message.validate()?;
    Ok(message)
}

/// Decodes the first frame in `bytes`; returns the message and how many bytes it used.
pub fn decode_frame(bytes: &[u8]) -> Result<(Message, usize), DecodeError> {
    let header = split_header(bytes)?;
    let end = HEADER_LEN + header.payload_len();
    let payload = bytes.get(HEADER_LEN..end).ok_or(DecodeError::Truncated {
        needed: end,
        have: bytes.len(),
    })?;
    Ok((decode_payload(payload)?, end))
}

fn split_header(bytes: &[u8]) -> Result<FrameHeader, DecodeError> {
    let head: &[u8; HEADER_LEN] = bytes
        .get(..HEADER_LEN)
        .and_then(|h| h.try_into().ok())
        .ok_or(DecodeError::Truncated {
            needed: HEADER_LEN,
            have: bytes.len(),
        })?;
    FrameHeader::parse(head)
}

/// What one [`FrameDecoder::push`] produced.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Decoded {
    /// Complete messages, in stream order.
    pub messages: Vec<Message>,
    /// The error that stopped decoding, if one did.
    pub error: Option<DecodeError>,
}

impl Decoded {
    /// The messages if no error occurred, else the error.
    pub fn into_result(self) -> Result<Vec<Message>, DecodeError> {
        match self.error {
            None => Ok(self.messages),
            Some(error) => Err(error),
        }
    }
}

/// Incremental decoder for a byte stream that arrives in arbitrary pieces.
///
/// It buffers at most one frame (header plus [`MAX_PAYLOAD_LEN`]); a bad header is reported
/// as soon as its eight bytes are in, before any payload is buffered.
#[derive(Debug, Default)]
pub struct FrameDecoder {
    buffer: Vec<u8>,
}

impl FrameDecoder {
    /// An empty decoder.
    pub fn new() -> FrameDecoder {
        FrameDecoder::default()
    }

    /// Feeds bytes and returns every complete message they finish, in order, plus the
    /// error that stopped decoding, if any. Messages before an error are kept (an e-stop
    /// followed by garbage still counts); after an error the stream is out of step and the
    /// caller should close it.
    pub fn push(&mut self, mut bytes: &[u8]) -> Decoded {
        let mut messages = Vec::new();
        let error = loop {
            let wanted = match self.wanted() {
                Ok(wanted) => wanted,
                Err(error) => break Some(error),
            };
            if self.buffer.len() >= HEADER_LEN && self.buffer.len() == wanted {
                let decoded = decode_frame(&self.buffer);
                self.buffer.clear();
                match decoded {
                    Ok((message, _)) => messages.push(message),
                    Err(error) => break Some(error),
                }
                continue;
            }
            if bytes.is_empty() {
                break None;
            }
            let take = (wanted - self.buffer.len()).min(bytes.len());
            let (now, later) = bytes.split_at(take);
            self.buffer.extend_from_slice(now);
            bytes = later;
        };
        Decoded { messages, error }
    }

    /// Bytes buffered towards the next frame.
    pub fn buffered(&self) -> usize {
        self.buffer.len()
    }

    /// How many bytes the current frame needs in total (header only until it is complete).
    fn wanted(&self) -> Result<usize, DecodeError> {
        if self.buffer.len() < HEADER_LEN {
            return Ok(HEADER_LEN);
        }
        Ok(HEADER_LEN + split_header(&self.buffer)?.payload_len())
    }
}
