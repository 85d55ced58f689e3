//! The one place the shells read the OS clock. Cores take `now` as an argument; clippy's
//! `disallowed-methods` bans `Instant::now` everywhere else so that stays true.

use std::time::Instant;

/// The current monotonic instant.
#[allow(clippy::disallowed_methods, reason = "the shells' single clock read")]
pub fn now() -> Instant {
    Instant::now()
}

/// Wall-clock time in nanoseconds since the Unix epoch, for stamps that another process
/// compares with its own wall clock (point-cloud capture times, ROS 2 headers). Not
/// monotonic: never use it to measure durations inside one process.
#[allow(
    clippy::disallowed_methods,
    reason = "the shells' single wall-clock read"
)]
pub fn unix_now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}
