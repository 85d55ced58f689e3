//! Fuzz target: see `teleecho_fuzz::decode_frame_check`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| teleecho_fuzz::decode_frame_check(data));
