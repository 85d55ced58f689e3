//! What the codec refuses, both ways, and hostile bytes: every refusal is a typed
//! [`CdrError`] naming the field, never a panic.

use super::*;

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
        Err(bad("header.frame_id", StringFault::ZeroLength))
    );
    assert_eq!(
        PoseStamped::decode_cdr(&with_len(u32::MAX)),
        Err(bad(
            "header.frame_id",
            StringFault::TooLong {
                len: u32::MAX as usize - 1,
                max: MAX_FRAME_ID_LEN
            }
        ))
    );
    assert_eq!(
        PoseStamped::decode_cdr(&with_len(258)),
        Err(bad(
            "header.frame_id",
            StringFault::TooLong { len: 257, max: 256 }
        ))
    );
    // Length 5 ends the string on 'e', not NUL.
    assert_eq!(
        PoseStamped::decode_cdr(&with_len(5)),
        Err(bad("header.frame_id", StringFault::NotTerminated))
    );
    let mut b = POSE_BYTES;
    b[21] = b'!'; // overwrite the NUL terminator
    assert_eq!(
        PoseStamped::decode_cdr(&b),
        Err(bad("header.frame_id", StringFault::NotTerminated))
    );
    let mut b = POSE_BYTES;
    b[17] = 0;
    assert_eq!(
        PoseStamped::decode_cdr(&b),
        Err(bad("header.frame_id", StringFault::InteriorNul))
    );
    let mut b = POSE_BYTES;
    b[16] = 0xff;
    assert_eq!(
        PoseStamped::decode_cdr(&b),
        Err(bad("header.frame_id", StringFault::NotUtf8))
    );
}

#[test]
fn encoder_refuses_what_decoder_refuses() {
    let mut buf = vec![1, 2, 3];
    let mut pose = sample_pose();
    pose.pose.orientation.w = f64::NAN;
    assert_eq!(
        pose.encode_cdr_into(&mut buf),
        Err(bad("pose.orientation.w", FieldFault::NonFinite))
    );
    assert!(buf.is_empty());

    let mut wrench = sample_wrench();
    wrench.wrench.force.z = f64::INFINITY;
    assert_eq!(
        wrench.encode_cdr(),
        Err(bad("wrench.force.z", FieldFault::NonFinite))
    );

    let mut wrench = sample_wrench();
    wrench.header.stamp.nanosec = 1_000_000_000;
    assert_eq!(
        wrench.encode_cdr(),
        Err(bad(
            "header.stamp.nanosec",
            FieldFault::BadNanosec {
                nanosec: 1_000_000_000
            }
        ))
    );

    let mut wrench = sample_wrench();
    wrench.header.frame_id = "x".repeat(MAX_FRAME_ID_LEN + 1).into();
    assert_eq!(
        wrench.encode_cdr(),
        Err(bad(
            "header.frame_id",
            StringFault::TooLong { len: 257, max: 256 }
        ))
    );
    wrench.header.frame_id = "a\0b".into();
    assert_eq!(
        wrench.encode_cdr(),
        Err(bad("header.frame_id", StringFault::InteriorNul))
    );
}

#[test]
fn decoder_refuses_non_finite_and_bad_nanosec() {
    let mut b = POSE_BYTES;
    b[4 + 32..4 + 40].copy_from_slice(&f64::NAN.to_le_bytes());
    assert_eq!(
        PoseStamped::decode_cdr(&b),
        Err(bad("pose.position.y", FieldFault::NonFinite))
    );
    let mut b = WRENCH_BYTES;
    b[4 + 64..4 + 72].copy_from_slice(&f64::NEG_INFINITY.to_le_bytes());
    assert_eq!(
        WrenchStamped::decode_cdr(&b),
        Err(bad("wrench.torque.z", FieldFault::NonFinite))
    );
    let mut b = WRENCH_BYTES;
    b[8..12].copy_from_slice(&1_000_000_000u32.to_le_bytes());
    assert_eq!(
        WrenchStamped::decode_cdr(&b),
        Err(bad(
            "header.stamp.nanosec",
            FieldFault::BadNanosec {
                nanosec: 1_000_000_000
            }
        ))
    );
}

/// Decodes `bytes` as every message type; whatever decodes re-encodes to bytes that
/// decode to the same message (the fuzz target's contract).
fn decode_as_every_type(bytes: &[u8]) {
    fn one<M: CdrMessage + PartialEq + std::fmt::Debug>(bytes: &[u8]) {
        if let Ok(message) = M::decode_cdr(bytes) {
            let again = message.encode_cdr().unwrap();
            assert_eq!(M::decode_cdr(&again).unwrap(), message, "{bytes:02x?}");
        }
    }
    one::<PoseStamped>(bytes);
    one::<WrenchStamped>(bytes);
    one::<CompressedImage>(bytes);
    one::<CompressedVideo>(bytes);
    one::<Header>(bytes);
    one::<Time>(bytes);
}

/// Cheap deterministic fuzzing: random bytes and random single-byte corruptions of valid
/// messages never panic, and whatever decodes round-trips.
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
        decode_as_every_type(&bytes);
    }
    for base in [
        &POSE_BYTES[..],
        &WRENCH_BYTES[..],
        &POSE_BYTES_BE[..],
        &images::IMAGE_BYTES[..],
        &images::VIDEO_BYTES[..],
    ] {
        for i in 0..base.len() {
            for _ in 0..8 {
                let mut bytes = base.to_vec();
                bytes[i] = next() as u8;
                decode_as_every_type(&bytes);
            }
        }
    }
}

/// A hostile count or length is refused from the bytes at hand, before anything the size
/// of the count is allocated: over the limit it is `SequenceTooLong`, under it but past
/// the end it is `Truncated`.
#[test]
fn hostile_lengths_allocate_nothing() {
    let with_count = |count: u32| {
        let mut b = images::IMAGE_BYTES.to_vec();
        b[4 + 32..4 + 36].copy_from_slice(&count.to_le_bytes());
        b
    };
    assert_eq!(
        CompressedImage::decode_cdr(&with_count(u32::MAX)),
        Err(bad(
            "data",
            FieldFault::SequenceTooLong {
                len: u32::MAX as usize,
                max: MAX_IMAGE_BYTES
            }
        ))
    );
    let at_limit = u32::try_from(MAX_IMAGE_BYTES).unwrap();
    assert_eq!(
        CompressedImage::decode_cdr(&with_count(at_limit)),
        Err(CdrError::Truncated {
            needed: 4 + 36 + MAX_IMAGE_BYTES,
            len: images::IMAGE_BYTES.len()
        })
    );
    // One byte more than the message has.
    assert!(matches!(
        CompressedImage::decode_cdr(&with_count(5)),
        Err(CdrError::Truncated { .. })
    ));
    // A string length beyond the limit is refused before its bytes are looked for.
    let mut b = POSE_BYTES.to_vec();
    b[12..16].copy_from_slice(&0x8000_0000u32.to_le_bytes());
    assert_eq!(
        PoseStamped::decode_cdr(&b),
        Err(bad(
            "header.frame_id",
            StringFault::TooLong {
                len: 0x7fff_ffff,
                max: MAX_FRAME_ID_LEN
            }
        ))
    );
}
