//! The heartbeat state machine: when to send, when the peer is lost, RTT and peer clock.

use std::time::{Duration, Instant};

use crate::messages::{Heartbeat, HeartbeatEcho};

/// Heartbeat timing for one side of a link. The monitor treats an interval below
/// [`HeartbeatConfig::MIN_INTERVAL`] as that minimum, so a zero can never spin it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HeartbeatConfig {
    /// How often to send a heartbeat (default 50 ms).
    pub interval: Duration,
    /// Silence after which the peer counts as lost (default 200 ms).
    pub peer_timeout: Duration,
}

/// Heartbeat settings outside what a link can sensibly use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum HeartbeatConfigError {
    /// The interval is not within 1 ms to 10 s.
    #[error("the heartbeat interval must be 1 ms to 10 s, not {0:?}")]
    Interval(Duration),
    /// The timeout is not longer than the interval, or above 60 s.
    #[error(
        "the peer timeout must be longer than the heartbeat interval and at most 60 s, not {0:?}"
    )]
    Timeout(Duration),
}

impl HeartbeatConfig {
    /// The shortest interval the monitor uses.
    pub const MIN_INTERVAL: Duration = Duration::from_millis(1);

    /// Checks settings from a user: interval 1 ms to 10 s, timeout above the interval and
    /// at most 60 s (a larger one would quietly turn loss detection off).
    pub fn check(&self) -> Result<(), HeartbeatConfigError> {
        if !(Self::MIN_INTERVAL..=Duration::from_secs(10)).contains(&self.interval) {
            return Err(HeartbeatConfigError::Interval(self.interval));
        }
        if self.peer_timeout <= self.interval || self.peer_timeout > Duration::from_secs(60) {
            return Err(HeartbeatConfigError::Timeout(self.peer_timeout));
        }
        Ok(())
    }

    /// The settings to use on a link whose peer sends every `peer_interval` and declares
    /// us lost after `peer_timeout`: send at least four times per peer timeout, and wait
    /// at least three peer intervals before declaring the peer lost. With sensible equal
    /// settings on both sides (e.g. the defaults, 50 ms and 200 ms) this changes nothing.
    pub fn agreed_with(self, peer_interval: Duration, peer_timeout: Duration) -> HeartbeatConfig {
        HeartbeatConfig {
            interval: self.interval.min(peer_timeout / 4).max(Self::MIN_INTERVAL),
            peer_timeout: self.peer_timeout.max(peer_interval * 3),
        }
    }
}

impl Default for HeartbeatConfig {
    fn default() -> Self {
        HeartbeatConfig {
            interval: Duration::from_millis(50),
            peer_timeout: Duration::from_millis(200),
        }
    }
}

/// A change in the peer's liveness, reported once per change.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinkEvent {
    /// No heartbeat for `peer_timeout`.
    PeerLost {
        /// How long the peer had been silent when this fired.
        silent_for: Duration,
    },
    /// Heartbeats came back after a loss.
    PeerRecovered,
}

/// A heartbeat whose sequence number did not increase (a duplicate or reordered frame).
/// It is ignored; the caller may log it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("heartbeat {got} not above the last seen {last}")]
pub struct StaleHeartbeat {
    /// Sequence number received.
    pub got: u64,
    /// Highest sequence number seen before.
    pub last: u64,
}

#[derive(Debug, Clone, Copy)]
struct Received {
    seq: u64,
    peer_sent_at_us: u64,
    at: Instant,
}

/// One side's heartbeat machine.
///
/// Drive it like quinn-proto: call [`HeartbeatMonitor::handle_timeout`] at (or after)
/// [`HeartbeatMonitor::poll_timeout`], send what [`HeartbeatMonitor::poll_heartbeat`]
/// returns, feed every heartbeat received to [`HeartbeatMonitor::on_heartbeat`].
/// Loss is reported exactly `peer_timeout` after the last heartbeat heard (or after the
/// monitor started, if none came).
#[derive(Debug, Clone)]
pub struct HeartbeatMonitor {
    config: HeartbeatConfig,
    epoch: Instant,
    next_seq: u64,
    next_send_at: Instant,
    last_heard_at: Instant,
    last_received: Option<Received>,
    peer_lost: bool,
    latest_rtt: Option<Duration>,
    smoothed_rtt: Option<Duration>,
}

impl HeartbeatMonitor {
    /// A monitor that sends its first heartbeat at `now`. `epoch` is this side's link clock
    /// zero: `sent_at_us` values are microseconds since it.
    pub fn new(config: HeartbeatConfig, epoch: Instant, now: Instant) -> HeartbeatMonitor {
        HeartbeatMonitor {
            config,
            epoch,
            next_seq: 1,
            next_send_at: now,
            last_heard_at: now,
            last_received: None,
            peer_lost: false,
            latest_rtt: None,
            smoothed_rtt: None,
        }
    }

