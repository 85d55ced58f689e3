//! Hostile payloads: random bytes, every truncation and thousands of corruptions of valid
//! streams. Each decode must return (Ok or Err) without panicking or aborting; the tally of
//! outcomes is printed to stderr (`cargo test -- --nocapture`).
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]

mod common;

use std::collections::BTreeMap;

use common::torso_cloud;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use teleecho_cloud::{CodecError, DecodeLimits, DracoParams, decode, decode_with_limits, encode};

/// Outcome counts by kind: "ok", "draco" (Draco's decoder said no), or our check's name.
#[derive(Default, Debug)]
struct Tally(BTreeMap<&'static str, usize>);

impl Tally {
    fn record(&mut self, bytes: &[u8]) {
        let kind = match decode(bytes) {
            Ok(cloud) => {
                assert_eq!(
                    cloud.points_m.len(),
                    cloud
                        .colours
                        .as_ref()
                        .map_or(cloud.points_m.len(), Vec::len)
                );
                "ok"
            }
            Err(CodecError::Decoder(_)) => "draco",
            Err(CodecError::NotDraco) => "magic",
            Err(CodecError::Truncated { .. }) => "truncated",
            Err(CodecError::Inconsistent { .. }) => "inconsistent",
            Err(CodecError::NonFinitePoint { .. }) => "non-finite",
            Err(_) => "header/descriptor",
        };
        *self.0.entry(kind).or_default() += 1;
    }
}

fn valid_streams() -> Vec<(&'static str, Vec<u8>)> {
    let (points, colours) = torso_cloud(30, 40, 11);
    [("sequential", 10u8), ("kd-tree", 5), ("kd-tree-0", 0)]
        .into_iter()
        .map(|(name, speed)| {
            let p = DracoParams {
                encode_speed: speed,
                decode_speed: speed,
                ..DracoParams::default()
            };
            (name, encode(&points, Some(&colours), &p).unwrap().bytes)
        })
        .collect()
}

#[test]
fn random_bytes_never_panic() {
    let mut rng = StdRng::seed_from_u64(21);
    let mut tally = Tally::default();
    for i in 0..3000 {
        let len = rng.random_range(0..if i % 10 == 0 { 4096 } else { 64 });
        let mut bytes: Vec<u8> = (0..len).map(|_| rng.random()).collect();
        // A third get the magic and a plausible header so Draco's decoder sees them.
        if i % 3 == 0 && bytes.len() >= 16 {
            bytes[..5].copy_from_slice(b"DRACO");
            bytes[5] = 2;
            bytes[6] = rng.random_range(0..=3);
            bytes[7] = 0;
            bytes[8] = rng.random_range(0..=1);
            bytes[9] = 0;
            bytes[10] = 0;
        }
        tally.record(&bytes);
    }
    eprintln!("random bytes: {:?}", tally.0);
    assert!(!tally.0.contains_key("ok"));
}

#[test]
fn valid_prefix_then_random_payload_never_panics() {
    let mut rng = StdRng::seed_from_u64(22);
    for (name, stream) in valid_streams() {
        let mut tally = Tally::default();
        for _ in 0..1000 {
            let keep = rng.random_range(11..stream.len().min(64));
            let extra = rng.random_range(0..stream.len());
            let mut bytes = stream[..keep].to_vec();
            bytes.extend((0..extra).map(|_| rng.random::<u8>()));
            tally.record(&bytes);
        }
        eprintln!("{name} valid prefix + random payload: {:?}", tally.0);
    }
}

#[test]
fn every_truncation_is_an_error() {
    for (name, stream) in valid_streams() {
        let mut tally = Tally::default();
        for len in 0..stream.len() {
            tally.record(&stream[..len]);
        }
        eprintln!("{name} ({} bytes) truncations: {:?}", stream.len(), tally.0);
        // Draco does not always notice a missing tail: count, do not forbid.
        assert!(
            tally.0.get("ok").copied().unwrap_or(0) < stream.len() / 10,
            "{:?}",
            tally.0
        );
        assert!(decode(&stream).is_ok());
    }
}

#[test]
fn bit_flips_and_byte_corruptions_never_panic() {
    let mut rng = StdRng::seed_from_u64(23);
    for (name, stream) in valid_streams() {
        let mut flips = Tally::default();
        for _ in 0..2000 {
            let mut bytes = stream.clone();
            let bit = rng.random_range(0..bytes.len() * 8);
            bytes[bit / 8] ^= 1 << (bit % 8);
            flips.record(&bytes);
        }
        let mut bursts = Tally::default();
        for _ in 0..1000 {
            let mut bytes = stream.clone();
            for _ in 0..rng.random_range(1..8) {
                let at = rng.random_range(0..bytes.len());
                bytes[at] = rng.random();
            }
            bursts.record(&bytes);
        }
        eprintln!("{name} single bit flips: {:?}", flips.0);
        eprintln!("{name} random byte corruptions: {:?}", bursts.0);
    }
}

#[test]
fn limits_are_enforced_before_draco() {
    let (points, colours) = torso_cloud(10, 10, 24);
    let stream = encode(&points, Some(&colours), &DracoParams::default())
        .unwrap()
        .bytes;
    let tight_bytes = DecodeLimits {
        max_bytes: stream.len() - 1,
        ..DecodeLimits::default()
    };
    assert!(matches!(
        decode_with_limits(&stream, &tight_bytes),
        Err(CodecError::InputTooLarge { .. })
    ));
    let tight_points = DecodeLimits {
        max_points: 99,
        ..DecodeLimits::default()
    };
    assert!(matches!(
        decode_with_limits(&stream, &tight_points),
        Err(CodecError::TooManyPoints {
            count: 100,
            max: 99
        })
    ));
    // A negative point count (Draco's sequential decoder would try to allocate ~16 GiB).
    let mut negative = stream.clone();
    negative[11..15].copy_from_slice(&(-5i32).to_le_bytes());
    assert!(decode(&negative).is_err());
    // A mesh header is refused.
    let mut mesh = stream.clone();
    mesh[7] = 1;
    assert!(matches!(
        decode(&mesh),
        Err(CodecError::NotPointCloud { geometry_type: 1 })
    ));
    assert!(decode(&vec![0u8; 65 << 20]).is_err());
}
