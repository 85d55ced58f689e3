//! Frames over a QUIC stream: read the 8-byte header, check it, then read exactly the
//! announced payload. The header check happens before any payload buffer is allocated,
//! and the buffer grows with the bytes that actually arrive (64 KiB at a time), so a
//! hostile length costs at most one chunk.

use quinn::{RecvStream, SendStream};
use teleecho_protocol::frame::{FrameHeader, HEADER_LEN, decode_payload};
use teleecho_protocol::{DecodeError, Message, encode_frame};

/// How far ahead of the received bytes the payload buffer may grow.
const READ_CHUNK: usize = 64 * 1024;

use crate::error::LinkError;

/// Reads messages from a stream.
#[derive(Debug)]
pub struct FrameReader {
    stream: RecvStream,
    payload: Vec<u8>,
}

impl FrameReader {
    /// Wraps the receiving half of the control stream.
    pub fn new(stream: RecvStream) -> FrameReader {
        FrameReader {
            stream,
            payload: Vec::new(),
        }
    }

    /// The next message; `Ok(None)` when the peer finished the stream cleanly between frames.
    /// A stream that ends inside a frame is a [`DecodeError::Truncated`] frame.
    pub async fn next(&mut self) -> Result<Option<Message>, LinkError> {
        let mut header = [0u8; HEADER_LEN];
        match self.stream.read_exact(&mut header).await {
            Ok(()) => {}
            Err(quinn::ReadExactError::FinishedEarly(0)) => return Ok(None),
            Err(quinn::ReadExactError::FinishedEarly(have)) => {
                return Err(DecodeError::Truncated {
                    needed: HEADER_LEN,
                    have,
                }
                .into());
            }
            Err(quinn::ReadExactError::ReadError(e)) => {
                return Err(LinkError::Stream(e.to_string()));
            }
        }
        let header = FrameHeader::parse(&header)?;
        let wanted = header.payload_len();
        self.payload.clear();
        while self.payload.len() < wanted {
            let have = self.payload.len();
            let chunk = (wanted - have).min(READ_CHUNK);
            self.payload.resize(have + chunk, 0);
            let target = self.payload.get_mut(have..).unwrap_or_default();
            match self.stream.read_exact(target).await {
                Ok(()) => {}
                Err(quinn::ReadExactError::FinishedEarly(got)) => {
                    return Err(DecodeError::Truncated {
                        needed: HEADER_LEN + wanted,
                        have: HEADER_LEN + have + got,
                    }
                    .into());
                }
                Err(quinn::ReadExactError::ReadError(e)) => {
                    return Err(LinkError::Stream(e.to_string()));
                }
            }
        }
        Ok(Some(decode_payload(&self.payload)?))
    }
}

/// Writes messages to a stream.
#[derive(Debug)]
pub struct FrameWriter {
    stream: SendStream,
}

impl FrameWriter {
    /// Wraps the sending half of the control stream.
    pub fn new(stream: SendStream) -> FrameWriter {
        FrameWriter { stream }
    }

    /// Encodes and sends one message.
    pub async fn send(&mut self, message: &Message) -> Result<(), LinkError> {
        let frame = encode_frame(message)?;
        self.send_raw(&frame).await
    }

    /// Sends bytes as they are (tests use this to put hostile frames on the wire).
    pub async fn send_raw(&mut self, bytes: &[u8]) -> Result<(), LinkError> {
        self.stream
            .write_all(bytes)
            .await
            .map_err(|e| LinkError::Stream(e.to_string()))
    }

    /// Waits until the peer has read everything up to the finish (or stopped the stream).
    pub async fn stopped(&mut self) {
        let _ = self.stream.stopped().await;
    }

    /// Finishes the stream (no more messages).
    pub fn finish(&mut self) -> Result<(), LinkError> {
        self.stream
            .finish()
            .map_err(|e| LinkError::Stream(e.to_string()))
    }
}
