//! Fuzz target: see `teleecho_fuzz::roundtrip_check`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| teleecho_fuzz::roundtrip_check(data));
