//! The one place the shells read the OS clock. Cores take `now` as an argument; clippy's
//! `disallowed-methods` bans `Instant::now` everywhere else so that stays true.

use std::time::Instant;

/// The current monotonic instant.
#[allow(clippy::disallowed_methods, reason = "the shells' single clock read")]
pub fn now() -> Instant {
    Instant::now()
}
