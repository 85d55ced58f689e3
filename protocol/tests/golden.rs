//! Pins the wire format: these bytes must not change without a new wire version.
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]

use teleecho_protocol::{
    Ack, Command, CommandBody, Heartbeat, HeartbeatEcho, Message, SessionNonce, decode_frame,
    encode_frame,
};

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[test]
fn heartbeat_layout() {
    let message = Message::Heartbeat(Heartbeat {
        seq: 1,
        sent_at_us: 300,
        last_seen: Some(HeartbeatEcho {
            seq: 2,
            sent_at_us: 3,
            held_us: 4,
        }),
    });
    let frame = encode_frame(&message).expect("encodes");
    // magic "TE", version 1, flags 0, length 8 (LE u32); then tag 3, seq 1,
    // 300 as a varint (ac 02), Some (01), echo seq 2, sent_at 3, held 4.
    assert_eq!(
        hex(&frame),
        "5445010008000000".to_owned() + "0301ac0201020304"
    );
    assert_eq!(decode_frame(&frame).expect("decodes").0, message);
}

#[test]
fn command_and_ack_layout() {
    let command = Message::Command(Command {
        nonce: SessionNonce([0xab; 16]),
        seq: 5,
        body: CommandBody::EStopClear,
    });
    let frame = encode_frame(&command).expect("encodes");
    assert_eq!(
        hex(&frame),
        "5445010013000000".to_owned() /* 19-byte payload */ + "04" + &"ab".repeat(16) + "05" + "04"
    );
    let ack = encode_frame(&Message::Ack(Ack { command_seq: 5 })).expect("encodes");
    assert_eq!(hex(&ack), "54450100020000000505");
}
