//! [`SlaveCore`]: every control session of one ambulance, driven by messages and time.

use std::collections::{BTreeMap, VecDeque};
use std::time::Instant;

use teleecho_protocol::link::{HeartbeatMonitor, LinkEvent};
use teleecho_protocol::validate::truncate_text;
use teleecho_protocol::{
    Ack, Command, DecodeError, Fault, FaultCode, Hello, HelloAck, HelloReject, Message, Nack,
    RejectReason, Role, SessionNonce, Status,
};
use tracing::{debug, info, warn};

use crate::config::SlaveConfig;
use crate::exec::ExecRequest;
use crate::gate::CommandGate;
use crate::robot::{ControllerEvent, RobotView};
use crate::supervisor::Supervisor;

/// The shell's handle for one connection. Chosen by the shell, unique while it lives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct SessionId(pub u64);

/// Who is on the other end, from its verified certificate (never from what it says).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PeerIdentity {
    /// The role its certificate's subject grants.
    pub role: Role,
    /// Its certificate's common name (e.g. `console-dr-smith`).
    pub name: String,
}

/// What the shell must do on the core's behalf.
#[derive(Debug, Clone, PartialEq)]
pub enum Outgoing {
    /// Send `message` on the session's control stream.
    Send {
        /// To whom.
        session: SessionId,
        /// What.
        message: Message,
    },
    /// Close the session's connection with an application close code.
    Close {
        /// Which.
        session: SessionId,
        /// Why, as a wire code.
        code: teleecho_protocol::CloseCode,
        /// Why, for the peer's error message.
        reason: String,
    },
}

#[derive(Debug)]
enum Phase {
    AwaitingHello {
        deadline: Instant,
    },
    Established {
        heartbeat: HeartbeatMonitor,
        gate: CommandGate,
    },
    Closing,
}

#[derive(Debug)]
struct Session {
    peer: PeerIdentity,
    nonce: SessionNonce,
    phase: Phase,
}

/// All control sessions of one ambulance and the supervisor behind them.
///
/// Inputs: [`SlaveCore::open_session`], [`SlaveCore::handle_message`],
/// [`SlaveCore::handle_decode_error`], [`SlaveCore::session_closed`],
/// [`SlaveCore::handle_timeout`]. Outputs: [`SlaveCore::poll_outgoing`] for the network,
/// [`SlaveCore::poll_exec`] for the robot loop, [`SlaveCore::poll_timeout`] for when to call
/// back. At most one console is in command; observers watch.
///
/// The robot loop's reports ([`SlaveCore::on_controller_event`]) and the requests it is sent
/// travel on separate queues, so a report may arrive after further requests went out. A
/// mode report that predates a request sent (fewer
/// [`requests_handled`](ControllerEvent::ModeChanged::requests_handled) than requests sent)
/// is not applied: the status keeps the mode the supervisor assumed for that request (a
/// retraction is `Retracting`) until the loop reports its mode having handled it. So a
/// status sent after a command's Ack never reports a mode the loop was in before it saw the
/// command's request, and a console waiting for a retraction's end cannot take the end of
/// an earlier motion (or the confirmation of an earlier request) for it.
#[derive(Debug)]
pub struct SlaveCore {
    config: SlaveConfig,
    epoch: Instant,
    sessions: BTreeMap<SessionId, Session>,
    commander: Option<SessionId>,
    supervisor: Supervisor,
    outbox: VecDeque<Outgoing>,
    exec: VecDeque<ExecRequest>,
    /// Requests the shell took from [`SlaveCore::poll_exec`] and did not report
    /// undelivered; with those still queued in `exec`, the requests sent to the robot loop.
    exec_polled: u64,
    next_status_at: Instant,
}

impl SlaveCore {
    /// A core with no sessions. `epoch` is the zero of this ambulance's link clock, which
    /// heartbeats, telemetry and approval expiries are expressed in.
    pub fn new(config: SlaveConfig, epoch: Instant) -> SlaveCore {
        let supervisor = Supervisor::new(config.envelope.clone(), config.max_approval_validity);
        SlaveCore {
            next_status_at: epoch + config.status_interval,
            config,
            epoch,
            sessions: BTreeMap::new(),
            commander: None,
            supervisor,
            outbox: VecDeque::new(),
            exec: VecDeque::new(),
            exec_polled: 0,
        }
    }

