//! A sliding window of the bytes actually published, per stream, and the budget's own
//! history over the same window: what was sent in the last `window_s`, and what the
//! budget allowed over exactly that span (its integral, so a window that straddles a
//! change of budget is held to the time-weighted mix of the two).

use std::collections::VecDeque;

/// The streams that share the uplink.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    /// Point-cloud frames (payload and metadata attachment).
    Cloud,
    /// The robot's telemetry (probe pose, wrench).
    Telemetry,
    /// Ultrasound video, once it exists.
    Video,
}

impl Stream {
    fn index(self) -> usize {
        match self {
            Stream::Cloud => 0,
            Stream::Telemetry => 1,
            Stream::Video => 2,
        }
    }
}

/// Bytes sent in the last `window_s` seconds, by stream.
#[derive(Debug, Clone)]
pub struct RateWindow {
    window_s: f64,
    sent: VecDeque<(f64, Stream, u64)>,
    totals: [u64; 3],
    /// `(from_s, bit_per_s)`, oldest first; the first entry may start before the window.
    budgets: VecDeque<(f64, f64)>,
}

impl RateWindow {
    /// An empty window of `window_s` seconds under a budget of `bit_per_s` from `now_s`.
    pub fn new(window_s: f64, now_s: f64, bit_per_s: f64) -> RateWindow {
        RateWindow {
            window_s,
            sent: VecDeque::new(),
            totals: [0; 3],
            budgets: VecDeque::from([(now_s, bit_per_s)]),
        }
    }

    /// The window's length, seconds.
    pub fn window_s(&self) -> f64 {
        self.window_s
    }

    /// Counts `bytes` of `stream` sent at `now_s`.
    pub fn record(&mut self, now_s: f64, stream: Stream, bytes: u64) {
        self.expire(now_s);
        self.sent.push_back((now_s, stream, bytes));
        self.totals[stream.index()] += bytes;
    }

    /// The budget is `bit_per_s` from `now_s` on.
    pub fn set_budget(&mut self, now_s: f64, bit_per_s: f64) {
        self.expire(now_s);
        self.budgets.push_back((now_s, bit_per_s));
    }

    /// The budget in force now, bit/s.
    pub fn budget_bit_per_s(&self) -> f64 {
        self.budgets.back().map_or(0.0, |&(_, b)| b)
    }

    /// Drops what is older than the window at `now_s`.
    pub fn expire(&mut self, now_s: f64) {
        let start = now_s - self.window_s;
        while let Some(&(t, stream, bytes)) = self.sent.front() {
            if t > start {
                break;
            }
            self.totals[stream.index()] -= bytes;
            self.sent.pop_front();
        }
        // Keep the entry in force at the window's start.
        while self.budgets.len() > 1 && self.budgets[1].0 <= start {
            self.budgets.pop_front();
        }
    }

    /// Bytes of `stream` in the window (call [`expire`](Self::expire) first for `now`).
    pub fn bytes(&self, stream: Stream) -> u64 {
        self.totals[stream.index()]
    }

    /// Bytes of every stream in the window.
    pub fn all_bytes(&self) -> u64 {
        self.totals.iter().sum()
    }

    /// The rate of `stream` over the window, bit/s.
    pub fn rate_bit_per_s(&self, stream: Stream) -> f64 {
        self.bytes(stream) as f64 * 8.0 / self.window_s
    }

    /// The rate of all streams over the window, bit/s.
    pub fn all_rate_bit_per_s(&self) -> f64 {
        self.all_bytes() as f64 * 8.0 / self.window_s
    }

    /// The bytes the budget allows over the window ending at `now_s`: its integral.
    pub fn allowance_bytes(&self, now_s: f64) -> f64 {
        let start = now_s - self.window_s;
        let mut bits = 0.0;
        for (i, &(from_s, bit_per_s)) in self.budgets.iter().enumerate() {
            let until_s = self.budgets.get(i + 1).map_or(now_s, |&(t, _)| t);
            let span_s = until_s.min(now_s) - from_s.max(start);
            if span_s > 0.0 {
                bits += span_s * bit_per_s;
            }
        }
        // Before the first entry (the controller's start) the first budget held.
        if let Some(&(first_s, bit_per_s)) = self.budgets.front()
            && first_s > start
        {
            bits += (first_s.min(now_s) - start) * bit_per_s;
        }
        bits / 8.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_only_the_window_and_integrates_the_budget() {
        let mut w = RateWindow::new(1.0, 0.0, 8e6);
        w.record(0.1, Stream::Cloud, 1000);
        w.record(0.6, Stream::Telemetry, 500);
        w.expire(1.0);
        assert_eq!((w.bytes(Stream::Cloud), w.all_bytes()), (1000, 1500));
        w.expire(1.2);
        assert_eq!(w.all_bytes(), 500);
        assert_eq!(w.rate_bit_per_s(Stream::Telemetry), 4000.0);
        // 8 Mbit/s is 1 MB per second; half a second at 8, half at 2 allows 0.625 MB.
        w.set_budget(2.0, 2e6);
        assert!((w.allowance_bytes(2.5) - 625_000.0).abs() < 1e-6);
        assert!((w.allowance_bytes(3.5) - 250_000.0).abs() < 1e-6);
        assert_eq!(w.budget_bit_per_s(), 2e6);
    }
}
