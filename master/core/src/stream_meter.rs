//! Figures about a point-cloud stream as the console receives it: rate, latency,
//! bandwidth, points per frame and lost frames. Sans-IO: the shell passes each sample's
//! arrival and each decoded frame's figures in; nothing here reads a clock.
//!
//! Two things are metered apart, because a console that keeps only the newest sample
//! (a latest-value ring) does not decode every frame that reaches it:
//! - the **stream**, every sample that arrives at the console's subscriber, read or not
//!   ([`StreamMeter::arrived`]): its rate, bandwidth, capture-to-arrival latency and the
//!   frames lost on the way;
//! - the frames the console **decoded** ([`StreamMeter::record`]): how many, their points,
//!   decode time and capture-to-decoded latency (which includes the time a frame waited
//!   in the ring for the console).

use teleecho_geometry::stats::quantile;

/// One sample that reached the console's subscriber, decoded or not.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleArrival {
    /// The publisher's frame counter, if the sample's metadata could be read.
    pub sequence: Option<u64>,
    /// When the sample arrived, seconds on the console's clock.
    pub arrived_at_s: f64,
    /// Capture-to-arrival latency, seconds (wall clocks on one machine, or synchronised),
    /// if the sample's metadata could be read.
    pub latency_s: Option<f64>,
    /// Payload size, bytes.
    pub payload_bytes: usize,
}

/// What the console learnt about one frame it decoded.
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

/// Summary of a stream so far. `received`, `missed`, `rate_hz`, `latency_ms_*` and
/// `mbit_per_s` describe the stream as it arrives at the console (every sample, also those
/// the console never read); `frames`, `superseded`, `rejected`, `points_per_frame`,
/// `bits_per_point`, `decode_ms_p50` and `decoded_latency_ms_*` the frames it read.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct StreamReport {
    /// Frames decoded (read by the console and valid).
    pub frames: u64,
    /// Frames the publisher sent that never arrived (gaps in the arriving sequence).
    pub missed: u64,
    /// Arriving frames per second, between the first and the last arrival.
    pub rate_hz: f64,
    /// Median capture-to-arrival latency of the arriving frames, milliseconds.
    pub latency_ms_p50: f64,
    /// 99th-percentile capture-to-arrival latency, milliseconds.
    pub latency_ms_p99: f64,
    /// Payload bandwidth of the arriving frames, megabits per second.
    pub mbit_per_s: f64,
    /// Mean points per decoded frame.
    pub points_per_frame: f64,
    /// Payload bits per point of the decoded frames.
    pub bits_per_point: f64,
    /// Median decode time, milliseconds.
    pub decode_ms_p50: f64,
    /// Frames that arrived at the console's subscriber, read or not.
    pub received: u64,
    /// Frames that arrived but were replaced by a newer one before the console read them.
    pub superseded: u64,
    /// Frames the console read that did not decode.
    pub rejected: u64,
    /// Median capture-to-decoded latency of the decoded frames, milliseconds: how old a
    /// frame is when the console uses it.
    pub decoded_latency_ms_p50: f64,
    /// 99th-percentile capture-to-decoded latency, milliseconds.
    pub decoded_latency_ms_p99: f64,
}

/// Latencies and decode times kept for the quantiles: the newest this many (about five
/// minutes at 30 Hz), so a console metering a whole shift stays flat in memory.
pub const QUANTILE_WINDOW: usize = 10_000;

/// Accumulates [`SampleArrival`]s and [`FrameArrival`]s. Counts, rate and bandwidth cover
/// everything since the meter started; latency and decode quantiles the newest
/// [`QUANTILE_WINDOW`] samples and frames.
#[derive(Debug, Default, Clone)]
pub struct StreamMeter {
    first_arrival_s: Option<f64>,
    last_arrival_s: f64,
    last_sequence: Option<u64>,
    received: u64,
    missed: u64,
    received_bytes: u64,
    arrival_latencies_s: std::collections::VecDeque<f64>,
    frames: u64,
    rejected: u64,
    bytes: u64,
    points: u64,
    latencies_s: std::collections::VecDeque<f64>,
    decodes_s: std::collections::VecDeque<f64>,
}

fn window_quantile(window: &std::collections::VecDeque<f64>, q: f64) -> f64 {
    quantile(&window.iter().copied().collect::<Vec<_>>(), q).unwrap_or(0.0)
}

fn push_windowed(window: &mut std::collections::VecDeque<f64>, value: f64) {
    if window.len() == QUANTILE_WINDOW {
        window.pop_front();
    }
    window.push_back(value);
}

impl StreamMeter {
    /// An empty meter.
    pub fn new() -> StreamMeter {
        StreamMeter::default()
    }

    /// Takes in one sample as it arrives, before anyone reads it. A sequence number at or
    /// below the last one (a publisher restart) starts counting gaps afresh.
    pub fn arrived(&mut self, sample: &SampleArrival) {
        if let Some(sequence) = sample.sequence {
            if let Some(last) = self.last_sequence
                && sequence > last
            {
                self.missed += sequence - last - 1;
            }
            self.last_sequence = Some(sequence);
        }
        self.first_arrival_s.get_or_insert(sample.arrived_at_s);
        self.last_arrival_s = sample.arrived_at_s;
        self.received += 1;
        self.received_bytes += sample.payload_bytes as u64;
        if let Some(latency_s) = sample.latency_s {
            push_windowed(&mut self.arrival_latencies_s, latency_s);
        }
    }

