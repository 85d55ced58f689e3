//! The checks behind each fuzz target, one per decoder of outside input (control frames,
//! streams of them, config files, peer certificates), as plain functions so the corpus
//! test and the fuzzers run the same code. Each panics only if a decoder broke its
//! contract.
#![allow(
    clippy::panic,
    clippy::expect_used,
    reason = "a fuzz check reports by panicking"
)]

use arbitrary::{Arbitrary, Unstructured};
use teleecho_protocol::{FrameDecoder, Message, Validate, decode_frame, encode_frame};

/// Any bytes: `decode_frame` returns a typed error, or a valid message that re-encodes to
/// a frame decoding to the same message.
pub fn decode_frame_check(data: &[u8]) {
    if let Ok((message, used)) = decode_frame(data) {
        assert!(used <= data.len());
        assert!(message.validate().is_ok(), "decoded an invalid message");
        let frame = encode_frame(&message).expect("a decoded message re-encodes");
        assert_eq!(decode_frame(&frame).expect("and decodes").0, message);
    }
}

/// Any bytes, split at positions the first byte chooses: the streaming decoder agrees
/// with one-shot decoding of the same stream.
pub fn stream_decoder_check(data: &[u8]) {
    let Some((&step, stream)) = data.split_first() else {
        return;
    };
    let step = usize::from(step).max(1);
    let mut decoder = FrameDecoder::new();
    let mut streamed = Vec::new();
    let mut stream_error = None;
    for chunk in stream.chunks(step) {
        let decoded = decoder.push(chunk);
        streamed.extend(decoded.messages);
        if decoded.error.is_some() {
            stream_error = decoded.error;
            break;
        }
    }
    // One-shot decoding of the same bytes, frame by frame, up to the first error.
    let mut oneshot = Vec::new();
    let mut rest = stream;
    let oneshot_error = loop {
        match decode_frame(rest) {
            Ok((message, used)) => {
                oneshot.push(message);
                rest = rest.get(used..).unwrap_or_default();
            }
            Err(error) => break error,
        }
    };
    assert_eq!(
        streamed, oneshot,
        "streaming and one-shot decoding disagree"
    );
    match stream_error {
        // The streaming decoder stops on the same error one-shot decoding reports.
        Some(error) => assert_eq!(error, oneshot_error),
        // Or it is waiting for more bytes: the rest is an incomplete frame.
        None => assert!(matches!(
            oneshot_error,
            teleecho_protocol::DecodeError::Truncated { .. }
        )),
    }
}

/// Structured input: any message that encodes decodes back to itself.
pub fn roundtrip_check(data: &[u8]) {
    let Ok(message) = Message::arbitrary(&mut Unstructured::new(data)) else {
        return;
    };
    match encode_frame(&message) {
        Ok(frame) => assert_eq!(decode_frame(&frame).expect("own frame").0, message),
        Err(_) => assert!(
            message.validate().is_err(),
            "a valid message failed to encode"
        ),
    }
}

/// Any text as either binary's config file: a typed error or a value, never a panic.
pub fn config_file_check(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = toml::from_str::<teleecho_slave::cli::SlaveFile>(text);
        let _ = toml::from_str::<teleecho_master::cli::MasterFile>(text);
    }
}

/// Any bytes as a peer's certificate: role mapping fails cleanly on garbage.
pub fn peer_certificate_check(data: &[u8]) {
    let chain = [rustls::pki_types::CertificateDer::from(data.to_vec())];
    let _ = teleecho_link::certified_peer(&chain);
}

/// Any bytes as a ROS 2 CDR payload (zenoh telemetry and camera frames), decoded as every
/// message type the data plane carries: each returns a typed error, or a message that
/// re-encodes to bytes decoding to the same message.
pub fn decode_cdr_check(data: &[u8]) {
    use teleecho_dataplane::ros2::{
        CdrMessage, CompressedImage, CompressedVideo, Header, PoseStamped, Time, WrenchStamped,
    };
    fn one<M: CdrMessage + PartialEq + std::fmt::Debug>(data: &[u8]) {
        if let Ok(message) = M::decode_cdr(data) {
            let bytes = message.encode_cdr().expect("a decoded message re-encodes");
            assert_eq!(bytes.len(), message.encoded_len().expect("and has a size"));
            assert_eq!(M::decode_cdr(&bytes).expect("and decodes"), message);
        }
    }
    one::<PoseStamped>(data);
    one::<WrenchStamped>(data);
    one::<CompressedImage>(data);
    one::<CompressedVideo>(data);
    one::<Header>(data);
    one::<Time>(data);
}

/// Any bytes as a point-cloud sample: the Draco payload decoder and the metadata parser
/// return a typed error or a value, never panic or abort. The first byte splits the rest
/// into an attachment and a payload, so both parsers see hostile input together. A
/// decoded cloud re-encodes (sequential coder) and decodes to as many points.
pub fn decode_cloud_check(data: &[u8]) {
    let split = usize::from(data.first().copied().unwrap_or(0)).min(data.len());
    let (attachment, payload) = data.split_at(split);
    let _ = teleecho_cloud::FrameMeta::from_json_bytes(attachment);
    let limits = teleecho_cloud::DecodeLimits {
        max_bytes: 1 << 20,
        max_points: 100_000,
    };
    for bytes in [data, payload] {
        if let Ok(cloud) = teleecho_cloud::decode_with_limits(bytes, &limits)
            && !cloud.points_m.is_empty()
            && cloud.points_m.iter().flatten().all(|v| v.is_finite())
        {
            let params = teleecho_cloud::DracoParams {
                colour: false,
                bits_override: Some(11),
                ..teleecho_cloud::DracoParams::default()
            };
            let again = teleecho_cloud::encode(&cloud.points_m, None, &params)
                .expect("a decoded cloud re-encodes");
            let back = teleecho_cloud::decode(&again.bytes).expect("and decodes");
            assert_eq!(back.points_m.len(), cloud.points_m.len());
        }
    }
}
