//! [`CdrReader`]: reads XCDR1 of either byte order, bounds-checked, never panicking.

use super::{
    CdrError, CdrLimits, ENCAPSULATION_LEN, FieldFault, MAX_TRAILING_PADDING, StringFault,
};

/// XCDR1 reader over the bytes after the encapsulation header. Created by
/// [`CdrMessage::decode_cdr`](super::CdrMessage::decode_cdr);
/// [`CdrType::read`](super::CdrType::read) implementations read through it.
///
/// Every read is bounds-checked and returns [`CdrError::Truncated`] past the end; nothing
/// is allocated for a length field before the bytes it announces are known to be there.
#[derive(Debug)]
pub struct CdrReader<'a> {
    body: &'a [u8],
    /// Next byte to read in `body`: the alignment origin is 0.
    position: usize,
    big_endian: bool,
    limits: CdrLimits,
}

impl<'a> CdrReader<'a> {
    /// Reads the encapsulation header: `00 01` (little-endian) or `00 00` (big-endian),
    /// the two option bytes ignored.
    pub(crate) fn start(bytes: &'a [u8], limits: CdrLimits) -> Result<CdrReader<'a>, CdrError> {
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
        Ok(CdrReader {
            body,
            position: 0,
            big_endian,
            limits,
        })
    }

    /// The limits of the message being read.
    pub fn limits(&self) -> CdrLimits {
        self.limits
    }

    /// Bytes left after the current position.
    pub fn remaining(&self) -> usize {
        self.body.len().saturating_sub(self.position)
    }

    fn truncated(&self, needed_in_body: usize) -> CdrError {
        CdrError::Truncated {
            needed: ENCAPSULATION_LEN.saturating_add(needed_in_body),
            len: ENCAPSULATION_LEN + self.body.len(),
        }
    }

    /// The next `n` bytes, after skipping padding to a multiple of `alignment`.
    fn take(&mut self, n: usize, alignment: usize) -> Result<&'a [u8], CdrError> {
        let start = self.position.next_multiple_of(alignment);
        let end = start.saturating_add(n);
        let bytes = self
            .body
            .get(start..end)
            .ok_or_else(|| self.truncated(end))?;
        self.position = end;
        Ok(bytes)
    }

    /// The next `n` bytes with no alignment.
    pub fn raw(&mut self, n: usize) -> Result<&'a [u8], CdrError> {
        self.take(n, 1)
    }

    /// The next primitive of `N` bytes, aligned to `N`, returned in little-endian order
    /// whatever the message's byte order.
    pub fn primitive<const N: usize>(&mut self) -> Result<[u8; N], CdrError> {
        let mut array = [0u8; N];
        array.copy_from_slice(self.take(N, N)?);
        if self.big_endian {
            array.reverse();
        }
        Ok(array)
    }

    fn u32(&mut self) -> Result<u32, CdrError> {
        self.primitive().map(u32::from_le_bytes)
    }

    /// A `string`: refuses length 0, more than [`CdrLimits::max_string_len`] bytes (before
    /// reading them), a missing terminator, an interior NUL and non-UTF-8 bytes.
    pub fn string(&mut self) -> Result<String, CdrError> {
        let bad = |fault| Err(CdrError::field_fault(FieldFault::BadString(fault)));
        let len = usize::try_from(self.u32()?).unwrap_or(usize::MAX);
        let Some(text_len) = len.checked_sub(1) else {
            return bad(StringFault::ZeroLength);
        };
        let max = self.limits.max_string_len;
        if text_len > max {
            return bad(StringFault::TooLong { len: text_len, max });
        }
        let Some((&0, text)) = self.take(len, 1)?.split_last() else {
            return bad(StringFault::NotTerminated);
        };
        if text.contains(&0) {
            return bad(StringFault::InteriorNul);
        }
        match std::str::from_utf8(text) {
            Ok(text) => Ok(text.to_owned()),
            Err(_) => bad(StringFault::NotUtf8),
        }
    }

    /// A sequence's element count: refuses more than [`CdrLimits::max_sequence_len`], and
    /// more elements of at least `min_element_len` bytes than the remaining bytes hold.
    pub fn sequence_len(&mut self, min_element_len: usize) -> Result<usize, CdrError> {
        let len = usize::try_from(self.u32()?).unwrap_or(usize::MAX);
        let max = self.limits.max_sequence_len;
        if len > max {
            return Err(CdrError::field_fault(FieldFault::SequenceTooLong {
                len,
                max,
            }));
        }
        let needed = len.saturating_mul(min_element_len);
        if needed > self.remaining() {
            return Err(self.truncated(self.position.saturating_add(needed)));
        }
        Ok(len)
    }

    /// Ends the message: at most [`MAX_TRAILING_PADDING`] bytes may follow the last field.
    pub(crate) fn finish(self) -> Result<(), CdrError> {
        match self.remaining() {
            count if count > MAX_TRAILING_PADDING => Err(CdrError::TrailingBytes { count }),
            _ => Ok(()),
        }
    }
}
