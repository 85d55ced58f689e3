//! Tests of the model file format: exact round trips, and typed errors for hostile bytes.

use super::*;
use crate::shape::build::{BuildOptions, build_model};

/// A small model (40 points, a few modes) with two landmarks.
fn small() -> TorsoModel {
    let shapes: Vec<Vec<Point3<f64>>> = (0..8)
        .map(|j| {
            let f = j as f64;
            (0..40)
                .map(|i| {
                    let t = i as f64;
                    Point3::new(
                        (1.0 + 0.1 * (f * 1.1).sin()) * (t * 0.3).sin(),
                        (t * 0.2).cos() + 0.05 * (f * 0.7).cos() * (t * 0.5).sin(),
                        0.2 * (t * 0.4).sin() + 0.01 * (f * t * 0.01).sin(),
                    )
                })
                .collect()
        })
        .collect();
    let triangles: Vec<[u32; 3]> = (0..38).map(|i| [i, i + 1, i + 2]).collect();
    let built = build_model(&shapes, &triangles, &BuildOptions::default(), &mut |_| {}).unwrap();
    let original_index: Vec<u32> = (0..40).map(|i| 100 + 3 * i).collect();
    TorsoModel {
        model: built.model,
        original_index,
        landmarks: vec![
            ModelLandmark {
                name: "fast_ruq".into(),
                protocol: Protocol::Fast,
                triangle_original: [100, 103, 106],
                barycentric: [0.25, 0.25, 0.5],
                orientation_prior: None,
            },
            ModelLandmark {
                name: "cardiac_a4c".into(),
                protocol: Protocol::Cardiac,
                triangle_original: [130, 133, 136],
                barycentric: [1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0],
                orientation_prior: Some(OrientationPrior {
                    roll_mean_rad: -0.63,
                    roll_sd_rad: 0.08,
                    pitch_mean_rad: 0.48,
                    pitch_sd_rad: 0.1,
                    yaw_mean_rad: 2.92,
                    yaw_sd_rad: 0.16,
                }),
            },
        ],
        provenance: Provenance {
            tool: "test".into(),
            tool_version: "0".into(),
            date: None,
            source: "makehuman".into(),
            training: serde_json::json!({"count": 8, "seed": 1}),
            crop_rule: "all".into(),
            variance_share: 0.95,
            shapes: 8,
            gpa_iterations: built.report.gpa_iterations,
            gpa_residual_rms_m: built.report.gpa_residual_rms_m,
            explained_share_per_mode: built.report.explained_share_per_mode,
        },
    }
}

/// `MAGIC`, version, then `body` gzipped.
fn wrap(body: &[u8]) -> Vec<u8> {
    let mut out = MAGIC.to_vec();
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    let mut gz = flate2::GzBuilder::new().write(out, flate2::Compression::fast());
    gz.write_all(body).unwrap();
    gz.finish().unwrap()
}

/// The inflated body of a file.
fn body_of(bytes: &[u8]) -> Vec<u8> {
    let mut body = Vec::new();
    flate2::read::GzDecoder::new(&bytes[12..])
        .read_to_end(&mut body)
        .unwrap();
    body
}

#[test]
fn round_trip_is_exact_and_deterministic() {
    let file = small();
    let bytes = encode(&file).unwrap();
    assert_eq!(&bytes[..8], b"TEECHOSM");
    let back = decode(&bytes).unwrap();
    assert!(back == file, "the round trip changed the model");
    assert_eq!(encode(&back).unwrap(), bytes);
}

#[test]
fn every_truncation_is_a_typed_error() {
    let bytes = encode(&small()).unwrap();
    for len in 0..bytes.len() {
        assert!(
            decode(&bytes[..len]).is_err(),
            "truncated to {len} bytes decoded"
        );
    }
    // Truncations of the inflated body too (re-wrapped, so the checksum is right).
    let body = body_of(&bytes);
    for len in (0..body.len()).step_by(7) {
        let e = decode(&wrap(&body[..len])).unwrap_err();
        assert!(
            matches!(e, FileError::Truncated(_) | FileError::Provenance(_)),
            "{len}: {e}"
        );
    }
}

