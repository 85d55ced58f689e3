//! Frame metadata: JSON round trips and hostile attachments.
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use teleecho_cloud::{
    CameraPose, CloudFrame, CloudQuality, CodecMeta, CodecName, FrameMeta, MetaError,
    UplinkBudgetMeta,
};

fn sample() -> FrameMeta {
    let h = std::f64::consts::FRAC_1_SQRT_2;
    FrameMeta {
        sequence: 42,
        capture_time_s: 1_234.567_891_234,
        capture_time_unix_ns: 1_700_000_000_100_000_000,
        publish_time_unix_ns: 1_700_000_000_123_456_789,
        camera_ids: vec!["front".into(), "side_left".into()],
        robot_base_from_camera: vec![
            CameraPose {
                camera_id: "front".into(),
                translation_m: [0.1, -0.2, 0.75],
                rotation_xyzw: [0.0, 0.0, 0.0, 1.0],
            },
            CameraPose {
                camera_id: "side_left".into(),
                translation_m: [0.5, 0.6, 0.8],
                rotation_xyzw: [h, 0.0, 0.0, h],
            },
        ],
        codec: CodecMeta {
            name: CodecName::Draco,
            quantisation_bits: 11,
            step_m: 0.000_977_039_570_102_589_2,
            encode_speed: 10,
            decode_speed: 10,
            point_count: 30_000,
            has_colour: true,
        },
        frame: CloudFrame::RobotBase,
        quality: Some(CloudQuality {
            points: 30_000,
            voxel_m: 0.0121,
            precision_m: 0.0013,
            region_half_extent_m: [0.4, 0.55, 0.2],
            level: 2,
        }),
        budget: Some(UplinkBudgetMeta {
            budget_bit_per_s: 2e6,
            measured_bit_per_s: 1.81e6,
            cloud_target_bit_per_s: 1.42e6,
            level: 2,
            levels: 18,
            frames_held: 3,
        }),
    }
}

#[test]
fn round_trip_is_exact_and_matches_the_documented_shape() {
    let meta = sample();
    let bytes = meta.to_json_bytes().unwrap();
    assert_eq!(FrameMeta::from_json_bytes(&bytes).unwrap(), meta);
    let value: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
    assert_eq!(value["version"], 1);
    assert_eq!(value["frame"], "robot_base");
    assert_eq!(value["codec"]["name"], "draco");
    assert_eq!(value["robot_base_from_camera"][1]["camera_id"], "side_left");
    assert_eq!(value["publish_time_unix_ns"], 1_700_000_000_123_456_789u64);
}

#[test]
fn quality_and_budget_sections_are_optional() {
    let value: serde_json::Value =
        serde_json::from_slice(&sample().to_json_bytes().unwrap()).unwrap();
    assert_eq!(value["quality"]["voxel_m"], 0.0121);
    assert_eq!(value["budget"]["budget_bit_per_s"], 2e6);
    // A frame from an agent without them (as before they were added) parses, and a frame
    // without them is written without them.
    let mut old = value.clone();
    let fields = old.as_object_mut().unwrap();
    fields.remove("quality");
    fields.remove("budget");
    let parsed = FrameMeta::from_json_bytes(&serde_json::to_vec(&old).unwrap()).unwrap();
    assert_eq!(
        (parsed.quality.as_ref(), parsed.budget.as_ref()),
        (None, None)
    );
    let written: serde_json::Value =
        serde_json::from_slice(&parsed.to_json_bytes().unwrap()).unwrap();
    assert_eq!(written, old);
}

#[test]
fn unknown_fields_are_ignored_but_versions_are_checked() {
    let mut value: serde_json::Value =
        serde_json::from_slice(&sample().to_json_bytes().unwrap()).unwrap();
    value["exposure_us"] = 300.into();
    let bytes = serde_json::to_vec(&value).unwrap();
    assert_eq!(FrameMeta::from_json_bytes(&bytes).unwrap(), sample());
    value["version"] = 2.into();
    assert!(matches!(
        FrameMeta::from_json_bytes(&serde_json::to_vec(&value).unwrap()),
        Err(MetaError::UnsupportedVersion { version: 2, .. })
    ));
    value.as_object_mut().unwrap().remove("version");
    assert!(matches!(
        FrameMeta::from_json_bytes(&serde_json::to_vec(&value).unwrap()),
        Err(MetaError::Json(_))
    ));
}

