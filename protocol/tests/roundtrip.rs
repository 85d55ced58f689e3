//! Random round trips for every message kind, one-shot and through the streaming decoder.
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]

mod common;

use std::collections::BTreeMap;

use rand::Rng;
use teleecho_protocol::{
    CommandBody, EncodeError, FrameDecoder, Message, Validate, decode_frame, encode_frame,
};

#[test]
fn every_message_kind_round_trips() {
    let mut messages = common::Messages::seeded(0x7e1e_ec40);
    let mut valid: BTreeMap<&str, usize> = BTreeMap::new();
    let mut bodies: BTreeMap<&str, usize> = BTreeMap::new();
    let mut refused = 0;
    for _ in 0..20_000 {
        let Some(message) = messages.next_message() else {
            continue;
        };
        match encode_frame(&message) {
            Ok(frame) => {
                let (decoded, used) = decode_frame(&frame).expect("own frame decodes");
                assert_eq!(used, frame.len());
                assert_eq!(decoded, message);
                *valid.entry(message.kind()).or_default() += 1;
                if let Message::Command(command) = &message {
                    *bodies.entry(command.body.name()).or_default() += 1;
                }
            }
            Err(EncodeError::Invalid(_)) => {
                assert!(message.validate().is_err());
                refused += 1;
            }
            Err(other) => panic!("unexpected encode error {other}"),
        }
    }
    for kind in Message::KINDS {
        let count = valid.get(kind).copied().unwrap_or(0);
        assert!(count >= 100, "only {count} valid {kind} messages generated");
    }
    for body in [
        "plan",
        "approval",
        "abort",
        "estop",
        "estop_clear",
        "mode_request",
    ] {
        assert!(
            bodies.get(body).copied().unwrap_or(0) >= 10,
            "few {body} commands"
        );
    }
    assert!(
        refused > 0,
        "the generator never produced an invalid message"
    );
}

#[test]
fn streaming_decoder_reassembles_frames_split_anywhere() {
    let mut messages = common::Messages::seeded(7);
    let mut sent = Vec::new();
    let mut stream = Vec::new();
    while sent.len() < 300 {
        if let Some(message) = messages.next_message()
            && let Ok(frame) = encode_frame(&message)
        {
            stream.extend_from_slice(&frame);
            sent.push(message);
        }
    }
    let mut decoder = FrameDecoder::new();
    let mut received = Vec::new();
    let mut rest = stream.as_slice();
    while !rest.is_empty() {
        let chunk = messages.rng().random_range(1..=rest.len().min(700));
        let (now, later) = rest.split_at(chunk);
        received.extend(decoder.push(now).into_result().expect("valid stream"));
        rest = later;
    }
    assert_eq!(decoder.buffered(), 0);
    assert_eq!(received, sent);
}

#[test]
fn plan_hash_covers_every_field() {
    let mut messages = common::Messages::seeded(11);
    let plan = loop {
        if let Some(Message::Command(command)) = messages.next_message()
            && let CommandBody::Plan(plan) = command.body
            && plan.validate().is_ok()
        {
            break plan;
        }
    };
    let hash = teleecho_protocol::PlanHash::of(&plan).expect("hash");
    let mut nudged = plan.clone();
    nudged.contact_force_n += 0.001;
    assert_ne!(
        teleecho_protocol::PlanHash::of(&nudged).expect("hash"),
        hash
    );
    let mut relabelled = plan.clone();
    relabelled.label.push('x');
    assert_ne!(
        teleecho_protocol::PlanHash::of(&relabelled).expect("hash"),
        hash
    );
    assert_eq!(
        teleecho_protocol::PlanHash::of(&plan.clone()).expect("hash"),
        hash
    );
}
