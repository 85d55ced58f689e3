//! Tests of the message types through the generic codec: the byte-exact layouts
//! (`golden`: telemetry as a ROS 2 Humble node writes it, and the image messages as the
//! CDR rules give them) and the refusals and hostile bytes (`hostile`).
#![allow(clippy::indexing_slicing, clippy::unwrap_used, reason = "tests")]

mod golden;
mod hostile;
mod images;

use super::*;

/// The error for a refused field value at `field`.
pub(super) fn bad(field: &str, fault: impl Into<FieldFault>) -> CdrError {
    CdrError::BadField {
        field: field.to_owned(),
        fault: fault.into(),
    }
}

pub(super) fn sample_pose() -> PoseStamped {
    PoseStamped {
        header: Header {
            stamp: Time {
                sec: 1,
                nanosec: 500_000_000,
            },
            frame_id: "probe".into(),
        },
        pose: Pose {
            position: Point {
                x: 1.0,
                y: -2.5,
                z: 0.25,
            },
            orientation: Quaternion {
                x: 0.5,
                y: -0.5,
                z: 0.5,
                w: 0.5,
            },
        },
    }
}

pub(super) fn sample_wrench() -> WrenchStamped {
    WrenchStamped {
        header: Header {
            stamp: Time {
                sec: 1_700_000_000,
                nanosec: 123_456_000,
            },
            frame_id: "probe_tip".into(),
        },
        wrench: Wrench {
            force: Vector3 {
                x: 0.0,
                y: 0.0,
                z: 5.0,
            },
            torque: Vector3 {
                x: 0.125,
                y: -0.0625,
                z: 0.0,
            },
        },
    }
}

/// Hand-computed. Offsets in the comments count from the byte after the encapsulation
/// header (the CDR alignment origin). rosbags 0.11.9 (ROS2_HUMBLE store) serialises the
/// same message to the same 84 bytes.
#[rustfmt::skip]
pub(super) const POSE_BYTES: [u8; 84] = [
    0x00, 0x01, 0x00, 0x00,                         // encapsulation CDR_LE
    0x01, 0x00, 0x00, 0x00,                         //  0: stamp.sec = 1
    0x00, 0x65, 0xcd, 0x1d,                         //  4: stamp.nanosec = 500_000_000 (0x1dcd6500)
    0x06, 0x00, 0x00, 0x00,                         //  8: frame_id length 6 ("probe" + NUL)
    b'p', b'r', b'o', b'b', b'e', 0x00,             // 12: "probe\0"
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00,             // 18: padding to 24 (f64 alignment)
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xf0, 0x3f, // 24: position.x = 1.0
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x04, 0xc0, // 32: position.y = -2.5
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xd0, 0x3f, // 40: position.z = 0.25
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xe0, 0x3f, // 48: orientation.x = 0.5
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xe0, 0xbf, // 56: orientation.y = -0.5
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xe0, 0x3f, // 64: orientation.z = 0.5
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xe0, 0x3f, // 72: orientation.w = 0.5
]; // 80: end

/// Hand-computed, offsets as for [`POSE_BYTES`].
#[rustfmt::skip]
pub(super) const WRENCH_BYTES: [u8; 76] = [
    0x00, 0x01, 0x00, 0x00,                         // encapsulation CDR_LE
    0x00, 0xf1, 0x53, 0x65,                         //  0: stamp.sec = 1_700_000_000 (0x6553f100)
    0x00, 0xca, 0x5b, 0x07,                         //  4: stamp.nanosec = 123_456_000 (0x075bca00)
    0x0a, 0x00, 0x00, 0x00,                         //  8: frame_id length 10 ("probe_tip" + NUL)
    b'p', b'r', b'o', b'b', b'e', b'_', b't', b'i', // 12: "probe_tip\0"
    b'p', 0x00,
    0x00, 0x00,                                     // 22: padding to 24
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, // 24: force.x = 0.0
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, // 32: force.y = 0.0
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x14, 0x40, // 40: force.z = 5.0
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xc0, 0x3f, // 48: torque.x = 0.125
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xb0, 0xbf, // 56: torque.y = -0.0625
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, // 64: torque.z = 0.0
]; // 72: end

/// The same pose, big-endian, as rosbags serialises it with `little_endian=False`.
#[rustfmt::skip]
pub(super) const POSE_BYTES_BE: [u8; 84] = [
    0x00, 0x00, 0x00, 0x00,                         // encapsulation CDR_BE
    0x00, 0x00, 0x00, 0x01,                         //  0: stamp.sec = 1
    0x1d, 0xcd, 0x65, 0x00,                         //  4: stamp.nanosec
    0x00, 0x00, 0x00, 0x06,                         //  8: frame_id length 6
    b'p', b'r', b'o', b'b', b'e', 0x00,             // 12: "probe\0"
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00,             // 18: padding
    0x3f, 0xf0, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, // 24: position.x = 1.0
    0xc0, 0x04, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, // 32: position.y = -2.5
    0x3f, 0xd0, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, // 40: position.z = 0.25
    0x3f, 0xe0, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, // 48: orientation.x = 0.5
    0xbf, 0xe0, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, // 56: orientation.y = -0.5
    0x3f, 0xe0, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, // 64: orientation.z = 0.5
    0x3f, 0xe0, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, // 72: orientation.w = 0.5
];
