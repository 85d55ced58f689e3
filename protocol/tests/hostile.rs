//! Hostile input: 10,000+ random, truncated and mutated frames, and the committed corpus.
//! Every one must decode to a typed error (or, for a mutation, a valid message), never panic.
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]

mod common;

use std::path::Path;

use rand::{Rng, RngCore};
use teleecho_protocol::frame::HEADER_LEN;
use teleecho_protocol::{
    DecodeError, FrameDecoder, MAX_PAYLOAD_LEN, Message, Validate, decode_frame, encode_frame,
};

fn valid_frames(count: usize, seed: u64) -> Vec<Vec<u8>> {
    let mut messages = common::Messages::seeded(seed);
    let mut frames = Vec::new();
    while frames.len() < count {
        if let Some(message) = messages.next_message()
            && let Ok(frame) = encode_frame(&message)
        {
            frames.push(frame);
        }
    }
    frames
}

/// A decode that succeeds must yield a message that is valid and survives its own round trip.
fn assert_sound(result: Result<(Message, usize), DecodeError>) -> bool {
    match result {
        Ok((message, _)) => {
            assert!(message.validate().is_ok());
            let again = encode_frame(&message).expect("a decoded message re-encodes");
            assert_eq!(decode_frame(&again).expect("and decodes").0, message);
            true
        }
        Err(_) => false,
    }
}

#[test]
fn random_bytes_are_refused() {
    let mut messages = common::Messages::seeded(1);
    let mut buffer = vec![0u8; 2048];
    let mut errors = 0;
    for i in 0..4_000 {
        let len = messages.rng().random_range(0..buffer.len());
        let bytes = buffer.get_mut(..len).expect("in range");
        messages.rng().fill_bytes(bytes);
        if i % 2 == 0 && len >= HEADER_LEN {
            // Half get a plausible header so the payload decoder sees the garbage.
            let payload_len = u32::try_from(len - HEADER_LEN).expect("small");
            bytes[..HEADER_LEN]
                .copy_from_slice(&teleecho_protocol::FrameHeader { payload_len }.to_bytes());
        }
        if !assert_sound(decode_frame(bytes)) {
            errors += 1;
        }
        // The streaming decoder must agree that garbage is garbage, without panicking.
        let _ = FrameDecoder::new().push(bytes);
    }
    assert!(
        errors > 3_900,
        "random bytes decoded too often: {errors} errors"
    );
}

#[test]
fn every_truncation_is_reported_as_truncated() {
    let mut checked = 0;
    for frame in valid_frames(100, 2) {
        for cut in 0..frame.len() {
            let prefix = frame.get(..cut).expect("in range");
            match decode_frame(prefix) {
                Err(DecodeError::Truncated { needed, have }) => {
                    assert_eq!(have, cut);
                    assert!(needed > cut);
                }
                other => panic!("cut at {cut}/{} gave {other:?}", frame.len()),
            }
            // The streaming decoder just waits for more.
            assert_eq!(FrameDecoder::new().push(prefix).into_result(), Ok(vec![]));
            checked += 1;
        }
    }
    assert!(checked >= 3_000, "only {checked} truncations");
}

#[test]
fn mutated_frames_decode_to_errors_or_sound_messages() {
    let mut messages = common::Messages::seeded(3);
    let frames = valid_frames(200, 4);
    let (mut refused, mut survived) = (0, 0);
    for i in 0..4_000 {
        let mut frame = frames[i % frames.len()].clone();
        let flips = messages.rng().random_range(1..=4);
        for _ in 0..flips {
            let at = messages.rng().random_range(0..frame.len());
            frame[at] ^= 1 << messages.rng().random_range(0..8);
        }
        if assert_sound(decode_frame(&frame)) {
            survived += 1;
        } else {
            refused += 1;
        }
    }
    assert!(
        refused > 1_000 && survived > 100,
        "refused {refused}, survived {survived}"
    );
}

#[test]
fn oversized_announcement_is_refused_before_buffering() {
    let mut header = teleecho_protocol::FrameHeader { payload_len: 0 }.to_bytes();
    header[4..].copy_from_slice(&(MAX_PAYLOAD_LEN + 1).to_le_bytes());
    let mut decoder = FrameDecoder::new();
    assert_eq!(
        decoder.push(&header).into_result(),
        Err(DecodeError::TooLarge {
            announced: MAX_PAYLOAD_LEN + 1,
            max: MAX_PAYLOAD_LEN
        })
    );
    assert_eq!(decoder.buffered(), HEADER_LEN);
}

/// Each corpus file is named `<expected error>__<what it is>.bin`.
#[test]
fn committed_corpus_gives_the_expected_errors() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/hostile_corpus");
    let mut count = 0;
    for entry in std::fs::read_dir(&dir).expect("corpus dir") {
        let path = entry.expect("entry").path();
        if path.extension().and_then(|e| e.to_str()) != Some("bin") {
            continue;
        }
        let name = path
            .file_stem()
            .and_then(|s| s.to_str())
            .expect("utf-8 name");
        let expected = name.split("__").next().expect("prefix");
        let bytes = std::fs::read(&path).expect("read");
        let got = match decode_frame(&bytes) {
            Ok(_) => "ok",
            Err(DecodeError::Truncated { .. }) => "truncated",
            Err(DecodeError::BadMagic { .. }) => "bad_magic",
            Err(DecodeError::UnsupportedVersion { .. }) => "unsupported_version",
            Err(DecodeError::ReservedFlags { .. }) => "reserved_flags",
            Err(DecodeError::TooLarge { .. }) => "too_large",
            Err(DecodeError::Malformed(_)) => "malformed",
            Err(DecodeError::TrailingBytes { .. }) => "trailing_bytes",
            Err(DecodeError::Invalid(_)) => "invalid",
        };
        assert_eq!(got, expected, "{name}");
        count += 1;
    }
    assert!(count >= 15, "corpus has only {count} files");
}