    /// The link clock at `now`, microseconds since the epoch.
    pub fn link_time_us(&self, now: Instant) -> u64 {
        u64::try_from(now.saturating_duration_since(self.epoch).as_micros()).unwrap_or(u64::MAX)
    }

    /// The supervisor (for status and tests).
    pub fn supervisor(&self) -> &Supervisor {
        &self.supervisor
    }

    /// A new connection whose certificate verified as `peer`. `nonce` must be fresh random.
    pub fn open_session(
        &mut self,
        now: Instant,
        id: SessionId,
        peer: PeerIdentity,
        nonce: SessionNonce,
    ) {
        info!(session = id.0, peer = %peer.name, role = %peer.role, "connection opened");
        let deadline = now + self.config.handshake_timeout;
        self.sessions.insert(
            id,
            Session {
                peer,
                nonce,
                phase: Phase::AwaitingHello { deadline },
            },
        );
    }

    /// A message arrived on a session's control stream.
    pub fn handle_message(&mut self, now: Instant, id: SessionId, message: Message) {
        // A deadline that passed while this message waited in a queue counts first: a
        // command must not slip in after the console should already count as lost.
        self.check_loss(now, id);
        let Some(session) = self.sessions.get_mut(&id) else {
            return;
        };
        match (&mut session.phase, message) {
            (Phase::Closing, _) => {}
            (Phase::AwaitingHello { .. }, Message::Hello(hello)) => self.on_hello(now, id, hello),
            (Phase::AwaitingHello { .. }, other) => self.reject(
                now,
                id,
                RejectReason::ExpectedHello,
                format!("the first message must be hello, got {}", other.kind()),
                teleecho_protocol::CloseCode::ProtocolViolation,
            ),
            (Phase::Established { heartbeat, .. }, Message::Heartbeat(beat)) => {
                match heartbeat.on_heartbeat(now, &beat) {
                    Ok(Some(LinkEvent::PeerRecovered)) => self.on_peer_recovered(now, id),
                    Ok(_) => {}
                    Err(stale) => warn!(session = id.0, %stale, "ignored heartbeat"),
                }
            }
            (Phase::Established { .. }, Message::Command(command)) => {
                self.on_command(now, id, command);
            }
            (Phase::Established { .. }, other) => self.close(
                now,
                id,
                teleecho_protocol::CloseCode::ProtocolViolation,
                format!("a console may not send {}", other.kind()),
            ),
        }
    }

    /// Bytes from a session did not decode: its stream is out of step, so it is closed.
    pub fn handle_decode_error(&mut self, now: Instant, id: SessionId, error: &DecodeError) {
        warn!(session = id.0, %error, "undecodable frame; closing");
        self.close(
            now,
            id,
            teleecho_protocol::CloseCode::ProtocolViolation,
            format!("undecodable frame: {error}"),
        );
    }

    /// The connection is gone (closed by either side, or timed out in transport).
    pub fn session_closed(&mut self, now: Instant, id: SessionId) {
        if self.sessions.remove(&id).is_some() {
            info!(session = id.0, "connection closed");
        }
        self.release_command(now, id);
    }

    /// Sends due heartbeats and status, expires handshakes, detects lost peers.
    pub fn handle_timeout(&mut self, now: Instant) {
        let ids: Vec<SessionId> = self.sessions.keys().copied().collect();
        for id in ids {
            let mut lost = None;
            let mut expired = false;
            if let Some(session) = self.sessions.get_mut(&id) {
                match &mut session.phase {
                    Phase::AwaitingHello { deadline } => expired = now >= *deadline,
                    Phase::Established { heartbeat, .. } => {
                        lost = heartbeat.handle_timeout(now);
                        if let Some(beat) = heartbeat.poll_heartbeat(now) {
                            self.outbox.push_back(Outgoing::Send {
                                session: id,
                                message: Message::Heartbeat(beat),
                            });
                        }
                    }
                    Phase::Closing => {}
                }
            }
            if expired {
                self.close(
                    now,
                    id,
                    teleecho_protocol::CloseCode::HandshakeTimeout,
                    "no hello in time".into(),
                );
            }
            if let Some(LinkEvent::PeerLost { silent_for }) = lost {
                self.on_peer_lost(now, id, silent_for);
            }
        }
        if now >= self.next_status_at {
            self.broadcast_status(now);
        }
    }

