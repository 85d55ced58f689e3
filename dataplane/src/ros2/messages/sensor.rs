//! `sensor_msgs`: camera images for the data plane.

use std::borrow::Cow;

use crate::ros_message;
use crate::ros2::{CdrLimits, MAX_FRAME_ID_LEN};

use super::Header;

/// Most bytes in one compressed image or video frame (16 MiB): a 4K JPEG or an H.264
/// keyframe is a few megabytes.
pub const MAX_IMAGE_BYTES: usize = 16 << 20;

/// Limits of the image messages: strings (frame id, format) as short as telemetry's,
/// `data` up to [`MAX_IMAGE_BYTES`].
pub const IMAGE_LIMITS: CdrLimits = CdrLimits {
    max_string_len: MAX_FRAME_ID_LEN,
    max_sequence_len: MAX_IMAGE_BYTES,
};

ros_message! {
    /// `sensor_msgs/msg/CompressedImage`: one compressed camera image
    /// (`std_msgs/Header header`, `string format`, `uint8[] data`).
    ///
    /// Layout after the 4-byte encapsulation header (offsets from its end):
    ///
    /// | offset | field |
    /// |---|---|
    /// | 0 | `header.stamp.sec` int32 |
    /// | 4 | `header.stamp.nanosec` uint32 |
    /// | 8 | `header.frame_id` length `L` (uint32, counts the NUL) |
    /// | 12 | `L` bytes: frame id, NUL |
    /// | `F` = 12 + L rounded up to 4 | `format` length `M` (uint32, counts the NUL) |
    /// | F + 4 | `M` bytes: format, NUL |
    /// | `D` = F + 4 + M rounded up to 4 | `data` byte count `N` (uint32) |
    /// | D + 4 | `N` bytes of data, no padding after |
    ///
    /// `D + 4 + N` bytes in all, plus the header: 44 bytes for frame id `camera`, format
    /// `jpeg` and 4 bytes of data. `data` holds at most [`MAX_IMAGE_BYTES`].
    #[derive(Debug, Clone, PartialEq, Eq, Default)]
    pub struct CompressedImage {
        /// Acquisition time and the camera's optical frame.
        pub header: Header,
        /// How `data` is compressed, e.g. `jpeg`, `png` (the image transport's format
        /// string).
        pub format: Cow<'static, str>,
        /// The compressed image.
        pub data: Vec<u8>,
    }
    type_name = "sensor_msgs/msg/CompressedImage";
    limits = IMAGE_LIMITS;
}
