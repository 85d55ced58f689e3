//! Encode/decode round trips: precision, order, colours, parameter checks.
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]

mod common;

use common::{axis_bound_m, point_bound_m, torso_cloud};
use teleecho_cloud::{
    CodecError, DracoParams, EncodingMethod, cube_extent_m, decode, encode, metrics,
    quantisation_bits_for, step_for_bits, sweep,
};

fn params(encode_speed: u8) -> DracoParams {
    DracoParams {
        encode_speed,
        decode_speed: encode_speed,
        ..DracoParams::default()
    }
}

#[test]
fn sequential_keeps_order_and_each_point_within_half_a_step() {
    let (points, colours) = torso_cloud(150, 200, 1);
    let encoded = encode(&points, Some(&colours), &params(10)).unwrap();
    let extent = cube_extent_m(&points);
    assert_eq!(
        encoded.quantisation_bits,
        quantisation_bits_for(extent, 0.001).unwrap()
    );
    assert!(encoded.step_m <= 0.001);
    assert!(encoded.order_preserved);
    assert_eq!(encoded.point_count, points.len());

    let decoded = decode(&encoded.bytes).unwrap();
    assert_eq!(decoded.method, EncodingMethod::Sequential);
    assert_eq!(decoded.points_m.len(), points.len());
    for (i, (a, b)) in points.iter().zip(&decoded.points_m).enumerate() {
        for axis in 0..3 {
            let err = f64::from((a[axis] - b[axis]).abs());
            assert!(
                err <= axis_bound_m(encoded.step_m),
                "point {i} axis {axis}: {err}"
            );
        }
    }
    assert_eq!(decoded.colours.as_deref(), Some(&colours[..]));
}

#[test]
fn kd_tree_reorders_but_every_point_has_an_original_within_the_step() {
    let (points, colours) = torso_cloud(120, 150, 2);
    for speed in [0, 5, 7] {
        let encoded = encode(&points, Some(&colours), &params(speed)).unwrap();
        assert!(!encoded.order_preserved);
        let decoded = decode(&encoded.bytes).unwrap();
        assert_eq!(decoded.method, EncodingMethod::KdTree);
        assert_eq!(decoded.points_m.len(), points.len());
        let nn = metrics::by_nearest(&points, &decoded.points_m, encoded.step_m).unwrap();
        assert!(
            nn.max_m <= point_bound_m(encoded.step_m),
            "speed {speed}: {nn:?}"
        );
        // Colours travel with their points: same multiset.
        let mut want = colours.clone();
        let mut got = decoded.colours.unwrap();
        want.sort_unstable();
        got.sort_unstable();
        assert_eq!(want, got, "speed {speed}");
    }
}

#[test]
fn colours_are_optional_and_checked() {
    let (points, colours) = torso_cloud(20, 20, 3);
    let no_colour = DracoParams {
        colour: false,
        ..DracoParams::default()
    };
    let decoded = decode(&encode(&points, Some(&colours), &no_colour).unwrap().bytes).unwrap();
    assert!(decoded.colours.is_none());
    assert!(matches!(
        encode(&points, None, &DracoParams::default()),
        Err(CodecError::MissingColours)
    ));
    assert!(matches!(
        encode(&points, Some(&colours[1..]), &DracoParams::default()),
        Err(CodecError::ColourCountMismatch { .. })
    ));
}

#[test]
fn non_finite_points_and_empty_clouds_are_refused() {
    let (mut points, colours) = torso_cloud(10, 10, 4);
    let p = DracoParams::default();
    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        points[37][1] = bad;
        assert!(matches!(
            encode(&points, Some(&colours), &p),
            Err(CodecError::NonFinitePoint { index: 37 })
        ));
    }
    assert!(matches!(
        encode(&[], Some(&[]), &p),
        Err(CodecError::EmptyCloud)
    ));
}

#[test]
fn unreachable_precision_is_an_error_and_bits_can_be_overridden() {
    let (points, colours) = torso_cloud(10, 10, 5);
    let too_fine = DracoParams {
        precision_m: 1e-10,
        ..DracoParams::default()
    };
    assert!(matches!(
        encode(&points, Some(&colours), &too_fine),
        Err(CodecError::PrecisionUnreachable { .. })
    ));
    let coarse = DracoParams {
        bits_override: Some(6),
        ..DracoParams::default()
    };
    let encoded = encode(&points, Some(&colours), &coarse).unwrap();
    assert_eq!(encoded.quantisation_bits, 6);
    let extent = cube_extent_m(&points);
    assert!((encoded.step_m - step_for_bits(extent, 6)).abs() < 1e-15);
    let decoded = decode(&encoded.bytes).unwrap();
    let err = metrics::by_index(&points, &decoded.points_m).unwrap();
    assert!(err.max_m <= point_bound_m(encoded.step_m));
    assert!(err.max_m > 0.001, "6 bits over {extent} m should be coarse");
}

#[test]
fn degenerate_clouds_round_trip() {
    let p = DracoParams {
        colour: false,
        ..DracoParams::default()
    };
    for points in [vec![[0.5f32, -1.0, 2.0]], vec![[1.0f32, 1.0, 1.0]; 50]] {
        let encoded = encode(&points, None, &p).unwrap();
        assert_eq!(decode(&encoded.bytes).unwrap().points_m, points);
    }
}

#[test]
fn sweep_reports_order_and_error() {
    let (points, colours) = torso_cloud(40, 50, 6);
    let rows = sweep(
        &points,
        Some(&colours),
        &[(11, 10, 10), (11, 5, 5), (8, 10, 10)],
        2,
    )
    .unwrap();
    assert_eq!(rows.len(), 3);
    assert!(rows[0].order_preserved);
    assert!(!rows[1].order_preserved);
    for row in &rows {
        let step = step_for_bits(cube_extent_m(&points), row.bits);
        assert!(row.max_error_m <= point_bound_m(step), "{row:?}");
        assert!(row.rms_error_m <= row.max_error_m);
        assert!(row.bits_per_point > 0.0 && row.encode_ms_median >= 0.0);
    }
    assert!(rows[2].bytes < rows[0].bytes);
}