#[test]
fn bit_flips_are_caught_or_harmless() {
    let file = small();
    let bytes = encode(&file).unwrap();
    let mut caught = 0;
    for i in 0..bytes.len() {
        for bit in [0, 3, 7] {
            let mut b = bytes.clone();
            b[i] ^= 1 << bit;
            match decode(&b) {
                Err(_) => caught += 1,
                // Only gzip header fields outside the checksum (time, OS) may flip freely.
                Ok(back) => assert!(back == file, "flip at byte {i} bit {bit} changed the model"),
            }
        }
    }
    assert!(
        caught > bytes.len() * 2,
        "{caught} of {} flips caught",
        bytes.len() * 3
    );
    // Flips inside the inflated body (checksum recomputed) give typed errors or a model
    // that passes every check: never a panic.
    let body = body_of(&bytes);
    for i in (0..body.len()).step_by(5) {
        let mut b = body.clone();
        b[i] ^= 0x40;
        let _ = decode(&wrap(&b));
    }
}

#[test]
fn hostile_headers_and_counts_are_refused() {
    let bytes = encode(&small()).unwrap();
    let mut bad = bytes.clone();
    bad[0] = b'X';
    assert_eq!(decode(&bad), Err(FileError::BadMagic));
    let mut bad = bytes.clone();
    bad[8] = 2;
    assert_eq!(decode(&bad), Err(FileError::UnsupportedVersion(2)));
    let mut trailing = bytes.clone();
    trailing.push(0);
    assert_eq!(
        decode(&trailing),
        Err(FileError::TrailingBytes("gzip member"))
    );
    let mut body = body_of(&bytes);
    body.push(0);
    assert_eq!(decode(&wrap(&body)), Err(FileError::TrailingBytes("body")));
    // Huge counts: refused before allocating.
    let body = body_of(&bytes);
    let h = u32::from_le_bytes(body[..4].try_into().unwrap()) as usize;
    for field in 0..4 {
        let mut b = body.clone();
        let at = 4 + h + 4 * field;
        b[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
        assert_eq!(
            decode(&wrap(&b)),
            Err(FileError::Truncated("model arrays")),
            "field {field}"
        );
    }
    let mut b = body.clone();
    b[..4].copy_from_slice(&u32::MAX.to_le_bytes());
    assert_eq!(decode(&wrap(&b)), Err(FileError::Truncated("provenance")));
    // Bad provenance JSON.
    let mut b = body.clone();
    b[4] = b'!';
    assert!(matches!(decode(&wrap(&b)), Err(FileError::Provenance(_))));
}

#[test]
fn content_checks_refuse_inconsistent_models() {
    let mut f = small();
    f.original_index[1] = f.original_index[0];
    assert_eq!(
        encode(&f),
        Err(FileError::OriginalIndex("an index repeats"))
    );
    let mut f = small();
    f.landmarks[0].triangle_original[0] = 1;
    assert!(matches!(encode(&f), Err(FileError::Landmark { .. })));
    let mut f = small();
    f.landmarks[1].barycentric = [0.5, 0.6, -0.1];
    assert!(matches!(encode(&f), Err(FileError::Landmark { .. })));
    let mut f = small();
    f.landmarks[1].name = "fast_ruq".into();
    assert!(matches!(
        encode(&f),
        Err(FileError::Landmark {
            problem: "name repeats",
            ..
        })
    ));
    let mut f = small();
    f.model.modes[(0, 0)] += 0.5;
    assert!(matches!(encode(&f), Err(FileError::NotOrthonormal(_))));
    let mut f = small();
    f.model.mean_m[3].x = f64::NAN;
    assert!(matches!(encode(&f), Err(FileError::Model(_))));
}
