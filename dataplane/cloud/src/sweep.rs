//! Settings sweep: encode one cloud at several (bits, encode speed, decode speed) settings and
//! report size, time and error, to choose the streaming settings.

use std::time::{Duration, Instant};
use teleecho_geometry::stats::quantile;

use crate::codec::{decode, encode};
use crate::error::CodecError;
use crate::metrics::{self, ErrorStats};
use crate::params::{DracoParams, SEQUENTIAL_SPEED};

/// Results for one setting.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepRow {
    /// Position quantisation bits.
    pub bits: u32,
    /// Draco encode speed.
    pub encode_speed: u8,
    /// Draco decode speed.
    pub decode_speed: u8,
    /// Encoded size.
    pub bytes: usize,
    /// Encoded bits per point.
    pub bits_per_point: f64,
    /// Median encode time over the repeats, milliseconds.
    pub encode_ms_median: f64,
    /// Median decode time over the repeats, milliseconds.
    pub decode_ms_median: f64,
    /// RMS per-point error, metres (by index when order is preserved, else nearest
    /// neighbour).
    pub rms_error_m: f64,
    /// Largest per-point error, metres.
    pub max_error_m: f64,
    /// Whether every decoded point `i` is within the quantisation error of original `i`.
    pub order_preserved: bool,
}

/// Runs every `(bits, encode_speed, decode_speed)` setting `repeats` times (at least once)
/// on the same cloud. Colours are encoded when given.
pub fn sweep(
    points_m: &[[f32; 3]],
    colours: Option<&[[u8; 3]]>,
    settings: &[(u32, u8, u8)],
    repeats: usize,
) -> Result<Vec<SweepRow>, CodecError> {
    settings
        .iter()
        .map(|&(bits, encode_speed, decode_speed)| {
            let params = DracoParams {
                encode_speed,
                decode_speed,
                colour: colours.is_some(),
                bits_override: Some(bits),
                ..DracoParams::default()
            };
            run_setting(points_m, colours, &params, repeats.max(1))
        })
        .collect()
}

fn run_setting(
    points_m: &[[f32; 3]],
    colours: Option<&[[u8; 3]]>,
    params: &DracoParams,
    repeats: usize,
) -> Result<SweepRow, CodecError> {
    let mut encode_ms = Vec::with_capacity(repeats);
    let mut decode_ms = Vec::with_capacity(repeats);
    let mut last = None;
    for _ in 0..repeats {
        let (encoded, t) = timed(|| encode(points_m, colours, params));
        let encoded = encoded?;
        encode_ms.push(t);
        let (decoded, t) = timed(|| decode(&encoded.bytes));
        decode_ms.push(t);
        last = Some((encoded, decoded?));
    }
    let Some((encoded, decoded)) = last else {
        return Err(CodecError::EmptyCloud);
    };
    // Each coordinate is within half a step; allow f32 rounding on top.
    let bound_m = encoded.step_m * 0.5 * 3f64.sqrt() + 1e-6;
    let by_index = metrics::by_index(points_m, &decoded.points_m);
    let order_preserved = by_index.is_some_and(|s| s.max_m <= bound_m);
    let errors = match by_index {
        Some(s) if order_preserved || params.encode_speed == SEQUENTIAL_SPEED => s,
        _ => metrics::by_nearest(points_m, &decoded.points_m, encoded.step_m.max(1e-6)).unwrap_or(
            ErrorStats {
                rms_m: f64::NAN,
                max_m: f64::NAN,
            },
        ),
    };
    Ok(SweepRow {
        bits: encoded.quantisation_bits,
        encode_speed: params.encode_speed,
        decode_speed: params.decode_speed,
        bytes: encoded.bytes.len(),
        bits_per_point: encoded.bytes.len() as f64 * 8.0 / points_m.len() as f64,
        encode_ms_median: quantile(&encode_ms, 0.5).unwrap_or(f64::NAN),
        decode_ms_median: quantile(&decode_ms, 0.5).unwrap_or(f64::NAN),
        rms_error_m: errors.rms_m,
        max_error_m: errors.max_m,
        order_preserved,
    })
}

fn timed<T>(f: impl FnOnce() -> T) -> (T, f64) {
    #[expect(
        clippy::disallowed_methods,
        reason = "a benchmark helper: measuring wall time is its purpose"
    )]
    let start = Instant::now();
    let out = f();
    (out, duration_ms(start.elapsed()))
}

fn duration_ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}