    fn check_loss(&mut self, now: Instant, id: SessionId) {
        let lost = match self.sessions.get_mut(&id).map(|s| &mut s.phase) {
            Some(Phase::Established { heartbeat, .. }) => heartbeat.handle_timeout(now),
            _ => None,
        };
        if let Some(LinkEvent::PeerLost { silent_for }) = lost {
            self.on_peer_lost(now, id, silent_for);
        }
    }

    /// When to call [`SlaveCore::handle_timeout`] next.
    pub fn poll_timeout(&self) -> Instant {
        self.sessions
            .values()
            .filter_map(|s| match &s.phase {
                Phase::AwaitingHello { deadline } => Some(*deadline),
                Phase::Established { heartbeat, .. } => Some(heartbeat.poll_timeout()),
                Phase::Closing => None,
            })
            .fold(self.next_status_at, Instant::min)
    }

    /// The next thing to send or close.
    pub fn poll_outgoing(&mut self) -> Option<Outgoing> {
        self.outbox.pop_front()
    }

    /// The next request for the robot loop. The shell hands every request to the loop's
    /// controller in this order, or reports it with [`SlaveCore::exec_undelivered`].
    pub fn poll_exec(&mut self) -> Option<ExecRequest> {
        let request = self.exec.pop_front()?;
        self.exec_polled += 1;
        Some(request)
    }

    /// The shell could not hand the request it last polled to the robot loop (its inbox
    /// was full). Without this, every later mode report would look older than the request
    /// the loop never got, and the status would stop following the loop.
    pub fn exec_undelivered(&mut self) {
        self.exec_polled = self.exec_polled.saturating_sub(1);
    }

    /// Requests sent towards the robot loop so far: handed to the shell, or queued for it.
    fn requests_sent(&self) -> u64 {
        self.exec_polled + self.exec.len() as u64
    }

    /// Sends a telemetry message (robot state, wrench, fault) to every established session.
    pub fn broadcast(&mut self, message: &Message) {
        let established: Vec<SessionId> = self
            .sessions
            .iter()
            .filter(|(_, s)| matches!(s.phase, Phase::Established { .. }))
            .map(|(id, _)| *id)
            .collect();
        for session in established {
            self.outbox.push_back(Outgoing::Send {
                session,
                message: message.clone(),
            });
        }
    }

    /// The ambulance's own emergency stop button was pressed: stop, latch, tell everyone.
    pub fn local_estop(&mut self, now: Instant, reason: &str) {
        self.supervisor.local_estop(reason, &mut self.exec);
        let fault = Fault {
            at_us: self.link_time_us(now),
            code: FaultCode::EStop,
            detail: truncate_text(&format!("ambulance emergency stop: {reason}")),
        };
        self.broadcast(&Message::Fault(fault));
        self.broadcast_status(now);
    }

    /// The ambulance's own emergency stop was released; the robot holds.
    pub fn local_estop_clear(&mut self, now: Instant) {
        self.supervisor.local_estop_clear(&mut self.exec);
        self.broadcast_status(now);
    }

    /// Whether a console is in command and heard: the robot loop's watchdog is fed only
    /// while this holds.
    pub fn commander_alive(&self) -> bool {
        self.commander.is_some() && !self.supervisor.link_lost()
    }

    /// Hands the supervisor the robot side's latest state, so proposals and approvals are
    /// checked as the robot loop will check them (see [`Supervisor::set_robot_view`]).
    pub fn set_robot_view(&mut self, view: RobotView) {
        self.supervisor.set_robot_view(view);
    }

    /// Something happened in the robot loop: the supervisor learns the real mode and
    /// which plans ended, and every session hears faults and refusals at once. A mode the
    /// loop reported before it handled every request sent is stale and left out (see
    /// [`SlaveCore`]).
    pub fn on_controller_event(&mut self, now: Instant, event: &ControllerEvent) {
        if let ControllerEvent::ModeChanged {
            mode,
            requests_handled,
        } = event
        {
            let sent = self.requests_sent();
            if *requests_handled < sent {
                debug!(
                    ?mode,
                    requests_handled, sent, "mode reported before the latest request; ignored"
                );
                return;
            }
        }
        self.supervisor.on_controller_event(event);
        let at_us = self.link_time_us(now);
        match event {
            ControllerEvent::Fault { code, detail } => {
                let fault = Fault {
                    at_us,
                    code: *code,
                    detail: truncate_text(detail),
                };
                self.broadcast(&Message::Fault(fault));
            }
            ControllerEvent::PlanRefused { plan_id, detail } => {
                let fault = Fault {
                    at_us,
                    code: FaultCode::PlanRefused,
                    detail: truncate_text(&format!("{plan_id} refused before motion: {detail}")),
                };
                self.broadcast(&Message::Fault(fault));
            }
            ControllerEvent::ModeChanged { .. }
            | ControllerEvent::PlanEnded { .. }
            | ControllerEvent::Landed { .. } => {}
        }
        self.broadcast_status(now);
    }

