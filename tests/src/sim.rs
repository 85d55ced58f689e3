//! [`SimLink`]: a console session and an ambulance core on one virtual clock.
//!
//! Each direction is a FIFO with a fixed latency; frames can be dropped (cut) or lost at
//! random. The harness jumps straight to the next instant anything is due, so a minute of
//! link time costs milliseconds and every run is the same.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use teleecho_master_core::{MasterConfig, MasterEvent, MasterSession};
use teleecho_protocol::{CloseCode, Message, Role, SessionNonce, decode_frame, encode_frame};
use teleecho_slave_core::{ExecRequest, Outgoing, PeerIdentity, SessionId, SlaveConfig, SlaveCore};

/// The session id the harness gives the console's connection.
pub const SESSION: SessionId = SessionId(1);
/// The nonce the harness gives the session.
pub const NONCE: SessionNonce = SessionNonce([0x5e; 16]);

/// Master and slave cores joined by a simulated link.
pub struct SimLink {
    /// Virtual now.
    pub now: Instant,
    /// Virtual start.
    pub start: Instant,
    /// The ambulance core.
    pub slave: SlaveCore,
    /// The console session.
    pub master: MasterSession,
    /// One-way latency, both directions.
    pub latency: Duration,
    /// While true every frame is dropped, both ways.
    pub cut: bool,
    /// Probability that a frame is lost.
    pub loss: f64,
    rng: StdRng,
    to_slave: VecDeque<(Instant, Vec<u8>)>,
    to_master: VecDeque<(Instant, Vec<u8>)>,
    /// Every message the console put on the wire, with its send time.
    pub sent_by_master: Vec<(Instant, Message)>,
    /// Every event the console reported, with its time.
    pub master_events: Vec<(Instant, MasterEvent)>,
    /// Every request the ambulance gave its robot loop, with its time.
    pub exec: Vec<(Instant, ExecRequest)>,
    /// Close requests from the ambulance, with their time.
    pub closes: Vec<(Instant, CloseCode, String)>,
    /// What the ambulance sent to or did with sessions other than the harness's own
    /// (tests open extra sessions directly on the core).
    pub other_sessions: Vec<(Instant, Outgoing)>,
    /// When a frame last reached the slave / the master.
    pub last_delivery_to_slave: Option<Instant>,
    /// When a frame last reached the master.
    pub last_delivery_to_master: Option<Instant>,
    closed: bool,
}

impl SimLink {
    /// A console of role `role` connecting to an ambulance, `latency` each way.
    pub fn new(slave: SlaveConfig, master: MasterConfig, role: Role, latency: Duration) -> SimLink {
        let start = teleecho_link::clock::now();
        let mut slave_core = SlaveCore::new(slave, start);
        slave_core.open_session(
            start,
            SESSION,
            PeerIdentity {
                role,
                name: format!("{role}-sim"),
            },
            NONCE,
        );
        let mut link = SimLink {
            now: start,
            start,
            slave: slave_core,
            master: MasterSession::new(master, start, start),
            latency,
            cut: false,
            loss: 0.0,
            rng: StdRng::seed_from_u64(42),
            to_slave: VecDeque::new(),
            to_master: VecDeque::new(),
            sent_by_master: Vec::new(),
            master_events: Vec::new(),
            exec: Vec::new(),
            closes: Vec::new(),
            other_sessions: Vec::new(),
            last_delivery_to_slave: None,
            last_delivery_to_master: None,
            closed: false,
        };
        link.pump();
        link
    }

    /// Default configs, a console, 5 ms each way, run until established.
    pub fn connected() -> SimLink {
        let mut link = SimLink::new(
            SlaveConfig::default(),
            MasterConfig::default(),
            Role::Console,
            Duration::from_millis(5),
        );
        link.run_for(Duration::from_millis(100));
        assert!(link.master.is_established(), "handshake did not complete");
        link
    }

    /// Virtual time since the start.
    pub fn elapsed(&self) -> Duration {
        self.now - self.start
    }

    /// Runs the simulation up to `until` (inclusive).
    pub fn run_until(&mut self, until: Instant) {
        while let Some(next) = self.next_due().filter(|t| *t <= until) {
            self.now = self.now.max(next);
            self.process_due();
        }
        self.now = self.now.max(until);
    }

    /// Runs the simulation for `duration`.
    pub fn run_for(&mut self, duration: Duration) {
        self.run_until(self.now + duration);
    }

