//! `builtin_interfaces/msg/Time` and `std_msgs/msg/Header`: the stamp and frame every
//! stamped message starts with.

use std::borrow::Cow;

use crate::ros_message;
use crate::ros2::{CdrError, FieldFault};

ros_message! {
    /// `builtin_interfaces/msg/Time`: a point in time as seconds and nanoseconds.
    ///
    /// Layout: `sec` int32 (aligned to 4), `nanosec` uint32 (aligned to 4). 8 bytes.
    /// `nanosec` must be below 1e9 (refused both ways otherwise).
    ///
    /// TeleEcho stamps telemetry with the ambulance's link clock (microseconds since its
    /// epoch, see [`Time::from_micros`]), not with Unix time.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
    pub struct Time {
        /// Whole seconds.
        pub sec: i32,
        /// Nanoseconds past `sec`, below 1e9.
        pub nanosec: u32,
    }
    type_name = "builtin_interfaces/msg/Time";
    check = Time::check_nanosec;
}

impl Time {
    /// A time from microseconds since an epoch (the link clock's `*_us` fields).
    ///
    /// Saturates at `i32::MAX` seconds plus 999 999 999 ns (about 68 years).
    pub fn from_micros(micros: u64) -> Time {
        match i32::try_from(micros / 1_000_000) {
            Ok(sec) => Time {
                sec,
                // < 1e6 * 1000 = 1e9, fits in u32.
                nanosec: u32::try_from(micros % 1_000_000).map_or(0, |us| us * 1000),
            },
            Err(_) => Time {
                sec: i32::MAX,
                nanosec: 999_999_999,
            },
        }
    }

    /// Microseconds since the epoch, dropping sub-microsecond digits; `None` for a negative
    /// time or one with `nanosec >= 1e9`.
    pub fn to_micros(&self) -> Option<u64> {
        let sec = u64::try_from(self.sec).ok()?;
        if self.nanosec >= 1_000_000_000 {
            return None;
        }
        Some(sec * 1_000_000 + u64::from(self.nanosec / 1000))
    }

    /// The type-level check: a normalised time has `nanosec < 1e9`.
    fn check_nanosec(&self) -> Result<(), CdrError> {
        if self.nanosec >= 1_000_000_000 {
            return Err(CdrError::field_fault(FieldFault::BadNanosec {
                nanosec: self.nanosec,
            })
            .in_field("nanosec"));
        }
        Ok(())
    }
}

ros_message! {
    /// `std_msgs/msg/Header`: when a sample was taken and in which frame.
    ///
    /// Layout: `stamp` [`Time`] (8 bytes), then `frame_id` string: uint32 length counting
    /// the NUL (aligned to 4), the UTF-8 bytes, a NUL. 13 bytes for an empty frame id.
    #[derive(Debug, Clone, PartialEq, Eq, Hash, Default)]
    pub struct Header {
        /// When the sample was measured.
        pub stamp: Time,
        /// The coordinate frame of the data, e.g. `probe_tip` (docs/frames.md). A `Cow` so
        /// a real-time loop can publish a `&'static str` without allocating; decoding
        /// yields `Cow::Owned`.
        pub frame_id: Cow<'static, str>,
    }
    type_name = "std_msgs/msg/Header";
}
