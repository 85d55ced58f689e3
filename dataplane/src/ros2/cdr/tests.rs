//! The generic codec on types defined here with [`ros_message!`](crate::ros_message)
//! alone: alignment of every field kind, nested paths in errors, limits, random round
//! trips. (The real message types are tested in `ros2/tests/`.)
#![allow(clippy::indexing_slicing, clippy::unwrap_used, reason = "tests")]

use std::borrow::Cow;

use super::*;
use crate::ros_message;
use crate::ros2::{Header, Point, Time};

ros_message! {
    /// Every kind of field the codec has, each after a `uint8` so its alignment shows.
    #[derive(Debug, Clone, PartialEq, Default)]
    struct AllKinds {
        flag: bool,
        i8v: i8,
        u8v: u8,
        i16v: i16,
        u16v: u16,
        i32v: i32,
        u32v: u32,
        i64v: i64,
        u64v: u64,
        f32v: f32,
        f64v: f64,
        text: String,
        bytes: Vec<u8>,
        doubles: Vec<f64>,
        names: Vec<Cow<'static, str>>,
        matrix: [f64; 9],
        quad: [u8; 4],
        stamp: Time,
        points: Vec<Point>,
        end: u8,
    }
    type_name = "teleecho_test_msgs/msg/AllKinds";
}

ros_message! {
    /// `uint8 a`, `float64[] b`, `uint8 c`: where an empty sequence's padding goes.
    #[derive(Debug, Clone, PartialEq, Default)]
    struct Gap {
        a: u8,
        b: Vec<f64>,
        c: u8,
    }
    type_name = "teleecho_test_msgs/msg/Gap";
}

ros_message! {
    /// A sequence with a small limit of its own.
    #[derive(Debug, Clone, PartialEq, Default)]
    struct Small {
        names: Vec<String>,
    }
    type_name = "teleecho_test_msgs/msg/Small";
    limits = CdrLimits { max_string_len: 4, max_sequence_len: 2 };
}

fn bad(field: &str, fault: impl Into<FieldFault>) -> CdrError {
    CdrError::BadField {
        field: field.to_owned(),
        fault: fault.into(),
    }
}

/// rosbags 0.11.9 writes these bytes for `Gap { a: 1, b: [], c: 2 }` and
/// `Gap { a: 1, b: [1.0], c: 2 }`: padding before a `float64` element only when there is one.
#[test]
fn empty_sequences_have_no_element_padding() {
    let empty = Gap {
        a: 1,
        b: vec![],
        c: 2,
    };
    #[rustfmt::skip]
    let want = [0, 1, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 2];
    assert_eq!(empty.encode_cdr().unwrap(), want);
    assert_eq!(Gap::decode_cdr(&want).unwrap(), empty);
    let one = Gap {
        a: 1,
        b: vec![1.0],
        c: 2,
    };
    #[rustfmt::skip]
    let want = [
        0, 1, 0, 0,
        1, 0, 0, 0,             // 0: a, padding
        1, 0, 0, 0,             // 4: count 1
        0, 0, 0, 0, 0, 0, 0xf0, 0x3f, // 8: 1.0
        2,                      // 16: c
    ];
    assert_eq!(one.encode_cdr().unwrap(), want);
    assert_eq!(Gap::decode_cdr(&want).unwrap(), one);
}

/// Each primitive after a `uint8` is padded to its own size; the offsets follow from the
/// rules alone.
#[test]
fn every_primitive_is_aligned_to_its_size() {
    let value = AllKinds {
        flag: true,
        i8v: -2,
        u8v: 3,
        i16v: -4,
        u16v: 5,
        i32v: -6,
        u32v: 7,
        i64v: -8,
        u64v: 9,
        f32v: 1.5,
        f64v: -2.25,
        ..AllKinds::default()
    };
    let bytes = value.encode_cdr().unwrap();
    let body = &bytes[4..];
    assert_eq!(body[..3], [1, 0xfe, 3]); // bool, int8, uint8: no padding
    assert_eq!(body[3], 0); // padding to 4 for int16
    assert_eq!(body[4..8], [0xfc, 0xff, 5, 0]); // int16, uint16
    assert_eq!(body[8..16], [0xfa, 0xff, 0xff, 0xff, 7, 0, 0, 0]);
    assert_eq!(body[16..24], (-8i64).to_le_bytes());
    assert_eq!(body[24..32], 9u64.to_le_bytes());
    assert_eq!(body[32..36], 1.5f32.to_le_bytes());
    assert_eq!(body[36..40], [0; 4]); // padding to 40 for float64
    assert_eq!(body[40..48], (-2.25f64).to_le_bytes());
    assert_eq!(body[48..54], [1, 0, 0, 0, 0, 0]); // text: length 1, NUL
    assert_eq!(AllKinds::decode_cdr(&bytes).unwrap(), value);
}

#[test]
fn errors_name_the_field_from_the_root() {
    let mut value = AllKinds {
        points: vec![Point::default(); 3],
        ..AllKinds::default()
    };
    value.points[1].y = f64::NAN;
    assert_eq!(
        value.encode_cdr(),
        Err(bad("points[1].y", FieldFault::NonFinite))
    );
    value.points[1].y = 0.0;
    value.names = vec!["ok".into(), "a\0b".into()];
    assert_eq!(
        value.encode_cdr(),
        Err(bad("names[1]", StringFault::InteriorNul))
    );
    value.names.clear();
    value.matrix[8] = f64::INFINITY;
    assert_eq!(
        value.encode_cdr(),
        Err(bad("matrix[8]", FieldFault::NonFinite))
    );
    value.matrix[8] = 0.0;
    value.stamp.nanosec = 2_000_000_000;
    assert_eq!(
        value.encode_cdr(),
        Err(bad(
            "stamp.nanosec",
            FieldFault::BadNanosec {
                nanosec: 2_000_000_000
            }
        ))
    );
    value.stamp.nanosec = 0;
    let mut bytes = value.encode_cdr().unwrap();
    bytes[4] = 2;
    assert_eq!(
        AllKinds::decode_cdr(&bytes),
        Err(bad("flag", FieldFault::BadBool { value: 2 }))
    );
}

