//! Fuzz target: see `teleecho_fuzz::decode_cloud_check`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| teleecho_fuzz::decode_cloud_check(data));
