//! Sans-IO decoder for spacenavd's AF_UNIX protocol v0.
//!
//! The client sends nothing; the daemon writes 32-byte records of eight native-endian
//! `i32`: type 0 motion `[x, y, z, rx, ry, rz, period_ms]`, 1 button press `[button]`,
//! 2 button release `[button]`. Other types are ignored. The socket is a stream, so
//! records arrive split or merged at any byte boundary.

/// Bytes in one spacenavd record.
pub const SPNAV_RECORD_BYTES: usize = 32;

/// One event from spacenavd.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SpnavEvent {
    /// Current deflection of the cap in raw counts (all zero when released) and the
    /// daemon's time since the previous motion event.
    Motion {
        /// Translation counts `[x, y, z]`.
        translation: [i32; 3],
        /// Rotation counts `[rx, ry, rz]`.
        rotation: [i32; 3],
        /// Milliseconds since the previous motion event, as the daemon reports it.
        period_ms: i32,
    },
    /// A button went down.
    ButtonPress(i32),
    /// A button went up.
    ButtonRelease(i32),
}

/// Reassembles spacenavd records from stream chunks, so the socket shell stays thin and
/// the protocol can be tested without a daemon.
#[derive(Clone, Debug, Default)]
pub struct SpnavDecoder {
    pending: Vec<u8>,
}

impl SpnavDecoder {
    /// A decoder with nothing buffered.
    pub fn new() -> Self {
        Self::default()
    }

    /// Feeds bytes read from the socket; returns the events they complete, in order.
    /// A partial record stays buffered (at most 31 bytes) until the rest arrives.
    pub fn push(&mut self, bytes: &[u8]) -> Vec<SpnavEvent> {
        self.pending.extend_from_slice(bytes);
        let whole = self.pending.len() / SPNAV_RECORD_BYTES * SPNAV_RECORD_BYTES;
        let events = self.pending[..whole]
            .chunks_exact(SPNAV_RECORD_BYTES)
            .filter_map(decode_record)
            .collect();
        self.pending.drain(..whole);
        events
    }

    /// Bytes of an incomplete record waiting for the rest.
    pub fn buffered(&self) -> usize {
        self.pending.len()
    }
}

fn decode_record(record: &[u8]) -> Option<SpnavEvent> {
    let mut words = [0i32; 8];
    for (word, bytes) in words.iter_mut().zip(record.chunks_exact(4)) {
        let mut raw = [0u8; 4];
        raw.copy_from_slice(bytes);
        *word = i32::from_ne_bytes(raw);
    }
    match words[0] {
        0 => Some(SpnavEvent::Motion {
            translation: [words[1], words[2], words[3]],
            rotation: [words[4], words[5], words[6]],
            period_ms: words[7],
        }),
        1 => Some(SpnavEvent::ButtonPress(words[1])),
        2 => Some(SpnavEvent::ButtonRelease(words[1])),
        _ => None,
    }
}

/// Encodes one record as spacenavd would write it (for tests, simulators and demos).
pub fn encode_record(kind: i32, values: [i32; 7]) -> [u8; SPNAV_RECORD_BYTES] {
    let mut out = [0u8; SPNAV_RECORD_BYTES];
    let words = std::iter::once(kind).chain(values);
    for (slot, word) in out.chunks_exact_mut(4).zip(words) {
        slot.copy_from_slice(&word.to_ne_bytes());
    }
    out
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;

    #[test]
    fn reassembles_records_split_at_odd_boundaries() {
        let mut stream = Vec::new();
        stream.extend(encode_record(0, [10, -20, 30, 1, 2, 3, 16]));
        stream.extend(encode_record(1, [0, 0, 0, 0, 0, 0, 0]));
        let mut dec = SpnavDecoder::new();
        let mut events = dec.push(&stream[..5]);
        assert!(events.is_empty());
        assert_eq!(dec.buffered(), 5);
        events.extend(dec.push(&stream[5..45]));
        assert_eq!(events.len(), 1);
        events.extend(dec.push(&stream[45..]));
        assert_eq!(dec.buffered(), 0);
        assert_eq!(
            events,
            vec![
                SpnavEvent::Motion {
                    translation: [10, -20, 30],
                    rotation: [1, 2, 3],
                    period_ms: 16
                },
                SpnavEvent::ButtonPress(0),
            ]
        );
    }

    #[test]
    fn unknown_types_are_ignored_and_zero_motion_decodes() {
        let mut stream = Vec::new();
        stream.extend(encode_record(7, [1, 2, 3, 4, 5, 6, 7]));
        stream.extend(encode_record(-1, [0; 7]));
        stream.extend(encode_record(0, [0; 7]));
        stream.extend(encode_record(2, [1, 0, 0, 0, 0, 0, 0]));
        let events = SpnavDecoder::new().push(&stream);
        assert_eq!(
            events,
            vec![
                SpnavEvent::Motion {
                    translation: [0; 3],
                    rotation: [0; 3],
                    period_ms: 0
                },
                SpnavEvent::ButtonRelease(1),
            ]
        );
    }
}
