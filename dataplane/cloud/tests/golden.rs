//! The encoder's output, byte for byte: the length and FNV-1a 64 digest of the stream for
//! fixed clouds and settings (coders, speeds, bits, colour on and off). The digests were
//! written by Draco 1.5.7; a change here means the wire format of our frames changed.
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]

mod common;

use common::torso_cloud;
use teleecho_cloud::{DracoParams, decode, encode};

/// A cloud and its settings: rows, cols, seed, bits, encode speed, decode speed, colour.
type Case = (usize, usize, u64, u32, u8, u8, bool);

/// Each case's stream: (bytes, digest).
#[rustfmt::skip]
const GOLDEN: &[(Case, (usize, u64))] = &[
    ((60, 80, 7, 9, 0, 0, false), (7000, 0xb799b2081e947989)),
    ((60, 80, 7, 9, 0, 0, true), (11973, 0xdc5edeed796caa4a)),
    ((60, 80, 7, 9, 5, 5, false), (7498, 0xdc201c681ad7c0d0)),
    ((60, 80, 7, 9, 5, 5, true), (16418, 0xf071a657cd5dcc23)),
    ((60, 80, 7, 9, 7, 7, false), (7403, 0x0c34cd9c63dceb1f)),
    ((60, 80, 7, 9, 7, 7, true), (16437, 0xb9ab2ba3bf5b93b1)),
    ((60, 80, 7, 9, 10, 10, false), (5542, 0x37354abc3310a086)),
    ((60, 80, 7, 9, 10, 10, true), (12082, 0x36b23bbf88f7ce7a)),
    ((60, 80, 7, 9, 10, 0, false), (5542, 0x37354abc3310a086)),
    ((60, 80, 7, 9, 10, 0, true), (12082, 0x36b23bbf88f7ce7a)),
    ((60, 80, 7, 11, 0, 0, false), (10618, 0xc4e8219a5e578456)),
    ((60, 80, 7, 11, 0, 0, true), (15533, 0x4dc74b8ee3330bb0)),
    ((60, 80, 7, 11, 5, 5, false), (11102, 0xf84f752a7aceb32c)),
    ((60, 80, 7, 11, 5, 5, true), (22923, 0xf0f3897e5399eb9e)),
    ((60, 80, 7, 11, 7, 7, false), (11007, 0x85decc5128b22dcb)),
    ((60, 80, 7, 11, 7, 7, true), (23033, 0x50066011d4241efe)),
    ((60, 80, 7, 11, 10, 10, false), (8026, 0x762d9bf228665361)),
    ((60, 80, 7, 11, 10, 10, true), (14566, 0x46f37992ab106d89)),
    ((60, 80, 7, 11, 10, 0, false), (8026, 0x762d9bf228665361)),
    ((60, 80, 7, 11, 10, 0, true), (14566, 0x46f37992ab106d89)),
    ((60, 80, 7, 14, 0, 0, false), (15987, 0x269b20bdf293d739)),
    ((60, 80, 7, 14, 0, 0, true), (20979, 0x50346d75f3401f2f)),
    ((60, 80, 7, 14, 5, 5, false), (16497, 0x27755b2453835f86)),
    ((60, 80, 7, 14, 5, 5, true), (33302, 0x4cd70fc48311cc5e)),
    ((60, 80, 7, 14, 7, 7, false), (16404, 0xccbf0fcea58fce21)),
    ((60, 80, 7, 14, 7, 7, true), (33525, 0xa88fb8ae27f00cdf)),
    ((60, 80, 7, 14, 10, 10, false), (12118, 0xd519953f5e741e82)),
    ((60, 80, 7, 14, 10, 10, true), (18658, 0x10a23ad56fca54aa)),
    ((60, 80, 7, 14, 10, 0, false), (12118, 0xd519953f5e741e82)),
    ((60, 80, 7, 14, 10, 0, true), (18658, 0x10a23ad56fca54aa)),
    ((150, 200, 1, 9, 0, 0, false), (28488, 0x876e7f8439c0610d)),
    ((150, 200, 1, 9, 0, 0, true), (52661, 0x5d15d8493ed6442e)),
    ((150, 200, 1, 9, 5, 5, false), (31441, 0x8ca3b505453c2ac6)),
    ((150, 200, 1, 9, 5, 5, true), (77484, 0x6941cb3640cf6418)),
    ((150, 200, 1, 9, 7, 7, false), (31381, 0xdc5be520e362559a)),
    ((150, 200, 1, 9, 7, 7, true), (77789, 0x2a8b361992075a44)),
    ((150, 200, 1, 9, 10, 10, false), (23878, 0xa68257463248b9d5)),
    ((150, 200, 1, 9, 10, 10, true), (64152, 0x00b5e055130d20da)),
    ((150, 200, 1, 9, 10, 0, false), (23878, 0xa68257463248b9d5)),
    ((150, 200, 1, 9, 10, 0, true), (64152, 0x00b5e055130d20da)),
    ((150, 200, 1, 11, 0, 0, false), (51036, 0x0c5946de2dffdbfd)),
    ((150, 200, 1, 11, 0, 0, true), (75023, 0xad1fbf8c37e5d6db)),
    ((150, 200, 1, 11, 5, 5, false), (53923, 0xa042f6935b93ff72)),
    ((150, 200, 1, 11, 5, 5, true), (115096, 0x3781dcfd9778ae57)),
    ((150, 200, 1, 11, 7, 7, false), (53864, 0xa6c15666b1a5398f)),
    ((150, 200, 1, 11, 7, 7, true), (116277, 0x635a1bb47d5afa88)),
    ((150, 200, 1, 11, 10, 10, false), (39340, 0x4c7e2e0eb2c4c8dd)),
    ((150, 200, 1, 11, 10, 10, true), (79614, 0x334662f267e310b6)),
    ((150, 200, 1, 11, 10, 0, false), (39340, 0x4c7e2e0eb2c4c8dd)),
    ((150, 200, 1, 11, 10, 0, true), (79614, 0x334662f267e310b6)),
    ((150, 200, 1, 14, 0, 0, false), (84781, 0xe48299f6a12b6414)),
    ((150, 200, 1, 14, 0, 0, true), (108852, 0xbabc7179dd411a62)),
    ((150, 200, 1, 14, 5, 5, false), (87672, 0xf391398b253e9ed5)),
    ((150, 200, 1, 14, 5, 5, true), (178722, 0xc741a22a8fd5a4fc)),
    ((150, 200, 1, 14, 7, 7, false), (87615, 0x40ac465e47e61e6e)),
    ((150, 200, 1, 14, 7, 7, true), (179961, 0xa819f7e6cfc27f24)),
    ((150, 200, 1, 14, 10, 10, false), (62816, 0xbfd52962f886496b)),
    ((150, 200, 1, 14, 10, 10, true), (103090, 0x00ee340a674ea638)),
    ((150, 200, 1, 14, 10, 0, false), (62816, 0xbfd52962f886496b)),
    ((150, 200, 1, 14, 10, 0, true), (103090, 0x00ee340a674ea638)),
];

fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

fn cases() -> Vec<Case> {
    let mut cases = Vec::new();
    for (rows, cols, seed) in [(60, 80, 7), (150, 200, 1)] {
        for bits in [9, 11, 14] {
            for (encode_speed, decode_speed) in [(0, 0), (5, 5), (7, 7), (10, 10), (10, 0)] {
                for colour in [false, true] {
                    cases.push((rows, cols, seed, bits, encode_speed, decode_speed, colour));
                }
            }
        }
    }
    cases
}

fn run(case: Case) -> (usize, u64) {
    let (rows, cols, seed, bits, encode_speed, decode_speed, colour) = case;
    let (points, colours) = torso_cloud(rows, cols, seed);
    let params = DracoParams {
        encode_speed,
        decode_speed,
        colour,
        bits_override: Some(bits),
        ..DracoParams::default()
    };
    let encoded = encode(&points, colour.then_some(&colours[..]), &params).unwrap();
    let decoded = decode(&encoded.bytes).unwrap();
    assert_eq!(decoded.points_m.len(), points.len());
    (encoded.bytes.len(), fnv1a64(&encoded.bytes))
}

#[test]
fn streams_are_byte_for_byte_draco_1_5_7() {
    let cases = cases();
    let got: Vec<_> = cases.iter().map(|&c| (c, run(c))).collect();
    if GOLDEN.is_empty() || std::env::var_os("TELEECHO_PRINT_GOLDEN").is_some() {
        for (c, (len, digest)) in &got {
            eprintln!("    ({c:?}, ({len}, 0x{digest:016x})),");
        }
    }
    assert_eq!(GOLDEN.len(), got.len(), "golden table out of date");
    for ((case, want), (c, have)) in GOLDEN.iter().zip(&got) {
        assert_eq!(case, c);
        assert_eq!(want, have, "{case:?}");
    }
}
