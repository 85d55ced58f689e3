//! `geometry_msgs`: points, vectors, orientations, poses, wrenches and their stamped
//! forms, as the ambulance's telemetry publishes them.

use crate::ros_message;

use super::Header;

ros_message! {
    /// `geometry_msgs/msg/Point`: a position, metres. Layout: `x`, `y`, `z` float64.
    #[derive(Debug, Clone, Copy, PartialEq, Default)]
    pub struct Point {
        /// X coordinate.
        pub x: f64,
        /// Y coordinate.
        pub y: f64,
        /// Z coordinate.
        pub z: f64,
    }
    type_name = "geometry_msgs/msg/Point";
}

ros_message! {
    /// `geometry_msgs/msg/Vector3`: a free vector. Layout: `x`, `y`, `z` float64.
    #[derive(Debug, Clone, Copy, PartialEq, Default)]
    pub struct Vector3 {
        /// X component.
        pub x: f64,
        /// Y component.
        pub y: f64,
        /// Z component.
        pub z: f64,
    }
    type_name = "geometry_msgs/msg/Vector3";
}

ros_message! {
    /// `geometry_msgs/msg/Quaternion`: an orientation. Layout: `x`, `y`, `z`, `w` float64.
    ///
    /// The codec does not check the norm (ROS does not either); finiteness is checked.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct Quaternion {
        /// X (vector part).
        pub x: f64,
        /// Y (vector part).
        pub y: f64,
        /// Z (vector part).
        pub z: f64,
        /// W (scalar part).
        pub w: f64,
    }
    type_name = "geometry_msgs/msg/Quaternion";
}

impl Quaternion {
    /// The identity rotation (0, 0, 0, 1), ROS's default value.
    pub const IDENTITY: Quaternion = Quaternion {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    };
}

impl Default for Quaternion {
    fn default() -> Self {
        Quaternion::IDENTITY
    }
}

ros_message! {
    /// `geometry_msgs/msg/Pose`: a position and an orientation.
    ///
    /// Layout: `position` [`Point`] (3 float64), `orientation` [`Quaternion`] (4 float64).
    #[derive(Debug, Clone, Copy, PartialEq, Default)]
    pub struct Pose {
        /// Position, metres.
        pub position: Point,
        /// Orientation.
        pub orientation: Quaternion,
    }
    type_name = "geometry_msgs/msg/Pose";
}

impl From<teleecho_protocol::Pose> for Pose {
    fn from(pose: teleecho_protocol::Pose) -> Self {
        let [x, y, z] = pose.translation_m;
        let [qx, qy, qz, qw] = pose.rotation_xyzw;
        Pose {
            position: Point { x, y, z },
            orientation: Quaternion {
                x: qx,
                y: qy,
                z: qz,
                w: qw,
            },
        }
    }
}

impl From<Pose> for teleecho_protocol::Pose {
    fn from(pose: Pose) -> Self {
        let Pose {
            position: p,
            orientation: q,
        } = pose;
        teleecho_protocol::Pose {
            translation_m: [p.x, p.y, p.z],
            rotation_xyzw: [q.x, q.y, q.z, q.w],
        }
    }
}

ros_message! {
    /// `geometry_msgs/msg/Wrench`: force and torque.
    ///
    /// Layout: `force` [`Vector3`] (newtons), `torque` [`Vector3`] (newton metres).
    #[derive(Debug, Clone, Copy, PartialEq, Default)]
    pub struct Wrench {
        /// Force, newtons.
        pub force: Vector3,
        /// Torque, newton metres.
        pub torque: Vector3,
    }
    type_name = "geometry_msgs/msg/Wrench";
}

ros_message! {
    /// `geometry_msgs/msg/PoseStamped`: a pose with a header. Published on
    /// `teleecho/<fleet>/<ambulance>/probe_pose` (the probe tip in the robot base frame).
    ///
    /// Layout after the 4-byte encapsulation header (offsets from its end):
    ///
    /// | offset | field |
    /// |---|---|
    /// | 0 | `header.stamp.sec` int32 |
    /// | 4 | `header.stamp.nanosec` uint32 |
    /// | 8 | `header.frame_id` length `L` (uint32, counts the NUL) |
    /// | 12 | `L` bytes: frame id, NUL |
    /// | 12 + L | zero padding up to a multiple of 8 (`P`) |
    /// | P | `pose.position` x, y, z float64 |
    /// | P + 24 | `pose.orientation` x, y, z, w float64 |
    ///
    /// `P + 56` bytes in all, plus the header: 84 bytes for a 5-character frame id.
    #[derive(Debug, Clone, PartialEq, Default)]
    pub struct PoseStamped {
        /// When and in which frame.
        pub header: Header,
        /// The pose.
        pub pose: Pose,
    }
    type_name = "geometry_msgs/msg/PoseStamped";
}

ros_message! {
    /// `geometry_msgs/msg/WrenchStamped`: a wrench with a header. Published on
    /// `teleecho/<fleet>/<ambulance>/wrench` (force/torque at the probe tip, probe tip
    /// frame).
    ///
    /// Layout after the 4-byte encapsulation header (offsets from its end):
    ///
    /// | offset | field |
    /// |---|---|
    /// | 0 | `header.stamp.sec` int32 |
    /// | 4 | `header.stamp.nanosec` uint32 |
    /// | 8 | `header.frame_id` length `L` (uint32, counts the NUL) |
    /// | 12 | `L` bytes: frame id, NUL |
    /// | 12 + L | zero padding up to a multiple of 8 (`P`) |
    /// | P | `wrench.force` x, y, z float64 |
    /// | P + 24 | `wrench.torque` x, y, z float64 |
    ///
    /// `P + 48` bytes in all, plus the header: 76 bytes for `probe_tip`.
    #[derive(Debug, Clone, PartialEq, Default)]
    pub struct WrenchStamped {
        /// When and in which frame.
        pub header: Header,
        /// The wrench.
        pub wrench: Wrench,
    }
    type_name = "geometry_msgs/msg/WrenchStamped";
}