    /// The configuration in use.
    pub fn config(&self) -> HeartbeatConfig {
        self.config
    }

    /// The next instant something is due: a heartbeat to send or the loss deadline.
    pub fn poll_timeout(&self) -> Instant {
        if self.peer_lost {
            self.next_send_at
        } else {
            self.next_send_at.min(self.loss_deadline())
        }
    }

    /// Checks the loss deadline; returns [`LinkEvent::PeerLost`] the first time it passes.
    pub fn handle_timeout(&mut self, now: Instant) -> Option<LinkEvent> {
        if !self.peer_lost && now >= self.loss_deadline() {
            self.peer_lost = true;
            return Some(LinkEvent::PeerLost {
                silent_for: now.saturating_duration_since(self.last_heard_at),
            });
        }
        None
    }

    /// The heartbeat to send now, if one is due. Missed slots are skipped, not bunched.
    pub fn poll_heartbeat(&mut self, now: Instant) -> Option<Heartbeat> {
        if now < self.next_send_at {
            return None;
        }
        let interval = self.config.interval.max(HeartbeatConfig::MIN_INTERVAL);
        let behind = now.saturating_duration_since(self.next_send_at).as_nanos();
        let slots = u32::try_from(behind / interval.as_nanos() + 1).unwrap_or(u32::MAX);
        self.next_send_at += interval.saturating_mul(slots);
        let seq = self.next_seq;
        self.next_seq += 1;
        Some(Heartbeat {
            seq,
            sent_at_us: self.link_time_us(now),
            last_seen: self.last_received.map(|r| HeartbeatEcho {
                seq: r.seq,
                sent_at_us: r.peer_sent_at_us,
                held_us: micros(now.saturating_duration_since(r.at)),
            }),
        })
    }

    /// Takes in a heartbeat from the peer. Returns [`LinkEvent::PeerRecovered`] if the peer
    /// had been lost; a stale heartbeat is an error and changes nothing.
    pub fn on_heartbeat(
        &mut self,
        now: Instant,
        heartbeat: &Heartbeat,
    ) -> Result<Option<LinkEvent>, StaleHeartbeat> {
        if let Some(last) = self.last_received
            && heartbeat.seq <= last.seq
        {
            return Err(StaleHeartbeat {
                got: heartbeat.seq,
                last: last.seq,
            });
        }
        self.last_received = Some(Received {
            seq: heartbeat.seq,
            peer_sent_at_us: heartbeat.sent_at_us,
            at: now,
        });
        self.last_heard_at = now;
        if let Some(echo) = &heartbeat.last_seen {
            self.record_rtt(now, echo);
        }
        if self.peer_lost {
            self.peer_lost = false;
            return Ok(Some(LinkEvent::PeerRecovered));
        }
        Ok(None)
    }

    /// Whether the peer currently counts as lost.
    pub fn is_peer_lost(&self) -> bool {
        self.peer_lost
    }

    /// Time since the last heartbeat from the peer (since start if none came).
    pub fn heartbeat_age(&self, now: Instant) -> Duration {
        now.saturating_duration_since(self.last_heard_at)
    }

    /// The latest round-trip sample, once the peer has echoed one of ours.
    pub fn latest_rtt(&self) -> Option<Duration> {
        self.latest_rtt
    }

    /// Smoothed round-trip time (EWMA with gain 1/8, as TCP's SRTT).
    pub fn smoothed_rtt(&self) -> Option<Duration> {
        self.smoothed_rtt
    }

    /// This side's link clock at `now`, microseconds since the epoch.
    pub fn link_time_us(&self, now: Instant) -> u64 {
        micros(now.saturating_duration_since(self.epoch))
    }

    /// A lower bound on the peer's link clock at `now`: its last heartbeat's send time plus
    /// the time since it arrived. The true value is larger by the one-way delay, so deadlines
    /// expressed on the peer's clock from this estimate are conservative.
    pub fn peer_clock_lower_bound_us(&self, now: Instant) -> Option<u64> {
        self.last_received.map(|r| {
            r.peer_sent_at_us
                .saturating_add(micros(now.saturating_duration_since(r.at)))
        })
    }

    fn loss_deadline(&self) -> Instant {
        self.last_heard_at + self.config.peer_timeout
    }

    fn record_rtt(&mut self, now: Instant, echo: &HeartbeatEcho) {
        let rtt_us = self
            .link_time_us(now)
            .saturating_sub(echo.sent_at_us)
            .saturating_sub(echo.held_us);
        let rtt = Duration::from_micros(rtt_us);
        self.latest_rtt = Some(rtt);
        self.smoothed_rtt = Some(match self.smoothed_rtt {
            None => rtt,
            Some(srtt) => (srtt * 7 + rtt) / 8,
        });
    }
}

