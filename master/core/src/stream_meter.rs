//! Figures about a point-cloud stream as the console receives it: rate, latency,
//! bandwidth, points per frame and lost frames. Sans-IO: the shell passes each frame's
//! receive time and sizes in; nothing here reads a clock.

/// What the console learnt about one received frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameArrival {
    /// The publisher's frame counter.
    pub sequence: u64,
    /// When the frame was decoded, seconds on the console's clock.
    pub decoded_at_s: f64,
    /// Capture-to-decoded latency, seconds (wall clocks on one machine, or synchronised).
    pub latency_s: f64,
    /// Payload size, bytes.
    pub payload_bytes: usize,
    /// Points decoded.
    pub points: usize,
    /// Time spent decoding, seconds.
    pub decode_s: f64,
}

/// Summary of a stream over the frames metered so far.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct StreamReport {
    /// Frames received.
    pub frames: u64,
    /// Frames the publisher sent that never arrived (gaps in the sequence).
    pub missed: u64,
    /// Frames per second between the first and the last arrival.
    pub rate_hz: f64,
    /// Median capture-to-decoded latency, milliseconds.
    pub latency_ms_p50: f64,
    /// 99th-percentile latency, milliseconds.
    pub latency_ms_p99: f64,
    /// Payload bandwidth, megabits per second.
    pub mbit_per_s: f64,
    /// Mean points per frame.
    pub points_per_frame: f64,
    /// Payload bits per point.
    pub bits_per_point: f64,
    /// Median decode time, milliseconds.
    pub decode_ms_p50: f64,
}

/// Latencies and decode times kept for the quantiles: the newest this many (about five
/// minutes at 30 Hz), so a console metering a whole shift stays flat in memory.
pub const QUANTILE_WINDOW: usize = 10_000;

/// Accumulates [`FrameArrival`]s. Counts, rate and bandwidth cover every frame since the
/// meter started; latency and decode quantiles the newest [`QUANTILE_WINDOW`] frames.
/// `missed` counts sequence gaps: frames lost on the network and frames the console's own
/// latest-value ring replaced before it read them.
#[derive(Debug, Default, Clone)]
pub struct StreamMeter {
    first_at_s: Option<f64>,
    last_at_s: f64,
    last_sequence: Option<u64>,
    frames: u64,
    missed: u64,
    bytes: u64,
    points: u64,
    latencies_s: std::collections::VecDeque<f64>,
    decodes_s: std::collections::VecDeque<f64>,
}

/// The `q` quantile (0 to 1) of `values`, nearest rank; 0 for none.
pub fn quantile(values: &[f64], q: f64) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let rank = (q.clamp(0.0, 1.0) * (sorted.len() - 1) as f64).round() as usize;
    sorted[rank.min(sorted.len() - 1)]
}

fn window_quantile(window: &std::collections::VecDeque<f64>, q: f64) -> f64 {
    quantile(&window.iter().copied().collect::<Vec<_>>(), q)
}

impl StreamMeter {
    /// An empty meter.
    pub fn new() -> StreamMeter {
        StreamMeter::default()
    }

    /// Takes in one frame. A sequence number at or below the last one (a publisher
    /// restart) starts counting gaps afresh.
    pub fn record(&mut self, frame: &FrameArrival) {
        if let Some(last) = self.last_sequence
            && frame.sequence > last
        {
            self.missed += frame.sequence - last - 1;
        }
        self.last_sequence = Some(frame.sequence);
        self.first_at_s.get_or_insert(frame.decoded_at_s);
        self.last_at_s = frame.decoded_at_s;
        self.frames += 1;
        self.bytes += frame.payload_bytes as u64;
        self.points += frame.points as u64;
        for (window, value) in [
            (&mut self.latencies_s, frame.latency_s),
            (&mut self.decodes_s, frame.decode_s),
        ] {
            if window.len() == QUANTILE_WINDOW {
                window.pop_front();
            }
            window.push_back(value);
        }
    }

    /// The figures so far.
    pub fn report(&self) -> StreamReport {
        let span_s = self.first_at_s.map_or(0.0, |first| self.last_at_s - first);
        let per_second = |x: f64| if span_s > 0.0 { x / span_s } else { 0.0 };
        // n frames span n - 1 intervals; their bytes arrive over the same span.
        let intervals = self.frames.saturating_sub(1) as f64;
        let mean_bytes = if self.frames > 0 {
            self.bytes as f64 / self.frames as f64
        } else {
            0.0
        };
        StreamReport {
            frames: self.frames,
            missed: self.missed,
            rate_hz: per_second(intervals),
            latency_ms_p50: window_quantile(&self.latencies_s, 0.5) * 1e3,
            latency_ms_p99: window_quantile(&self.latencies_s, 0.99) * 1e3,
            mbit_per_s: per_second(intervals * mean_bytes * 8.0) * 1e-6,
            points_per_frame: if self.frames > 0 {
                self.points as f64 / self.frames as f64
            } else {
                0.0
            },
            bits_per_point: if self.points > 0 {
                self.bytes as f64 * 8.0 / self.points as f64
            } else {
                0.0
            },
            decode_ms_p50: window_quantile(&self.decodes_s, 0.5) * 1e3,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arrival(sequence: u64, at_s: f64) -> FrameArrival {
        FrameArrival {
            sequence,
            decoded_at_s: at_s,
            latency_s: 0.010 + 0.001 * sequence as f64,
            payload_bytes: 12_500,
            points: 10_000,
            decode_s: 0.002,
        }
    }

    #[test]
    fn rate_bandwidth_and_gaps() {
        let mut meter = StreamMeter::new();
        for (i, seq) in [0u64, 1, 2, 4, 5].iter().enumerate() {
            meter.record(&arrival(*seq, i as f64 / 30.0));
        }
        let r = meter.report();
        assert_eq!(r.frames, 5);
        assert_eq!(r.missed, 1);
        assert!((r.rate_hz - 30.0).abs() < 1e-9);
        // 12.5 kB per frame at 30 Hz = 3 Mbit/s; 10 bits per point.
        assert!((r.mbit_per_s - 3.0).abs() < 1e-9);
        assert!((r.bits_per_point - 10.0).abs() < 1e-9);
        assert!((r.latency_ms_p50 - 12.0).abs() < 1e-9);
        assert!((r.latency_ms_p99 - 15.0).abs() < 1e-9);
    }

    #[test]
    fn an_empty_meter_reports_zeros() {
        assert_eq!(StreamMeter::new().report(), StreamReport::default());
        assert_eq!(quantile(&[], 0.5), 0.0);
    }
}