    /// The status every session sees.
    pub fn status(&self, now: Instant) -> Status {
        Status {
            at_us: self.link_time_us(now),
            mode: self.supervisor.mode(),
            estop_latched: self.supervisor.estop_latched(),
            awaiting_approval: self.supervisor.awaiting_approval(),
            active_plan: self.supervisor.active_plan(),
            console: self
                .commander
                .and_then(|id| self.sessions.get(&id))
                .map(|s| s.peer.name.clone()),
        }
    }

    fn on_hello(&mut self, now: Instant, id: SessionId, hello: Hello) {
        let Some((peer, nonce)) = self.sessions.get(&id).map(|s| (s.peer.clone(), s.nonce)) else {
            return;
        };
        if hello.protocol_version != self.config.protocol_version {
            let reason = RejectReason::VersionMismatch {
                ambulance: self.config.protocol_version,
                console: hello.protocol_version,
            };
            let detail = format!(
                "this ambulance speaks protocol {} but the console speaks {}: update the older side",
                self.config.protocol_version, hello.protocol_version
            );
            return self.reject(
                now,
                id,
                reason,
                detail,
                teleecho_protocol::CloseCode::VersionMismatch,
            );
        }
        if hello.role != peer.role || peer.role == Role::Ambulance {
            let reason = RejectReason::RoleMismatch {
                claimed: hello.role,
                certified: peer.role,
            };
            let detail = format!(
                "the certificate of {} grants the {} role, the hello claimed {}",
                peer.name, peer.role, hello.role
            );
            return self.reject(
                now,
                id,
                reason,
                detail,
                teleecho_protocol::CloseCode::Refused,
            );
        }
        let established = self
            .sessions
            .values()
            .filter(|s| matches!(s.phase, Phase::Established { .. }))
            .count();
        if established >= usize::try_from(self.config.max_sessions).unwrap_or(usize::MAX) {
            let max = self.config.max_sessions;
            let detail = format!("this ambulance serves at most {max} sessions; try again later");
            return self.reject(
                now,
                id,
                RejectReason::TooManySessions { max },
                detail,
                teleecho_protocol::CloseCode::Refused,
            );
        }
        if peer.role == Role::Console && !self.take_command(now, id) {
            let holder = self.status(now).console.unwrap_or_default();
            let detail =
                format!("{holder} already commands this ambulance; connect as an observer");
            return self.reject(
                now,
                id,
                RejectReason::Busy { holder },
                detail,
                teleecho_protocol::CloseCode::Refused,
            );
        }
        let heartbeat = HeartbeatMonitor::new(self.config.heartbeat, self.epoch, now);
        let ack = HelloAck {
            protocol_version: self.config.protocol_version,
            software_version: self.config.software_version.clone(),
            ambulance_id: self.config.ambulance_id.clone(),
            granted_role: peer.role,
            session_nonce: nonce,
            heartbeat_interval_ms: millis(self.config.heartbeat.interval),
            peer_timeout_ms: millis(self.config.heartbeat.peer_timeout),
            ambulance: self.config.description.clone(),
        };
        if let Some(session) = self.sessions.get_mut(&id) {
            session.phase = Phase::Established {
                heartbeat,
                gate: CommandGate::new(peer.role, nonce),
            };
        }
        info!(session = id.0, peer = %peer.name, role = %peer.role, software = %hello.software_version, "session established");
        self.send(id, Message::HelloAck(ack));
        let status = self.status(now);
        self.send(id, Message::Status(status));
        self.handle_timeout(now);
    }

    /// Gives command to console session `id` unless a live console holds it. A console
    /// whose link is lost can be replaced by any console (its own operator reconnecting
    /// before the old connection times out, or a colleague taking over); the lost session
    /// could not command anyway, and the new one starts with nothing approved.
    fn take_command(&mut self, now: Instant, id: SessionId) -> bool {
        if let Some(holder) = self.commander {
            let replaceable = self.sessions.get(&holder).is_none_or(|s| {
                matches!(&s.phase, Phase::Established { heartbeat, .. } if heartbeat.is_peer_lost())
            });
            if !replaceable {
                return false;
            }
            info!(old = holder.0, new = id.0, "a lost console is superseded");
            self.close(
                now,
                holder,
                teleecho_protocol::CloseCode::Refused,
                "superseded by a new console session".into(),
            );
        }
        self.commander = Some(id);
        self.supervisor.on_console_attached(&mut self.exec);
        true
    }

