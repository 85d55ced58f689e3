//! Writes the hostile-input corpus in `tests/hostile_corpus/` (also the fuzzers' seeds).
//! Each file is named `<expected error>__<what it is>.bin`; `tests/hostile.rs` checks them.
//!
//! Run: `cargo run --example make_hostile_corpus`
#![allow(clippy::print_stdout, clippy::expect_used, missing_docs)]

use std::path::Path;

use teleecho_protocol::frame::{HEADER_LEN, MAGIC, WIRE_VERSION};
use teleecho_protocol::*;

fn header(len: u32) -> Vec<u8> {
    FrameHeader { payload_len: len }.to_bytes().to_vec()
}

/// A frame around `payload` with no validation (so it can carry invalid values).
fn raw_frame(payload: &[u8]) -> Vec<u8> {
    let mut frame = header(u32::try_from(payload.len()).expect("small"));
    frame.extend_from_slice(payload);
    frame
}

fn unchecked(message: &Message) -> Vec<u8> {
    raw_frame(&postcard::to_allocvec(message).expect("serialize"))
}

fn plan(waypoints: Vec<Waypoint>) -> Message {
    Message::Command(Command {
        nonce: SessionNonce([1; 16]),
        seq: 1,
        body: CommandBody::Plan(Plan {
            plan_id: PlanId(1),
            label: "FAST RUQ".into(),
            waypoints,
            robot_base_from_goal: Pose::IDENTITY,
            contact_force_n: 5.0,
            max_speed_m_per_s: 0.1,
            scan: Vec::new(),
            force_band_n: 1.0,
        }),
    })
}

fn waypoint(time_from_start_s: f64) -> Waypoint {
    Waypoint {
        time_from_start_s,
        robot_base_from_probe_tip: Pose::IDENTITY,
    }
}

fn main() {
    let heartbeat = Message::Heartbeat(Heartbeat {
        seq: 1,
        sent_at_us: 2,
        last_seen: None,
    });
    let ack = encode_frame(&Message::Ack(Ack { command_seq: 3 })).expect("valid");
    let mut cases: Vec<(&str, Vec<u8>)> = vec![
        ("truncated__empty", vec![]),
        (
            "truncated__half_header",
            vec![MAGIC[0], MAGIC[1], WIRE_VERSION],
        ),
        ("truncated__payload_short", {
            let mut f = header(100);
            f.extend_from_slice(&[3; 10]);
            f
        }),
        (
            "bad_magic__http_request",
            b"GET / HTTP/1.1\r\nHost: x\r\n\r\n".to_vec(),
        ),
        ("bad_magic__zeros", vec![0; 32]),
        ("unsupported_version__v2", {
            let mut f = unchecked(&heartbeat);
            f[2] = 2;
            f
        }),
        ("unsupported_version__v0", {
            let mut f = unchecked(&heartbeat);
            f[2] = 0;
            f
        }),
        ("reserved_flags__flag_set", {
            let mut f = unchecked(&heartbeat);
            f[3] = 0x80;
            f
        }),
        ("too_large__max_plus_one", header(MAX_PAYLOAD_LEN + 1)),
        ("too_large__u32_max", {
            let mut f = header(0);
            f[4..HEADER_LEN].copy_from_slice(&u32::MAX.to_le_bytes());
            f
        }),
        ("malformed__zero_length_payload", header(0)),
        ("malformed__unknown_message_tag", raw_frame(&[99, 1, 2, 3])),
        ("malformed__unknown_command_tag", {
            let mut p = vec![4];
            p.extend_from_slice(&[7; 16]);
            p.extend_from_slice(&[1, 42]);
            raw_frame(&p)
        }),
        ("malformed__huge_waypoint_count", {
            // Command, nonce, seq 1, body Plan, plan_id 1, label "", then a count of 2^63.
            let mut p = vec![4];
            p.extend_from_slice(&[7; 16]);
            p.extend_from_slice(&[1, 0, 1, 0]);
            p.extend_from_slice(&[0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x01]);
            raw_frame(&p)
        }),
        ("malformed__huge_string_length", {
            // Hello, version 1, role console, then a string length of 2^35.
            raw_frame(&[0, 1, 1, 0x80, 0x80, 0x80, 0x80, 0x80, 0x01, b'x'])
        }),
        ("malformed__bad_utf8", raw_frame(&[0, 1, 1, 2, 0xff, 0xfe])),
        (
            "malformed__overlong_varint",
            raw_frame(&[
                5, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0x01,
            ]),
        ),
        ("malformed__bad_bool", {
            // Status: at_us 1, mode Idle, estop_latched = 2.
            raw_frame(&[9, 1, 0, 2, 0, 0, 0])
        }),
        ("malformed__bad_option_tag", raw_frame(&[3, 1, 2, 7])),
        ("malformed__unknown_role", raw_frame(&[0, 1, 9, 0])),
        ("trailing_bytes__ack_plus_garbage", {
            let mut p = ack[HEADER_LEN..].to_vec();
            p.extend_from_slice(b"junk");
            raw_frame(&p)
        }),
        (
            "invalid__nan_force",
            unchecked(&Message::WrenchSample(WrenchSample {
                measured_at_us: 1,
                force_n: [0.0, f64::NAN, 5.0],
                torque_n_m: [0.0; 3],
            })),
        ),
        (
            "invalid__infinite_joint",
            unchecked(&Message::RobotState(RobotState {
                measured_at_us: 1,
                mode: RobotMode::Idle,
                robot_base_from_probe_tip: Pose::IDENTITY,
                joint_positions_rad: [0.0, 0.0, f64::INFINITY, 0.0, 0.0, 0.0, 0.0],
                joint_velocities_rad_per_s: [0.0; 7],
                active_plan: None,
            })),
        ),
        (
            "invalid__non_unit_quaternion",
            unchecked(&plan(vec![Waypoint {
                time_from_start_s: 0.0,
                robot_base_from_probe_tip: Pose {
                    translation_m: [0.0; 3],
                    rotation_xyzw: [0.0, 0.0, 0.0, 2.0],
                },
            }])),
        ),
        (
            "invalid__waypoint_times_not_increasing",
            unchecked(&plan(vec![waypoint(0.0), waypoint(1.0), waypoint(1.0)])),
        ),
        ("invalid__plan_without_waypoints", unchecked(&plan(vec![]))),
        (
            "invalid__text_too_long",
            unchecked(&Message::Hello(Hello {
                protocol_version: PROTOCOL_VERSION,
                role: Role::Console,
                software_version: "v".repeat(300),
            })),
        ),
        ("ok__heartbeat", encode_frame(&heartbeat).expect("valid")),
    ];
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/hostile_corpus");
    std::fs::create_dir_all(&dir).expect("create corpus dir");
    for (name, bytes) in cases.drain(..) {
        std::fs::write(dir.join(format!("{name}.bin")), &bytes).expect("write");
        println!("{name}: {} bytes", bytes.len());
    }
}
