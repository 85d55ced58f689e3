//! Interop with rosbags (Ternaris' pure-Python ROS 2 message store and CDR codec): rosbags
//! reads the bytes we write to the field values we meant, writes the same bytes back,
//! and we read its big-endian serialisation of each. A format is proven when an
//! implementation we did not write reads it.
//!
//! Two of the types are defined here, outside the crate, with `ros_message!` alone:
//! `sensor_msgs/msg/PointCloud2`, which rosbags knows from ROS 2 Humble, and a test type
//! with every field kind, which it learns from the `.msg` text below.
//!
//! The interpreter and the skip rules: `teleecho_testkit::python`. Every subprocess is
//! killed after 60 s.
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]

use std::fmt::Debug;
use std::fs;
use std::path::{Path, PathBuf};

use serde_json::{Value, json};
use teleecho_dataplane::ros2::{
    CdrMessage, CompressedImage, CompressedVideo, Header, Point, Pose, PoseStamped, Quaternion,
    Time, Vector3, Wrench, WrenchStamped,
};
use teleecho_testkit::python;

teleecho_dataplane::ros_message! {
    /// `sensor_msgs/msg/PointField`: one field of a point's layout.
    #[derive(Debug, Clone, PartialEq, Default)]
    pub struct PointField {
        /// Field name, e.g. `x`.
        pub name: String,
        /// Byte offset in the point.
        pub offset: u32,
        /// Element type (7 = float32).
        pub datatype: u8,
        /// Elements in the field.
        pub count: u32,
    }
    type_name = "sensor_msgs/msg/PointField";
}

teleecho_dataplane::ros_message! {
    /// `sensor_msgs/msg/PointCloud2`, as ROS 2 Humble defines it.
    #[derive(Debug, Clone, PartialEq, Default)]
    pub struct PointCloud2 {
        /// Stamp and frame.
        pub header: Header,
        /// Rows (1 for an unordered cloud).
        pub height: u32,
        /// Points per row.
        pub width: u32,
        /// The layout of one point.
        pub fields: Vec<PointField>,
        /// Byte order of `data`.
        pub is_bigendian: bool,
        /// Bytes per point.
        pub point_step: u32,
        /// Bytes per row.
        pub row_step: u32,
        /// The points.
        pub data: Vec<u8>,
        /// No invalid points.
        pub is_dense: bool,
    }
    type_name = "sensor_msgs/msg/PointCloud2";
}

/// The `.msg` definition of [`Kinds`] as rosbags parses it.
const KINDS_MSG: &str = "\
bool flag
int8 i8v
uint8 u8v
int16 i16v
uint16 u16v
int32 i32v
uint32 u32v
int64 i64v
uint64 u64v
float32 f32v
float64 f64v
string text
uint8[] blob
float64[] doubles
string[] names
float64[9] matrix
uint8[4] quad
builtin_interfaces/Time stamp
geometry_msgs/Point[] points
uint8 last
";

teleecho_dataplane::ros_message! {
    /// Every field kind the codec has, in an order that exercises each alignment.
    #[derive(Debug, Clone, PartialEq, Default)]
    pub struct Kinds {
        /// `bool`.
        pub flag: bool,
        /// `int8`.
        pub i8v: i8,
        /// `uint8`.
        pub u8v: u8,
        /// `int16`.
        pub i16v: i16,
        /// `uint16`.
        pub u16v: u16,
        /// `int32`.
        pub i32v: i32,
        /// `uint32`.
        pub u32v: u32,
        /// `int64`.
        pub i64v: i64,
        /// `uint64`.
        pub u64v: u64,
        /// `float32`.
        pub f32v: f32,
        /// `float64`.
        pub f64v: f64,
        /// `string`.
        pub text: String,
        /// `uint8[]`.
        pub blob: Vec<u8>,
        /// `float64[]`.
        pub doubles: Vec<f64>,
        /// `string[]`.
        pub names: Vec<String>,
        /// `float64[9]`.
        pub matrix: [f64; 9],
        /// `uint8[4]`.
        pub quad: [u8; 4],
        /// A nested message.
        pub stamp: Time,
        /// A sequence of messages.
        pub points: Vec<Point>,
        /// `uint8` last, so nothing pads the end.
        pub last: u8,
    }
    type_name = "teleecho_test_msgs/msg/Kinds";
}

fn script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/rosbags_cdr.py")
}

/// Decodes rosbags' big-endian bytes and compares with the message sent.
type BigEndianCheck = Box<dyn Fn(&[u8])>;