    fn on_command(&mut self, now: Instant, id: SessionId, command: Command) {
        let now_us = self.link_time_us(now);
        let Some(Session {
            peer,
            phase: Phase::Established { gate, .. },
            ..
        }) = self.sessions.get_mut(&id)
        else {
            return;
        };
        let seq = command.seq;
        let what = command.body.name();
        let answer = gate.admit(&command).and_then(|()| {
            self.supervisor
                .handle(now_us, &peer.name, command.body, &mut self.exec)
        });
        match answer {
            Ok(()) => {
                info!(session = id.0, seq, command = what, "command accepted");
                self.send(id, Message::Ack(Ack { command_seq: seq }));
                self.broadcast_status(now);
            }
            Err(reason) => {
                warn!(session = id.0, seq, command = what, %reason, "command refused");
                self.send(
                    id,
                    Message::Nack(Nack {
                        command_seq: seq,
                        reason,
                    }),
                );
            }
        }
    }

    fn on_peer_lost(&mut self, now: Instant, id: SessionId, silent_for: std::time::Duration) {
        warn!(
            session = id.0,
            silent_ms = silent_for.as_millis(),
            "peer lost"
        );
        if self.commander == Some(id) {
            self.supervisor.on_link_lost(&mut self.exec);
            let fault = Fault {
                at_us: self.link_time_us(now),
                code: FaultCode::LinkLost,
                detail: format!(
                    "console silent for {} ms: robot holds or retracts; a fresh approval is needed",
                    silent_for.as_millis()
                ),
            };
            self.broadcast(&Message::Fault(fault));
            self.broadcast_status(now);
        }
    }

    fn on_peer_recovered(&mut self, now: Instant, id: SessionId) {
        info!(session = id.0, "peer recovered");
        if self.commander == Some(id) {
            self.supervisor.on_link_restored(&mut self.exec);
            self.broadcast_status(now);
        }
    }

    /// The console in command is gone (closed, superseded, protocol violation): the robot
    /// reacts as to a lost link, and every session hears about it at once.
    fn release_command(&mut self, now: Instant, id: SessionId) {
        if self.commander != Some(id) {
            return;
        }
        self.commander = None;
        let was_lost = self.supervisor.link_lost();
        self.supervisor.on_link_lost(&mut self.exec);
        if !was_lost {
            let fault = Fault {
                at_us: self.link_time_us(now),
                code: FaultCode::LinkLost,
                detail: "the console in command disconnected: robot holds or retracts".into(),
            };
            self.broadcast(&Message::Fault(fault));
        }
        self.broadcast_status(now);
    }

    fn reject(
        &mut self,
        now: Instant,
        id: SessionId,
        reason: RejectReason,
        detail: String,
        code: teleecho_protocol::CloseCode,
    ) {
        warn!(session = id.0, ?reason, %detail, "handshake refused");
        self.send(
            id,
            Message::HelloReject(HelloReject {
                reason,
                detail: truncate_text(&detail),
            }),
        );
        self.close(now, id, code, detail);
    }

    fn close(
        &mut self,
        now: Instant,
        id: SessionId,
        code: teleecho_protocol::CloseCode,
        reason: String,
    ) {
        if let Some(session) = self.sessions.get_mut(&id) {
            if matches!(session.phase, Phase::Closing) {
                return;
            }
            session.phase = Phase::Closing;
            self.outbox.push_back(Outgoing::Close {
                session: id,
                code,
                reason,
            });
        }
        self.release_command(now, id);
    }

    fn send(&mut self, session: SessionId, message: Message) {
        self.outbox.push_back(Outgoing::Send { session, message });
    }

    fn broadcast_status(&mut self, now: Instant) {
        self.next_status_at = now + self.config.status_interval;
        let status = self.status(now);
        self.broadcast(&Message::Status(status));
    }
}

fn millis(duration: std::time::Duration) -> u32 {
    u32::try_from(duration.as_millis()).unwrap_or(u32::MAX)
}
