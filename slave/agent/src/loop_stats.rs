//! Timing statistics of the robot loop, shared lock-free between the loop thread (writer)
//! and whoever reports them (benchmarks, logs): tick start lateness and work time as
//! histograms of 1 µs buckets, missed deadlines and the longest run of them.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// Histogram range: lateness above this lands in the last bucket, microseconds.
const BUCKETS_US: usize = 20_000;

/// See the module docs.
pub struct LoopStats {
    period_s: f64,
    lateness_us: Vec<AtomicU64>,
    work_us: Vec<AtomicU64>,
    ticks: AtomicU64,
    missed: AtomicU64,
    missed_runs_max: AtomicU64,
    missed_run: AtomicU64,
    dropped_reports: AtomicU64,
}

/// A summary for printing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopSummary {
    /// Ticks run.
    pub ticks: u64,
    /// Start lateness against the schedule: median, 99th, 99.9th percentile and max, µs.
    pub lateness_us: [u64; 4],
    /// Work per tick (read, step, command, reports): median, 99th, 99.9th and max, µs.
    pub work_us: [u64; 4],
    /// Periods in which no tick started.
    pub missed: u64,
    /// The longest run of consecutive missed periods.
    pub longest_missed_run: u64,
    /// Reports the core task's full queue refused.
    pub dropped_reports: u64,
    /// Nominal period, seconds.
    pub period_s: f64,
}

impl LoopStats {
    /// Empty statistics for a loop of `period_s`.
    pub fn new(period_s: f64) -> LoopStats {
        LoopStats {
            period_s,
            lateness_us: (0..BUCKETS_US).map(|_| AtomicU64::new(0)).collect(),
            work_us: (0..BUCKETS_US).map(|_| AtomicU64::new(0)).collect(),
            ticks: AtomicU64::new(0),
            missed: AtomicU64::new(0),
            missed_runs_max: AtomicU64::new(0),
            missed_run: AtomicU64::new(0),
            dropped_reports: AtomicU64::new(0),
        }
    }

    /// A tick scheduled for `scheduled` started at `started`.
    pub fn record_start(&self, started: Instant, scheduled: Instant) {
        let late = started.saturating_duration_since(scheduled);
        bump(&self.lateness_us, late);
        self.ticks.fetch_add(1, Ordering::Relaxed);
        self.missed_run.store(0, Ordering::Relaxed);
    }

    /// A tick's work took `work`.
    pub fn record_work(&self, work: Duration) {
        bump(&self.work_us, work);
    }

    /// `count` periods passed without a tick.
    pub fn count_missed(&self, count: u64) {
        self.missed.fetch_add(count, Ordering::Relaxed);
        let run = self.missed_run.fetch_add(count, Ordering::Relaxed) + count;
        self.missed_runs_max.fetch_max(run, Ordering::Relaxed);
    }

    /// A report to the core task was dropped (its queue was full).
    pub fn count_dropped_report(&self) {
        self.dropped_reports.fetch_add(1, Ordering::Relaxed);
    }

    /// Percentiles and counters so far.
    pub fn summary(&self) -> LoopSummary {
        LoopSummary {
            ticks: self.ticks.load(Ordering::Relaxed),
            lateness_us: percentiles(&self.lateness_us),
            work_us: percentiles(&self.work_us),
            missed: self.missed.load(Ordering::Relaxed),
            longest_missed_run: self.missed_runs_max.load(Ordering::Relaxed),
            dropped_reports: self.dropped_reports.load(Ordering::Relaxed),
            period_s: self.period_s,
        }
    }
}

fn bump(histogram: &[AtomicU64], value: Duration) {
    let us = usize::try_from(value.as_micros()).unwrap_or(usize::MAX);
    if let Some(bucket) = histogram.get(us.min(histogram.len().saturating_sub(1))) {
        bucket.fetch_add(1, Ordering::Relaxed);
    }
}

fn percentiles(histogram: &[AtomicU64]) -> [u64; 4] {
    let counts: Vec<u64> = histogram
        .iter()
        .map(|b| b.load(Ordering::Relaxed))
        .collect();
    let total: u64 = counts.iter().sum();
    let at = |share: f64| -> u64 {
        let rank = ((total as f64) * share).ceil().max(1.0) as u64;
        let mut seen = 0;
        for (us, count) in counts.iter().enumerate() {
            seen += count;
            if seen >= rank {
                return us as u64;
            }
        }
        0
    };
    let max = counts.iter().rposition(|&c| c > 0).unwrap_or(0) as u64;
    [at(0.5), at(0.99), at(0.999), max]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_and_missed_runs() {
        let stats = LoopStats::new(0.001);
        let t0 = teleecho_link::clock::now();
        for i in 0..1000u64 {
            let late = Duration::from_micros(if i == 999 { 700 } else { i % 10 });
            stats.record_start(t0 + late, t0);
        }
        stats.count_missed(2);
        stats.count_missed(1);
        stats.record_start(t0, t0);
        stats.count_missed(1);
        let summary = stats.summary();
        assert_eq!(summary.ticks, 1001);
        assert_eq!(summary.lateness_us[0], 4);
        assert_eq!(summary.lateness_us[3], 700);
        assert_eq!(summary.missed, 4);
        assert_eq!(summary.longest_missed_run, 3);
    }
}
