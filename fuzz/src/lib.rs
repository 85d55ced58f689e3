//! fuzz helpers