/// One message for rosbags: our bytes, the values rosbags must read, and how to check
/// the big-endian bytes it writes back.
struct Entry {
    name: String,
    type_name: &'static str,
    bytes: Vec<u8>,
    expect: Value,
    check_big_endian: BigEndianCheck,
}

fn entry<M: CdrMessage + PartialEq + Debug + 'static>(
    name: &str,
    message: M,
    expect: Value,
) -> Entry {
    let bytes = message.encode_cdr().expect("encodes");
    let name_owned = name.to_owned();
    Entry {
        name: name.to_owned(),
        type_name: M::TYPE_NAME,
        bytes,
        expect,
        check_big_endian: Box::new(move |big| {
            assert_eq!(big[..2], [0, 0], "{name_owned}: big-endian encapsulation");
            assert_eq!(
                M::decode_cdr(big).expect("we read rosbags' bytes"),
                message,
                "{name_owned}"
            );
        }),
    }
}

fn time_json(t: &Time) -> Value {
    json!({"sec": t.sec, "nanosec": t.nanosec})
}

fn header_json(h: &Header) -> Value {
    json!({"stamp": time_json(&h.stamp), "frame_id": h.frame_id})
}

fn xyz_json(x: f64, y: f64, z: f64) -> Value {
    json!({"x": x, "y": y, "z": z})
}

fn telemetry() -> Vec<Entry> {
    let pose = PoseStamped {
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
    };
    let pose_json = json!({
        "header": header_json(&pose.header),
        "pose": {
            "position": xyz_json(1.0, -2.5, 0.25),
            "orientation": {"x": 0.5, "y": -0.5, "z": 0.5, "w": 0.5},
        },
    });
    let wrench = WrenchStamped {
        header: Header {
            stamp: Time::from_micros(1_700_000_000_123_456),
            frame_id: "probe_tip".into(),
        },
        wrench: Wrench {
            force: Vector3 {
                x: 0.1,
                y: -0.2,
                z: 6.5,
            },
            torque: Vector3 {
                x: 0.01,
                y: 0.0,
                z: -0.02,
            },
        },
    };
    let wrench_json = json!({
        "header": header_json(&wrench.header),
        "wrench": {"force": xyz_json(0.1, -0.2, 6.5), "torque": xyz_json(0.01, 0.0, -0.02)},
    });
    vec![
        entry("pose", pose, pose_json),
        entry("wrench", wrench, wrench_json),
    ]
}

fn images() -> Vec<Entry> {
    let mut entries = Vec::new();
    for (i, (frame_id, format, len)) in [
        ("camera", "jpeg", 4),
        ("", "png", 0),
        ("cam1_optical", "jpeg", 1001),
    ]
    .into_iter()
    .enumerate()
    {
        let data: Vec<u8> = (0..len).map(|b| (b * 7 + i) as u8).collect();
        let stamp = Time {
            sec: 2 + i as i32,
            nanosec: 250_000_000,
        };
        let header = Header {
            stamp,
            frame_id: frame_id.into(),
        };
        let image = CompressedImage {
            header: header.clone(),
            format: format.into(),
            data: data.clone(),
        };
        let expect = json!({"header": header_json(&header), "format": format, "data": data});
        entries.push(entry(&format!("image{i}"), image, expect));
        let video = CompressedVideo {
            timestamp: stamp,
            frame_id: frame_id.into(),
            data: data.clone(),
            format: ["h264", "h265", "av1"][i].into(),
        };
        let expect = json!({
            "timestamp": time_json(&stamp),
            "frame_id": frame_id,
            "data": data,
            "format": video.format,
        });
        entries.push(entry(&format!("video{i}"), video, expect));
    }
    entries
}

fn point_cloud() -> Entry {
    let field = |name: &str, offset| PointField {
        name: name.into(),
        offset,
        datatype: 7,
        count: 1,
    };
    let points: [[f32; 3]; 2] = [[0.5, -0.25, 1.0], [0.125, 2.0, -3.5]];
    let cloud = PointCloud2 {
        header: Header {
            stamp: Time { sec: 7, nanosec: 1 },
            frame_id: "robot_base".into(),
        },
        height: 1,
        width: 2,
        fields: vec![field("x", 0), field("y", 4), field("z", 8)],
        is_bigendian: false,
        point_step: 12,
        row_step: 24,
        data: points
            .iter()
            .flatten()
            .flat_map(|v| v.to_le_bytes())
            .collect(),
        is_dense: true,
    };
    let expect = json!({
        "header": header_json(&cloud.header),
        "height": 1, "width": 2,
        "fields": cloud.fields.iter().map(|f| json!({
            "name": f.name, "offset": f.offset, "datatype": f.datatype, "count": f.count,
        })).collect::<Vec<_>>(),
        "is_bigendian": false, "point_step": 12, "row_step": 24,
        "data": cloud.data, "is_dense": true,
    });
    entry("cloud", cloud, expect)
}

