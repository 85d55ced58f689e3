//! Fuzz target: see `teleecho_fuzz::stream_decoder_check`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| teleecho_fuzz::stream_decoder_check(data));
