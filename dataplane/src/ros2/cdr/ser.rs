//! [`CdrWriter`]: appends little-endian XCDR1 to a buffer, or only counts the bytes.

use super::{CDR_LE, CdrError, CdrLimits, FieldFault, StringFault};

/// Little-endian XCDR1 writer. Created by [`CdrMessage`](super::CdrMessage)'s encoders;
/// [`CdrType::write`](super::CdrType::write) implementations append through it.
///
/// Without a buffer it only counts: [`CdrMessage::encoded_len`](super::CdrMessage::encoded_len)
/// runs the same code as the encoder, so the size and the checks cannot drift apart.
#[derive(Debug)]
pub struct CdrWriter<'a> {
    /// Where the bytes go; `None` when only counting.
    out: Option<&'a mut Vec<u8>>,
    /// Bytes written after the encapsulation header: the alignment origin is 0.
    position: usize,
    limits: CdrLimits,
}

impl<'a> CdrWriter<'a> {
    /// A writer appending to `out`, starting with the [`CDR_LE`] encapsulation header.
    pub(crate) fn new(out: &'a mut Vec<u8>, limits: CdrLimits) -> CdrWriter<'a> {
        out.extend_from_slice(&CDR_LE);
        CdrWriter {
            out: Some(out),
            position: 0,
            limits,
        }
    }

    /// A writer that writes nothing and counts the bytes it would write.
    pub(crate) fn counting(limits: CdrLimits) -> CdrWriter<'static> {
        CdrWriter {
            out: None,
            position: 0,
            limits,
        }
    }

    /// Bytes written so far after the encapsulation header.
    pub fn position(&self) -> usize {
        self.position
    }

    /// The limits of the message being written.
    pub fn limits(&self) -> CdrLimits {
        self.limits
    }

    /// Zero padding up to a multiple of `alignment` (a power of two).
    fn align(&mut self, alignment: usize) {
        let padding = self.position.next_multiple_of(alignment) - self.position;
        if let Some(out) = self.out.as_deref_mut() {
            out.extend(std::iter::repeat_n(0u8, padding));
        }
        self.position += padding;
    }

    /// Appends `bytes` with no alignment.
    pub fn raw(&mut self, bytes: &[u8]) {
        if let Some(out) = self.out.as_deref_mut() {
            out.extend_from_slice(bytes);
        }
        self.position += bytes.len();
    }

    /// Appends a primitive of `N` bytes, given little-endian, aligned to `N`.
    pub fn primitive<const N: usize>(&mut self, little_endian: [u8; N]) {
        self.align(N);
        self.raw(&little_endian);
    }

    /// Appends a `string`: `uint32` length counting the NUL, the bytes, a NUL. Refuses a
    /// string longer than [`CdrLimits::max_string_len`] or containing NUL.
    pub fn string(&mut self, text: &str) -> Result<(), CdrError> {
        let bad = |fault| Err(CdrError::field_fault(FieldFault::BadString(fault)));
        let max = self.limits.max_string_len;
        let len = text.len();
        let Some(wire_len) = (len <= max).then(|| u32::try_from(len + 1).ok()).flatten() else {
            return bad(StringFault::TooLong { len, max });
        };
        if text.as_bytes().contains(&0) {
            return bad(StringFault::InteriorNul);
        }
        self.primitive(wire_len.to_le_bytes());
        self.raw(text.as_bytes());
        self.raw(&[0]);
        Ok(())
    }

    /// Appends a sequence's `uint32` element count. Refuses more than
    /// [`CdrLimits::max_sequence_len`].
    pub fn sequence_len(&mut self, len: usize) -> Result<(), CdrError> {
        let max = self.limits.max_sequence_len;
        match u32::try_from(len) {
            Ok(count) if len <= max => {
                self.primitive(count.to_le_bytes());
                Ok(())
            }
            _ => Err(CdrError::field_fault(FieldFault::SequenceTooLong {
                len,
                max,
            })),
        }
    }
}