fn micros(duration: Duration) -> u64 {
    u64::try_from(duration.as_micros()).unwrap_or(u64::MAX)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[allow(
        clippy::disallowed_methods,
        reason = "an arbitrary origin for virtual time"
    )]
    fn origin() -> Instant {
        Instant::now()
    }

    fn ms(n: u64) -> Duration {
        Duration::from_millis(n)
    }

    #[test]
    fn sends_on_schedule_and_skips_missed_slots() {
        let t0 = origin();
        let mut hb = HeartbeatMonitor::new(HeartbeatConfig::default(), t0, t0);
        assert_eq!(hb.poll_heartbeat(t0).map(|h| h.seq), Some(1));
        assert_eq!(hb.poll_heartbeat(t0 + ms(49)), None);
        assert_eq!(hb.poll_heartbeat(t0 + ms(50)).map(|h| h.seq), Some(2));
        // A stall of 170 ms yields one heartbeat, not three.
        assert_eq!(hb.poll_heartbeat(t0 + ms(220)).map(|h| h.seq), Some(3));
        assert_eq!(hb.poll_heartbeat(t0 + ms(220)), None);
        assert_eq!(hb.poll_heartbeat(t0 + ms(250)).map(|h| h.seq), Some(4));
    }

    #[test]
    fn a_zero_interval_cannot_spin_the_monitor() {
        let t0 = origin();
        let config = HeartbeatConfig {
            interval: Duration::ZERO,
            peer_timeout: ms(200),
        };
        let mut hb = HeartbeatMonitor::new(config, t0, t0);
        assert!(hb.poll_heartbeat(t0 + ms(10)).is_some());
        assert_eq!(hb.poll_timeout(), t0 + ms(11));
    }

    #[test]
    fn agreed_settings_respect_the_peer() {
        let ours = HeartbeatConfig::default();
        assert_eq!(ours.agreed_with(ms(50), ms(200)), ours);
        let slow_peer = ours.agreed_with(ms(250), ms(1000));
        assert_eq!(slow_peer.peer_timeout, ms(750));
        let impatient_peer = ours.agreed_with(ms(10), ms(40));
        assert_eq!(impatient_peer.interval, ms(10));
    }

    #[test]
    fn loss_fires_exactly_at_timeout_once_and_recovers() {
        let t0 = origin();
        let mut hb = HeartbeatMonitor::new(HeartbeatConfig::default(), t0, t0);
        let peer = |seq, at_us| Heartbeat {
            seq,
            sent_at_us: at_us,
            last_seen: None,
        };
        assert_eq!(hb.on_heartbeat(t0 + ms(10), &peer(1, 0)), Ok(None));
        assert_eq!(hb.poll_timeout(), t0); // first heartbeat due
        hb.poll_heartbeat(t0);
        assert_eq!(hb.handle_timeout(t0 + ms(209)), None);
        assert_eq!(
            hb.handle_timeout(t0 + ms(210)),
            Some(LinkEvent::PeerLost {
                silent_for: ms(200)
            })
        );
        assert_eq!(hb.handle_timeout(t0 + ms(300)), None);
        assert!(hb.is_peer_lost());
        assert_eq!(
            hb.on_heartbeat(t0 + ms(400), &peer(2, 390_000)),
            Ok(Some(LinkEvent::PeerRecovered))
        );
        assert_eq!(
            hb.on_heartbeat(t0 + ms(401), &peer(2, 390_000)),
            Err(StaleHeartbeat { got: 2, last: 2 })
        );
    }

    #[test]
    fn rtt_subtracts_the_peers_hold_time() {
        let t0 = origin();
        let mut hb = HeartbeatMonitor::new(HeartbeatConfig::default(), t0, t0);
        let ours = hb.poll_heartbeat(t0 + ms(100)).map(|h| h.sent_at_us);
        assert_eq!(ours, Some(100_000));
        // The peer held ours 30 ms; the total elapsed is 50 ms, so RTT is 20 ms.
        let reply = Heartbeat {
            seq: 1,
            sent_at_us: 7,
            last_seen: Some(HeartbeatEcho {
                seq: 1,
                sent_at_us: 100_000,
                held_us: 30_000,
            }),
        };
        assert_eq!(hb.on_heartbeat(t0 + ms(150), &reply), Ok(None));
        assert_eq!(hb.latest_rtt(), Some(ms(20)));
        assert_eq!(hb.peer_clock_lower_bound_us(t0 + ms(160)), Some(10_007));
    }
}
