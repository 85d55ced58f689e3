//! The image messages, `sensor_msgs/msg/CompressedImage` and
//! `foxglove_msgs/msg/CompressedVideo`: bytes derived by hand from the CDR rules (and read
//! by rosbags in `dataplane/tests/rosbags_interop.rs`), round trips, limits.

use super::*;

pub(super) fn sample_image() -> CompressedImage {
    CompressedImage {
        header: Header {
            stamp: Time {
                sec: 1,
                nanosec: 500_000_000,
            },
            frame_id: "camera".into(),
        },
        format: "jpeg".into(),
        data: vec![0xff, 0xd8, 0xff, 0xd9],
    }
}

pub(super) fn sample_video() -> CompressedVideo {
    CompressedVideo {
        timestamp: Time {
            sec: 2,
            nanosec: 250_000_000,
        },
        frame_id: "camera".into(),
        data: vec![0x00, 0x00, 0x00, 0x01, 0x65],
        format: "h264".into(),
    }
}

/// Hand-computed from the layout in [`CompressedImage`]'s docs; offsets count from the
/// byte after the encapsulation header.
#[rustfmt::skip]
pub(super) const IMAGE_BYTES: [u8; 44] = [
    0x00, 0x01, 0x00, 0x00,                         // encapsulation CDR_LE
    0x01, 0x00, 0x00, 0x00,                         //  0: header.stamp.sec = 1
    0x00, 0x65, 0xcd, 0x1d,                         //  4: header.stamp.nanosec = 500_000_000
    0x07, 0x00, 0x00, 0x00,                         //  8: frame_id length 7 ("camera" + NUL)
    b'c', b'a', b'm', b'e', b'r', b'a', 0x00,       // 12: "camera\0"
    0x00,                                           // 19: padding to 20 (uint32 alignment)
    0x05, 0x00, 0x00, 0x00,                         // 20: format length 5 ("jpeg" + NUL)
    b'j', b'p', b'e', b'g', 0x00,                   // 24: "jpeg\0"
    0x00, 0x00, 0x00,                               // 29: padding to 32
    0x04, 0x00, 0x00, 0x00,                         // 32: data count 4
    0xff, 0xd8, 0xff, 0xd9,                         // 36: data (JPEG start and end markers)
]; // 40: end

/// The same image, big-endian: every number reversed, the strings and bytes as they were.
#[rustfmt::skip]
const IMAGE_BYTES_BE: [u8; 44] = [
    0x00, 0x00, 0x00, 0x00,                         // encapsulation CDR_BE
    0x00, 0x00, 0x00, 0x01,                         //  0: header.stamp.sec = 1
    0x1d, 0xcd, 0x65, 0x00,                         //  4: header.stamp.nanosec
    0x00, 0x00, 0x00, 0x07,                         //  8: frame_id length 7
    b'c', b'a', b'm', b'e', b'r', b'a', 0x00,       // 12: "camera\0"
    0x00,                                           // 19: padding
    0x00, 0x00, 0x00, 0x05,                         // 20: format length 5
    b'j', b'p', b'e', b'g', 0x00,                   // 24: "jpeg\0"
    0x00, 0x00, 0x00,                               // 29: padding
    0x00, 0x00, 0x00, 0x04,                         // 32: data count 4
    0xff, 0xd8, 0xff, 0xd9,                         // 36: data
];

/// Hand-computed from the layout in [`CompressedVideo`]'s docs: `format` comes last.
#[rustfmt::skip]
pub(super) const VIDEO_BYTES: [u8; 45] = [
    0x00, 0x01, 0x00, 0x00,                         // encapsulation CDR_LE
    0x02, 0x00, 0x00, 0x00,                         //  0: timestamp.sec = 2
    0x80, 0xb2, 0xe6, 0x0e,                         //  4: timestamp.nanosec = 250_000_000 (0x0ee6b280)
    0x07, 0x00, 0x00, 0x00,                         //  8: frame_id length 7 ("camera" + NUL)
    b'c', b'a', b'm', b'e', b'r', b'a', 0x00,       // 12: "camera\0"
    0x00,                                           // 19: padding to 20
    0x05, 0x00, 0x00, 0x00,                         // 20: data count 5
    0x00, 0x00, 0x00, 0x01, 0x65,                   // 24: data (Annex B start code, IDR slice NAL)
    0x00, 0x00, 0x00,                               // 29: padding to 32
    0x05, 0x00, 0x00, 0x00,                         // 32: format length 5 ("h264" + NUL)
    b'h', b'2', b'6', b'4', 0x00,                   // 36: "h264\0"
]; // 41: end

#[test]
fn compressed_image_exact_bytes() {
    let image = sample_image();
    assert_eq!(
        CompressedImage::TYPE_NAME,
        "sensor_msgs/msg/CompressedImage"
    );
    assert_eq!(image.encode_cdr().unwrap(), IMAGE_BYTES);
    assert_eq!(image.encoded_len(), Ok(IMAGE_BYTES.len()));
    assert_eq!(CompressedImage::decode_cdr(&IMAGE_BYTES).unwrap(), image);
    assert_eq!(CompressedImage::decode_cdr(&IMAGE_BYTES_BE).unwrap(), image);
}

#[test]
fn compressed_video_exact_bytes() {
    let video = sample_video();
    assert_eq!(
        CompressedVideo::TYPE_NAME,
        "foxglove_msgs/msg/CompressedVideo"
    );
    assert_eq!(video.encode_cdr().unwrap(), VIDEO_BYTES);
    assert_eq!(video.encoded_len(), Ok(VIDEO_BYTES.len()));
    assert_eq!(CompressedVideo::decode_cdr(&VIDEO_BYTES).unwrap(), video);
}