fn kinds(count: usize) -> Vec<Entry> {
    let mut state = 0x9e37_79b9_7f4a_7c15_u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let words = ["", "a", "ab", "abc", "probe_tip", "é", "日本"];
    (0..count)
        .map(|i| {
            let (a, b, c) = (next(), next(), next());
            let kinds = Kinds {
                flag: a & 1 == 1,
                i8v: a as i8,
                u8v: (a >> 8) as u8,
                i16v: (a >> 16) as i16,
                u16v: (a >> 32) as u16,
                i32v: b as i32,
                u32v: (b >> 32) as u32,
                i64v: c as i64,
                u64v: c.rotate_left(17),
                f32v: (a as i32) as f32 * 1e-3,
                f64v: (b as i64) as f64 * 1e-9,
                text: words[(a % 7) as usize].repeat((b % 4) as usize),
                blob: (0..c % 11).map(|k| (k * 37) as u8).collect(),
                doubles: (0..a % 4).map(|k| k as f64 - 1.5).collect(),
                names: (0..b % 4)
                    .map(|k| words[(k % 7) as usize].to_owned())
                    .collect(),
                matrix: std::array::from_fn(|k| k as f64 * 0.5 - (i as f64)),
                quad: (b as u32).to_le_bytes(),
                stamp: Time {
                    sec: (c >> 8) as i32,
                    nanosec: (a % 1_000_000_000) as u32,
                },
                points: (0..c % 3)
                    .map(|k| Point {
                        x: k as f64,
                        y: -(k as f64),
                        z: 0.25,
                    })
                    .collect(),
                last: 0x7e,
            };
            let expect = json!({
                "flag": kinds.flag, "i8v": kinds.i8v, "u8v": kinds.u8v,
                "i16v": kinds.i16v, "u16v": kinds.u16v, "i32v": kinds.i32v,
                "u32v": kinds.u32v, "i64v": kinds.i64v, "u64v": kinds.u64v,
                "f32v": f64::from(kinds.f32v), "f64v": kinds.f64v, "text": kinds.text,
                "blob": kinds.blob, "doubles": kinds.doubles, "names": kinds.names,
                "matrix": kinds.matrix, "quad": kinds.quad, "stamp": time_json(&kinds.stamp),
                "points": kinds.points.iter().map(|p| xyz_json(p.x, p.y, p.z)).collect::<Vec<_>>(),
                "last": kinds.last,
            });
            entry(&format!("kinds{i}"), kinds, expect)
        })
        .collect()
}

#[test]
fn rosbags_reads_what_we_write_and_we_read_what_it_writes() {
    let test = "rosbags_reads_what_we_write_and_we_read_what_it_writes";
    if !python::available(test, &script(), "rosbags") {
        return;
    }
    let mut entries = telemetry();
    entries.extend(images());
    entries.push(point_cloud());
    entries.extend(kinds(40));

    let dir = tempfile::tempdir().unwrap();
    for e in &entries {
        fs::write(dir.path().join(format!("{}.cdr", e.name)), &e.bytes).unwrap();
    }
    let manifest = json!({
        "definitions": {
            // Foxglove's ROS 2 schema (its "CompressedVideo" documentation); not in the
            // ROS 2 Humble store.
            "foxglove_msgs/msg/CompressedVideo":
                "builtin_interfaces/Time timestamp\nstring frame_id\nuint8[] data\nstring format\n",
            "teleecho_test_msgs/msg/Kinds": KINDS_MSG,
        },
        "messages": entries.iter().map(|e| json!({
            "name": e.name, "type": e.type_name, "expect": e.expect,
        })).collect::<Vec<_>>(),
    });
    fs::write(dir.path().join("manifest.json"), manifest.to_string()).unwrap();

    let out = python::run(&script(), &["check", dir.path().to_str().unwrap()]).unwrap();
    python::check(&out, "rosbags reads our CDR");
    for e in &entries {
        let big = fs::read(dir.path().join(format!("{}.be.cdr", e.name))).unwrap();
        (e.check_big_endian)(&big);
    }
}
