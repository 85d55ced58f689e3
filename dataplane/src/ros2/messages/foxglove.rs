//! `foxglove_msgs`: Foxglove's schemas as ROS 2 messages, for viewers that decode them
//! natively (Foxglove's "CompressedVideo" schema documentation gives the field order).

use std::borrow::Cow;

use crate::ros_message;

use super::{IMAGE_LIMITS, Time};

ros_message! {
    /// `foxglove_msgs/msg/CompressedVideo`: one frame of a compressed video bitstream
    /// (`builtin_interfaces/Time timestamp`, `string frame_id`, `uint8[] data`,
    /// `string format`). Unlike `sensor_msgs` there is no `Header`: the stamp and frame are
    /// fields of their own, and `format` comes after the data.
    ///
    /// Layout after the 4-byte encapsulation header (offsets from its end):
    ///
    /// | offset | field |
    /// |---|---|
    /// | 0 | `timestamp.sec` int32 |
    /// | 4 | `timestamp.nanosec` uint32 |
    /// | 8 | `frame_id` length `L` (uint32, counts the NUL) |
    /// | 12 | `L` bytes: frame id, NUL |
    /// | `D` = 12 + L rounded up to 4 | `data` byte count `N` (uint32) |
    /// | D + 4 | `N` bytes of data |
    /// | `F` = D + 4 + N rounded up to 4 | `format` length `M` (uint32, counts the NUL) |
    /// | F + 4 | `M` bytes: format, NUL |
    ///
    /// `F + 4 + M` bytes in all, plus the header: 45 bytes for frame id `camera`, 5 bytes of
    /// data and format `h264`. `data` holds at most [`MAX_IMAGE_BYTES`](super::MAX_IMAGE_BYTES).
    #[derive(Debug, Clone, PartialEq, Eq, Default)]
    pub struct CompressedVideo {
        /// When the frame was captured.
        pub timestamp: Time,
        /// The camera's optical frame.
        pub frame_id: Cow<'static, str>,
        /// The frame's packets: for `h264` and `h265`, Annex B NAL units decoding to exactly
        /// one picture (a keyframe carries its parameter sets).
        pub data: Vec<u8>,
        /// The codec: `h264`, `h265`, `vp9` or `av1`.
        pub format: Cow<'static, str>,
    }
    type_name = "foxglove_msgs/msg/CompressedVideo";
    limits = IMAGE_LIMITS;
}