/// Encoded size from the layout tables: strings and the byte count aligned to 4.
fn image_len(frame_id: usize, format: usize, data: usize) -> usize {
    let format_at = (12 + frame_id + 1).next_multiple_of(4);
    let data_at = (format_at + 4 + format + 1).next_multiple_of(4);
    ENCAPSULATION_LEN + data_at + 4 + data
}

fn video_len(frame_id: usize, data: usize, format: usize) -> usize {
    let data_at = (12 + frame_id + 1).next_multiple_of(4);
    let format_at = (data_at + 4 + data).next_multiple_of(4);
    ENCAPSULATION_LEN + format_at + 4 + format + 1
}

/// Every combination of string lengths 0..=8 (all four alignments) and data lengths
/// 0..=9, random contents: exact length, and decoding gives the message back.
#[test]
fn images_round_trip_over_lengths() {
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let text = |len: usize| -> String { "jpeg_compressed_bgr8".chars().take(len).collect() };
    let mut buf = Vec::new();
    for frame_len in 0..=8 {
        for format_len in 0..=8 {
            for data_len in 0..=9 {
                let data: Vec<u8> = (0..data_len).map(|_| next() as u8).collect();
                let stamp = Time {
                    sec: next() as i32,
                    nanosec: (next() % 1_000_000_000) as u32,
                };
                let image = CompressedImage {
                    header: Header {
                        stamp,
                        frame_id: text(frame_len).into(),
                    },
                    format: text(format_len).into(),
                    data: data.clone(),
                };
                image.encode_cdr_into(&mut buf).unwrap();
                assert_eq!(buf.len(), image_len(frame_len, format_len, data_len));
                assert_eq!(CompressedImage::decode_cdr(&buf).unwrap(), image);
                let video = CompressedVideo {
                    timestamp: stamp,
                    frame_id: text(frame_len).into(),
                    data,
                    format: text(format_len).into(),
                };
                video.encode_cdr_into(&mut buf).unwrap();
                assert_eq!(buf.len(), video_len(frame_len, data_len, format_len));
                assert_eq!(CompressedVideo::decode_cdr(&buf).unwrap(), video);
            }
        }
    }
}

/// `data` up to [`MAX_IMAGE_BYTES`] goes both ways; one byte more is refused by the
/// encoder, as the decoder refuses its count. Strings keep the frame-id limit.
#[test]
fn image_limits_bind_both_ways() {
    let mut image = sample_image();
    image.data = vec![0x5a; MAX_IMAGE_BYTES];
    let bytes = image.encode_cdr().unwrap();
    assert_eq!(bytes.len(), image_len(6, 4, MAX_IMAGE_BYTES));
    assert_eq!(CompressedImage::decode_cdr(&bytes).unwrap(), image);

    image.data.push(0);
    let too_long = bad(
        "data",
        FieldFault::SequenceTooLong {
            len: MAX_IMAGE_BYTES + 1,
            max: MAX_IMAGE_BYTES,
        },
    );
    assert_eq!(image.encode_cdr(), Err(too_long.clone()));
    let mut bytes = bytes;
    bytes[4 + 32..4 + 36].copy_from_slice(&(MAX_IMAGE_BYTES as u32 + 1).to_le_bytes());
    bytes.push(0);
    assert_eq!(CompressedImage::decode_cdr(&bytes), Err(too_long));

    let mut video = sample_video();
    video.format = "x".repeat(MAX_FRAME_ID_LEN + 1).into();
    assert_eq!(
        video.encode_cdr(),
        Err(bad(
            "format",
            StringFault::TooLong {
                len: MAX_FRAME_ID_LEN + 1,
                max: MAX_FRAME_ID_LEN
            }
        ))
    );
    video.format = "h264".into();
    video.timestamp.nanosec = 1_000_000_000;
    assert_eq!(
        video.encode_cdr(),
        Err(bad(
            "timestamp.nanosec",
            FieldFault::BadNanosec {
                nanosec: 1_000_000_000
            }
        ))
    );
}

#[test]
fn image_truncations_and_padding() {
    for len in 0..IMAGE_BYTES.len() {
        let err = CompressedImage::decode_cdr(&IMAGE_BYTES[..len]).unwrap_err();
        assert!(
            matches!(err, CdrError::Truncated { len: l, needed } if l == len && needed > len),
            "len {len}: {err:?}"
        );
    }
    for len in 0..VIDEO_BYTES.len() {
        let err = CompressedVideo::decode_cdr(&VIDEO_BYTES[..len]).unwrap_err();
        assert!(
            matches!(err, CdrError::Truncated { .. }),
            "len {len}: {err:?}"
        );
    }
    // A DDS writer may pad the sample to a multiple of 4: 45 + 3 bytes.
    let mut padded = VIDEO_BYTES.to_vec();
    padded.extend([0; 3]);
    assert_eq!(
        CompressedVideo::decode_cdr(&padded).unwrap(),
        sample_video()
    );
    padded.push(0);
    assert_eq!(
        CompressedVideo::decode_cdr(&padded),
        Err(CdrError::TrailingBytes { count: 4 })
    );
    // The format's NUL overwritten: the error names the field.
    let mut b = VIDEO_BYTES;
    b[4 + 40] = b'!';
    assert_eq!(
        CompressedVideo::decode_cdr(&b),
        Err(bad("format", StringFault::NotTerminated))
    );
}
