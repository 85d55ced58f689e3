//! The ROS 2 message types TeleEcho carries, one file per ROS package family. Each is a
//! struct defined through [`ros_message!`](crate::ros_message), its layout in its doc
//! comment.

mod foxglove;
mod geometry;
mod header;
mod sensor;

pub use foxglove::CompressedVideo;
pub use geometry::{Point, Pose, PoseStamped, Quaternion, Vector3, Wrench, WrenchStamped};
pub use header::{Header, Time};
pub use sensor::{CompressedImage, IMAGE_LIMITS, MAX_IMAGE_BYTES};