    /// Runs until a console event matches, at most `limit`; returns it with its time.
    pub fn run_until_event(
        &mut self,
        limit: Duration,
        mut matches: impl FnMut(&MasterEvent) -> bool,
    ) -> Option<(Instant, MasterEvent)> {
        let seen = self.master_events.len();
        let deadline = self.now + limit;
        loop {
            if let Some(found) = self
                .master_events
                .iter()
                .skip(seen)
                .find(|(_, e)| matches(e))
            {
                return Some(found.clone());
            }
            let next = self.next_due().filter(|t| *t <= deadline)?;
            self.now = self.now.max(next);
            self.process_due();
        }
    }

    /// Puts a message on the wire towards the ambulance as if the console had sent it
    /// (replays, forged nonces, hostile peers).
    pub fn inject_to_slave(&mut self, message: &Message) {
        let frame = encode_frame(message).expect("injected message encodes");
        self.to_slave.push_back((self.now + self.latency, frame));
    }

    /// Hands a message straight to the ambulance core on session `id` now (no latency),
    /// then moves what it queued.
    pub fn deliver_direct(&mut self, id: SessionId, message: Message) {
        self.slave.handle_message(self.now, id, message);
        self.pump();
    }

    /// Lets the console act (propose, approve, command) at the current virtual time.
    pub fn act<T>(&mut self, action: impl FnOnce(&mut MasterSession, Instant) -> T) -> T {
        let result = action(&mut self.master, self.now);
        self.pump();
        result
    }

    /// After the ambulance closed the connection only frames already in flight towards
    /// the console (flushed before the close) and the console's own timers remain.
    fn next_due(&self) -> Option<Instant> {
        let slave_side = !self.closed;
        [
            self.to_slave
                .front()
                .map(|(t, _)| *t)
                .filter(|_| slave_side),
            self.to_master.front().map(|(t, _)| *t),
            Some(self.slave.poll_timeout()).filter(|_| slave_side),
            self.master.poll_timeout(),
        ]
        .into_iter()
        .flatten()
        .min()
    }

    fn process_due(&mut self) {
        let now = self.now;
        while !self.closed && self.to_slave.front().is_some_and(|(t, _)| *t <= now) {
            let (_, frame) = self.to_slave.pop_front().expect("front");
            self.last_delivery_to_slave = Some(now);
            match decode_frame(&frame) {
                Ok((message, _)) => self.slave.handle_message(now, SESSION, message),
                Err(error) => self.slave.handle_decode_error(now, SESSION, &error),
            }
            self.pump();
        }
        while self.to_master.front().is_some_and(|(t, _)| *t <= now) {
            let (_, frame) = self.to_master.pop_front().expect("front");
            self.last_delivery_to_master = Some(now);
            let (message, _) = decode_frame(&frame).expect("the ambulance sends valid frames");
            self.master.handle_message(now, message);
            self.pump();
        }
        if !self.closed && self.slave.poll_timeout() <= now {
            self.slave.handle_timeout(now);
        }
        if self.master.poll_timeout().is_some_and(|t| t <= now) {
            self.master.handle_timeout(now);
        }
        self.pump();
    }

    /// Moves what either core queued outside the harness's own calls (for example a local
    /// emergency stop pressed on the ambulance core) onto the wire and into `exec`.
    pub fn pump_now(&mut self) {
        self.pump();
    }

    /// Moves everything both cores queued onto the simulated wire.
    fn pump(&mut self) {
        let now = self.now;
        while let Some(message) = self.master.poll_transmit() {
            self.sent_by_master.push((now, message.clone()));
            let frame = encode_frame(&message).expect("the console sends valid frames");
            if self.delivers() {
                self.to_slave.push_back((now + self.latency, frame));
            }
        }
        while let Some(out) = self.slave.poll_outgoing() {
            match out {
                Outgoing::Send { session, message } if session != SESSION => {
                    self.other_sessions
                        .push((now, Outgoing::Send { session, message }));
                }
                Outgoing::Close {
                    session,
                    code,
                    reason,
                } if session != SESSION => {
                    self.other_sessions.push((
                        now,
                        Outgoing::Close {
                            session,
                            code,
                            reason,
                        },
                    ));
                }
                Outgoing::Send { message, .. } => {
                    let frame = encode_frame(&message).expect("the ambulance sends valid frames");
                    if self.delivers() {
                        self.to_master.push_back((now + self.latency, frame));
                    }
                }
                Outgoing::Close { code, reason, .. } => {
                    self.closes.push((now, code, reason));
                    self.closed = true;
                }
            }
        }
        while let Some(event) = self.master.poll_event() {
            self.master_events.push((now, event));
        }
        while let Some(request) = self.slave.poll_exec() {
            self.exec.push((now, request));
        }
    }

    fn delivers(&mut self) -> bool {
        let lost = self.loss > 0.0 && self.rng.random_bool(self.loss);
        !(self.cut || lost)
    }
}