    /// Takes in one frame the console read and decoded.
    pub fn record(&mut self, frame: &FrameArrival) {
        self.frames += 1;
        self.bytes += frame.payload_bytes as u64;
        self.points += frame.points as u64;
        push_windowed(&mut self.latencies_s, frame.latency_s);
        push_windowed(&mut self.decodes_s, frame.decode_s);
    }

    /// Counts one sample the console read that did not decode.
    pub fn record_rejected(&mut self) {
        self.rejected += 1;
    }

    /// The figures so far.
    pub fn report(&self) -> StreamReport {
        let span_s = self
            .first_arrival_s
            .map_or(0.0, |first| self.last_arrival_s - first);
        let per_second = |x: f64| if span_s > 0.0 { x / span_s } else { 0.0 };
        // n arrivals span n - 1 intervals; their bytes arrive over the same span.
        let intervals = self.received.saturating_sub(1) as f64;
        let mean_bytes = if self.received > 0 {
            self.received_bytes as f64 / self.received as f64
        } else {
            0.0
        };
        StreamReport {
            frames: self.frames,
            missed: self.missed,
            rate_hz: per_second(intervals),
            latency_ms_p50: window_quantile(&self.arrival_latencies_s, 0.5) * 1e3,
            latency_ms_p99: window_quantile(&self.arrival_latencies_s, 0.99) * 1e3,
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
            received: self.received,
            superseded: self.received.saturating_sub(self.frames + self.rejected),
            rejected: self.rejected,
            decoded_latency_ms_p50: window_quantile(&self.latencies_s, 0.5) * 1e3,
            decoded_latency_ms_p99: window_quantile(&self.latencies_s, 0.99) * 1e3,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(sequence: u64, at_s: f64) -> SampleArrival {
        SampleArrival {
            sequence: Some(sequence),
            arrived_at_s: at_s,
            latency_s: Some(0.010 + 0.001 * sequence as f64),
            payload_bytes: 12_500,
        }
    }

    fn decoded(sequence: u64, at_s: f64) -> FrameArrival {
        FrameArrival {
            sequence,
            decoded_at_s: at_s,
            latency_s: 0.020 + 0.001 * sequence as f64,
            payload_bytes: 12_500,
            points: 10_000,
            decode_s: 0.002,
        }
    }

    #[test]
    fn rate_bandwidth_and_gaps() {
        let mut meter = StreamMeter::new();
        for (i, seq) in [0u64, 1, 2, 4, 5].iter().enumerate() {
            let at_s = i as f64 / 30.0;
            meter.arrived(&sample(*seq, at_s));
            meter.record(&decoded(*seq, at_s + 0.001));
        }
        let r = meter.report();
        assert_eq!((r.frames, r.received, r.superseded), (5, 5, 0));
        assert_eq!(r.missed, 1);
        assert!((r.rate_hz - 30.0).abs() < 1e-9);
        // 12.5 kB per frame at 30 Hz = 3 Mbit/s; 10 bits per point.
        assert!((r.mbit_per_s - 3.0).abs() < 1e-9);
        assert!((r.bits_per_point - 10.0).abs() < 1e-9);
        assert!((r.latency_ms_p50 - 12.0).abs() < 1e-9);
        assert!((r.latency_ms_p99 - 15.0).abs() < 1e-9);
        assert!((r.decoded_latency_ms_p50 - 22.0).abs() < 1e-9);
    }

    #[test]
    fn a_console_reading_one_frame_in_ten_still_sees_the_stream_rate() {
        // 30 Hz for one second; the console reads only every tenth frame, the ring
        // replaces the others. The stream's figures are the publisher's, not the reader's.
        let mut meter = StreamMeter::new();
        for seq in 0..=30u64 {
            let at_s = seq as f64 / 30.0;
            meter.arrived(&sample(seq, at_s));
            if seq % 10 == 0 {
                meter.record(&decoded(seq, at_s + 0.005));
            }
        }
        meter.record_rejected();
        let r = meter.report();
        assert_eq!((r.frames, r.received, r.rejected), (4, 31, 1));
        assert_eq!(r.superseded, 26);
        assert_eq!(r.missed, 0, "replaced in the ring is not lost on the way");
        assert!((r.rate_hz - 30.0).abs() < 1e-9, "{}", r.rate_hz);
        assert!((r.mbit_per_s - 3.0).abs() < 1e-9, "{}", r.mbit_per_s);
        // Capture to arrival over all 31 frames: 10..40 ms, median 25 ms.
        assert!(
            (r.latency_ms_p50 - 25.0).abs() < 1e-9,
            "{}",
            r.latency_ms_p50
        );
    }

    #[test]
    fn samples_without_readable_metadata_count_but_date_nothing() {
        let mut meter = StreamMeter::new();
        meter.arrived(&sample(7, 0.0));
        meter.arrived(&SampleArrival {
            sequence: None,
            arrived_at_s: 0.5,
            latency_s: None,
            payload_bytes: 10,
        });
        meter.arrived(&sample(8, 1.0));
        let r = meter.report();
        assert_eq!((r.received, r.missed), (3, 0));
        assert!((r.rate_hz - 2.0).abs() < 1e-9);
        // Nearest rank of two: the upper one.
        assert!(
            (r.latency_ms_p50 - 18.0).abs() < 1e-9,
            "{}",
            r.latency_ms_p50
        );
    }

    #[test]
    fn an_empty_meter_reports_zeros() {
        assert_eq!(StreamMeter::new().report(), StreamReport::default());
        assert_eq!(window_quantile(&Default::default(), 0.5), 0.0);
    }
}
