//! Fuzz target: any bytes given to the torso model file decoder give a model that passes
//! every content check and re-encodes to a file decoding to the same model, or a typed
//! error; never a panic (`teleecho_master_core::shape::decode`).
#![no_main]
#![allow(
    clippy::expect_used,
    clippy::panic,
    reason = "a fuzz target reports by panicking"
)]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    use teleecho_master_core::shape::{decode, encode, validate};
    if let Ok(model) = decode(data) {
        assert!(validate(&model).is_ok(), "decoded an invalid model");
        let bytes = encode(&model).expect("a decoded model re-encodes");
        assert!(
            decode(&bytes).expect("and decodes") == model,
            "round trip changed the model"
        );
    }
});
