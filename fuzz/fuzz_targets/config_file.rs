//! Fuzz target: see `teleecho_fuzz::config_file_check`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| teleecho_fuzz::config_file_check(data));
