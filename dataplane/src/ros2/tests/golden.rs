//! Byte-exact telemetry: `PoseStamped` and `WrenchStamped` as a ROS 2 Humble node writes
//! them, through the generic codec, and their round trips.

use super::*;

/// Encoded size of a header followed by `doubles` float64 fields, from the CDR rules:
/// stamp (8) + length (4) + bytes + NUL, padded to 8, then the doubles.
fn expected_len(header: &Header, doubles: usize) -> usize {
    let header_len = 8 + 4 + header.frame_id.len() + 1;
    ENCAPSULATION_LEN + header_len.next_multiple_of(8) + 8 * doubles
}

#[test]
fn pose_stamped_exact_bytes() {
    let pose = sample_pose();
    assert_eq!(pose.encode_cdr().unwrap(), POSE_BYTES);
    assert_eq!(PoseStamped::decode_cdr(&POSE_BYTES).unwrap(), pose);
}

#[test]
fn wrench_stamped_exact_bytes() {
    let wrench = sample_wrench();
    assert_eq!(wrench.encode_cdr().unwrap(), WRENCH_BYTES);
    assert_eq!(WrenchStamped::decode_cdr(&WRENCH_BYTES).unwrap(), wrench);
}

#[test]
fn big_endian_decodes() {
    assert_eq!(
        PoseStamped::decode_cdr(&POSE_BYTES_BE).unwrap(),
        sample_pose()
    );
}

#[test]
fn encoded_len_is_exact() {
    for frame_id in [
        "",
        "a",
        "abc",
        "probe",
        "abcdefg",
        "probe_tip",
        "x".repeat(256).as_str(),
    ] {
        let mut pose = sample_pose();
        pose.header.frame_id = frame_id.to_owned().into();
        let bytes = pose.encode_cdr().unwrap();
        assert_eq!(bytes.len(), expected_len(&pose.header, 7), "{frame_id:?}");
        assert_eq!(pose.encoded_len(), Ok(bytes.len()));
        assert_eq!(bytes.capacity(), bytes.len());
        let mut wrench = sample_wrench();
        wrench.header.frame_id = frame_id.to_owned().into();
        let bytes = wrench.encode_cdr().unwrap();
        assert_eq!(bytes.len(), expected_len(&wrench.header, 6), "{frame_id:?}");
        assert_eq!(wrench.encoded_len(), Ok(bytes.len()));
        assert_eq!(bytes.capacity(), bytes.len());
    }
}

#[test]
fn round_trips_over_frame_id_lengths_and_values() {
    let mut buf = Vec::new();
    for len in 0..=40 {
        let frame_id: String = "frameé".chars().cycle().take(len).collect();
        let pose = PoseStamped {
            header: Header {
                stamp: Time {
                    sec: -7 + len as i32,
                    nanosec: 999_999_999,
                },
                frame_id: frame_id.clone().into(),
            },
            pose: Pose {
                position: Point {
                    x: f64::MAX,
                    y: f64::MIN_POSITIVE,
                    z: -0.0,
                },
                orientation: Quaternion {
                    x: 1e-300,
                    y: -1e300,
                    z: len as f64,
                    w: 0.1,
                },
            },
        };
        pose.encode_cdr_into(&mut buf).unwrap();
        assert_eq!(PoseStamped::decode_cdr(&buf).unwrap(), pose);
        let wrench = WrenchStamped {
            header: pose.header.clone(),
            wrench: Wrench {
                force: Vector3 {
                    x: 1.5,
                    y: -3.25,
                    z: len as f64,
                },
                torque: Vector3 {
                    x: f64::EPSILON,
                    y: 0.0,
                    z: -1e-10,
                },
            },
        };
        wrench.encode_cdr_into(&mut buf).unwrap();
        assert_eq!(WrenchStamped::decode_cdr(&buf).unwrap(), wrench);
    }
}

#[test]
fn empty_frame_id_is_length_one() {
    let mut pose = sample_pose();
    pose.header.frame_id = "".into();
    let bytes = pose.encode_cdr().unwrap();
    assert_eq!(&bytes[12..17], &[1, 0, 0, 0, 0]);
    assert_eq!(PoseStamped::decode_cdr(&bytes).unwrap(), pose);
}

#[test]
fn time_from_and_to_micros() {
    assert_eq!(Time::from_micros(0), Time::default());
    assert_eq!(
        Time::from_micros(1_500_000),
        Time {
            sec: 1,
            nanosec: 500_000_000
        }
    );
    assert_eq!(
        Time::from_micros(1_234_567_891),
        Time {
            sec: 1234,
            nanosec: 567_891_000
        }
    );
    assert_eq!(
        Time::from_micros(u64::MAX),
        Time {
            sec: i32::MAX,
            nanosec: 999_999_999
        }
    );
    for us in [
        0,
        1,
        999_999,
        1_000_000,
        1_234_567_891,
        2_147_483_647_999_999,
    ] {
        assert_eq!(Time::from_micros(us).to_micros(), Some(us));
    }
    assert_eq!(
        Time {
            sec: -1,
            nanosec: 0
        }
        .to_micros(),
        None
    );
    assert_eq!(
        Time {
            sec: 0,
            nanosec: 1_000_000_000
        }
        .to_micros(),
        None
    );
}

#[test]
fn converts_to_and_from_protocol_pose() {
    let pose = teleecho_protocol::Pose {
        translation_m: [0.1, 0.2, 0.3],
        rotation_xyzw: [0.0, 0.6, 0.0, 0.8],
    };
    let ros = Pose::from(pose);
    assert_eq!(
        ros.position,
        Point {
            x: 0.1,
            y: 0.2,
            z: 0.3
        }
    );
    assert_eq!(ros.orientation.w, 0.8);
    assert_eq!(teleecho_protocol::Pose::from(ros), pose);
}

#[test]
fn type_names_are_the_ros_ones() {
    assert_eq!(PoseStamped::TYPE_NAME, "geometry_msgs/msg/PoseStamped");
    assert_eq!(WrenchStamped::TYPE_NAME, "geometry_msgs/msg/WrenchStamped");
    assert_eq!(Header::TYPE_NAME, "std_msgs/msg/Header");
    assert_eq!(Time::TYPE_NAME, "builtin_interfaces/msg/Time");
    assert_eq!(Pose::TYPE_NAME, "geometry_msgs/msg/Pose");
    assert_eq!(Point::TYPE_NAME, "geometry_msgs/msg/Point");
    assert_eq!(Quaternion::TYPE_NAME, "geometry_msgs/msg/Quaternion");
    assert_eq!(Wrench::TYPE_NAME, "geometry_msgs/msg/Wrench");
    assert_eq!(Vector3::TYPE_NAME, "geometry_msgs/msg/Vector3");
}

/// Every nested type is a message of its own: its bytes are the same as inside the
/// stamped message, realigned to its own origin.
#[test]
fn nested_types_encode_on_their_own() {
    let pose = sample_pose();
    let bytes = pose.pose.encode_cdr().unwrap();
    assert_eq!(bytes[..4], CDR_LE);
    assert_eq!(bytes[4..], POSE_BYTES[4 + 24..]);
    assert_eq!(Pose::decode_cdr(&bytes).unwrap(), pose.pose);
    let header = pose.header.encode_cdr().unwrap();
    assert_eq!(header[..], POSE_BYTES[..4 + 18]);
    assert_eq!(Header::decode_cdr(&header).unwrap(), pose.header);
    let stamp = pose.header.stamp.encode_cdr().unwrap();
    assert_eq!(stamp[4..], POSE_BYTES[4..12]);
}
