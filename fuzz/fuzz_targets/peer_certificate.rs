//! Fuzz target: see `teleecho_fuzz::peer_certificate_check`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| teleecho_fuzz::peer_certificate_check(data));