#[test]
fn per_message_limits_bind_both_ways() {
    let ok = Small {
        names: vec!["abcd".into(), String::new()],
    };
    let bytes = ok.encode_cdr().unwrap();
    assert_eq!(Small::decode_cdr(&bytes).unwrap(), ok);
    let three = Small {
        names: vec![String::new(); 3],
    };
    let too_many = bad("names", FieldFault::SequenceTooLong { len: 3, max: 2 });
    assert_eq!(three.encode_cdr(), Err(too_many.clone()));
    let mut bytes = bytes;
    bytes[4] = 3;
    assert_eq!(Small::decode_cdr(&bytes), Err(too_many));
    let long = Small {
        names: vec!["abcde".into()],
    };
    assert_eq!(
        long.encode_cdr(),
        Err(bad("names[0]", StringFault::TooLong { len: 5, max: 4 }))
    );
    // The same message as a default-limits type would take it: limits are per type.
    assert_eq!(CdrLimits::default(), CdrLimits::DEFAULT);
}

/// A count the remaining bytes cannot hold is refused before allocating: 2^16 points of
/// 24 bytes announced in a 20-byte message.
#[test]
fn counts_beyond_the_bytes_are_truncated_not_allocated() {
    let mut bytes = AllKinds::default().encode_cdr().unwrap();
    let points_at = bytes.len() - 1 - 4;
    bytes[points_at..points_at + 4].copy_from_slice(&(1u32 << 16).to_le_bytes());
    assert!(matches!(
        AllKinds::decode_cdr(&bytes),
        Err(CdrError::Truncated { needed, .. }) if needed >= (1 << 16) * 24
    ));
}

fn random_all_kinds(next: &mut impl FnMut() -> u64) -> AllKinds {
    let words = ["", "a", "ab", "abc", "probe_tip", "é", "日本"];
    let (a, b, c) = (next(), next(), next());
    let (f, g) = (next() as i64 as f64 * 1e-9, next() as i64 as f64 * 1e-300);
    AllKinds {
        flag: a & 1 == 1,
        i8v: a as i8,
        u8v: (a >> 8) as u8,
        i16v: (a >> 16) as i16,
        u16v: (a >> 32) as u16,
        i32v: b as i32,
        u32v: (b >> 32) as u32,
        i64v: c as i64,
        u64v: c.rotate_left(17),
        f32v: f as f32,
        f64v: g,
        text: words[(a % 7) as usize].repeat((b % 5) as usize),
        bytes: (0..c % 11).map(|i| (i * 37) as u8).collect(),
        doubles: (0..a % 4).map(|i| i as f64 - 1.5).collect(),
        names: (0..b % 4)
            .map(|i| Cow::Borrowed(words[(i as usize) % 7]))
            .collect(),
        matrix: std::array::from_fn(|i| i as f64 * 0.5),
        quad: (b as u32).to_le_bytes(),
        stamp: Time {
            sec: (c >> 8) as i32,
            nanosec: (a % 1_000_000_000) as u32,
        },
        points: (0..c % 3)
            .map(|i| Point {
                x: i as f64,
                y: -(i as f64),
                z: 0.25,
            })
            .collect(),
        end: 0x7e,
    }
}

/// Random values of every field kind round-trip through the generic codec, the counted
/// size equals the written size, and every strict prefix is refused as truncated.
#[test]
fn random_values_round_trip() {
    let mut state = 0x853c_49e6_748f_ea9b_u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let mut buf = Vec::new();
    for _ in 0..2_000 {
        let value = random_all_kinds(&mut next);
        value.encode_cdr_into(&mut buf).unwrap();
        assert_eq!(value.encoded_len(), Ok(buf.len()));
        assert_eq!(AllKinds::decode_cdr(&buf).unwrap(), value);
        let cut = (next() as usize) % buf.len();
        assert!(matches!(
            AllKinds::decode_cdr(&buf[..cut]),
            Err(CdrError::Truncated { .. })
        ));
    }
}

/// A nested message struct is encoded inside another exactly as on its own, realigned:
/// a `Header` inside any stamped message.
#[test]
fn structs_nest() {
    ros_message! {
        /// A header and one byte.
        #[derive(Debug, Clone, PartialEq, Default)]
        struct Tagged {
            header: Header,
            tag: u8,
        }
        type_name = "teleecho_test_msgs/msg/Tagged";
    }
    let tagged = Tagged {
        header: Header {
            stamp: Time { sec: 3, nanosec: 4 },
            frame_id: "abc".into(),
        },
        tag: 9,
    };
    let bytes = tagged.encode_cdr().unwrap();
    let header = tagged.header.encode_cdr().unwrap();
    assert_eq!(bytes[..header.len()], header);
    assert_eq!(bytes[header.len()..], [9]);
    assert_eq!(Tagged::MIN_WIRE_LEN, 8 + 5 + 1);
    assert_eq!(Tagged::decode_cdr(&bytes).unwrap(), tagged);
}