#[test]
fn invalid_values_are_refused_both_ways() {
    type Mutation = Box<dyn Fn(&mut FrameMeta)>;
    let cases: Vec<(&str, Mutation)> = vec![
        ("nan time", Box::new(|m| m.capture_time_s = f64::NAN)),
        ("negative time", Box::new(|m| m.capture_time_s = -1.0)),
        (
            "inf translation",
            Box::new(|m| m.robot_base_from_camera[0].translation_m[2] = f64::INFINITY),
        ),
        (
            "non-unit rotation",
            Box::new(|m| m.robot_base_from_camera[0].rotation_xyzw = [0.0, 0.0, 0.0, 1.01]),
        ),
        (
            "zero rotation",
            Box::new(|m| m.robot_base_from_camera[0].rotation_xyzw = [0.0; 4]),
        ),
        (
            "duplicate camera",
            Box::new(|m| m.camera_ids[1] = "front".into()),
        ),
        (
            "unknown camera",
            Box::new(|m| m.robot_base_from_camera[1].camera_id = "rear".into()),
        ),
        (
            "missing pose",
            Box::new(|m| {
                m.robot_base_from_camera.pop();
            }),
        ),
        (
            "empty camera id",
            Box::new(|m| m.camera_ids[0] = String::new()),
        ),
        ("bits", Box::new(|m| m.codec.quantisation_bits = 31)),
        ("step", Box::new(|m| m.codec.step_m = 0.0)),
        ("speed", Box::new(|m| m.codec.encode_speed = 11)),
        (
            "zero voxel",
            Box::new(|m| m.quality.as_mut().unwrap().voxel_m = 0.0),
        ),
        (
            "negative precision",
            Box::new(|m| m.quality.as_mut().unwrap().precision_m = -0.001),
        ),
        (
            "nan region",
            Box::new(|m| m.quality.as_mut().unwrap().region_half_extent_m[1] = f64::NAN),
        ),
        (
            "inf budget",
            Box::new(|m| m.budget.as_mut().unwrap().budget_bit_per_s = f64::INFINITY),
        ),
        (
            "level past the ladder",
            Box::new(|m| m.budget.as_mut().unwrap().level = 18),
        ),
    ];
    let good: serde_json::Value =
        serde_json::from_slice(&sample().to_json_bytes().unwrap()).unwrap();
    for (name, mutate) in cases {
        let mut meta = sample();
        mutate(&mut meta);
        assert!(meta.to_json_bytes().is_err(), "{name} serialised");
        // The same values arriving over the wire are refused too (NaN and inf cannot be
        // written as JSON numbers, serde_json writes null, which is refused as well).
        let mut value = good.clone();
        let bad: serde_json::Value = serde_json::to_value(&meta).unwrap();
        for (k, v) in bad.as_object().unwrap() {
            value[k] = v.clone();
        }
        assert!(
            FrameMeta::from_json_bytes(&serde_json::to_vec(&value).unwrap()).is_err(),
            "{name} parsed"
        );
    }
}

#[test]
fn hostile_json_is_an_error_not_a_panic() {
    let good = sample().to_json_bytes().unwrap();
    for len in 0..good.len() {
        assert!(FrameMeta::from_json_bytes(&good[..len]).is_err());
    }
    let mut rng = StdRng::seed_from_u64(31);
    for _ in 0..3000 {
        let mut bytes = good.clone();
        for _ in 0..rng.random_range(1..4) {
            let at = rng.random_range(0..bytes.len());
            bytes[at] = rng.random();
        }
        let _ = FrameMeta::from_json_bytes(&bytes);
    }
    let deep = "[".repeat(10_000);
    assert!(FrameMeta::from_json_bytes(deep.as_bytes()).is_err());
    let huge = format!(r#"{{"version":1,"pad":"{}"}}"#, "x".repeat(70_000));
    assert!(matches!(
        FrameMeta::from_json_bytes(huge.as_bytes()),
        Err(MetaError::TooLarge { .. })
    ));
    for text in [
        "null",
        "{}",
        r#"{"version":-1}"#,
        r#"{"version":1e400}"#,
        r#"{"version":"1"}"#,
        r#"{"version":1,"sequence":-1}"#,
        "\u{feff}{}",
    ] {
        assert!(
            FrameMeta::from_json_bytes(text.as_bytes()).is_err(),
            "{text}"
        );
    }
}
