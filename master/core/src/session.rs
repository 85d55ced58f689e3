//! [`MasterSession`]: the console's side of one control session, sans-IO.

use std::collections::{BTreeMap, VecDeque};
use std::time::{Duration, Instant};

use teleecho_protocol::link::{HeartbeatMonitor, LinkEvent};
use teleecho_protocol::{
    Approval, Command, CommandBody, EncodeError, Hello, HelloAck, Message, Plan, PlanHash, PlanId,
    Role, Validate,
};

use crate::config::MasterConfig;
use crate::event::{MasterEvent, SessionError};

/// A plan we proposed, as the operator will see it for approval.
#[derive(Debug, Clone, PartialEq)]
pub struct PendingPlan {
    /// The plan, exactly as sent.
    pub plan: Plan,
    /// Its hash, which an approval names.
    pub hash: PlanHash,
    /// Whether the ambulance confirmed (Ack) that it holds the plan within its envelope.
    pub held: bool,
}

/// Link health for the status line and the connection panel.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkSummary {
    /// The ambulance's name from its HelloAck.
    pub ambulance_id: String,
    /// The role the ambulance granted us.
    pub granted_role: Role,
    /// Smoothed round-trip time, once measured.
    pub rtt: Option<Duration>,
    /// Time since the ambulance's last heartbeat.
    pub heartbeat_age: Duration,
    /// Whether the ambulance currently counts as lost.
    pub peer_lost: bool,
}

#[derive(Debug)]
enum Phase {
    AwaitingAck {
        deadline: Instant,
    },
    Established {
        ack: HelloAck,
        heartbeat: HeartbeatMonitor,
    },
    Ended,
}

#[derive(Debug, Clone, Copy)]
struct InFlight {
    command: &'static str,
    plan: Option<PlanId>,
}

/// The console's side of a control session.
///
/// Drive it like quinn-proto: feed [`MasterSession::handle_message`] and
/// [`MasterSession::handle_timeout`], send what [`MasterSession::poll_transmit`] yields,
/// act on [`MasterSession::poll_event`]. Operator actions are method calls
/// ([`MasterSession::propose`], [`MasterSession::approve`], [`MasterSession::command`]);
/// an Approval is sent by [`MasterSession::approve`] and nothing else.
#[derive(Debug)]
pub struct MasterSession {
    config: MasterConfig,
    epoch: Instant,
    phase: Phase,
    next_seq: u64,
    in_flight: BTreeMap<u64, InFlight>,
    pending: BTreeMap<PlanId, PendingPlan>,
    outbox: VecDeque<Message>,
    events: VecDeque<MasterEvent>,
}

impl MasterSession {
    /// Starts a session: the Hello is queued at once. `epoch` is this side's link clock zero.
    pub fn new(config: MasterConfig, epoch: Instant, now: Instant) -> MasterSession {
        let hello = Hello {
            protocol_version: config.protocol_version,
            role: config.role,
            software_version: config.software_version.clone(),
        };
        MasterSession {
            phase: Phase::AwaitingAck {
                deadline: now + config.handshake_timeout,
            },
            config,
            epoch,
            next_seq: 1,
            in_flight: BTreeMap::new(),
            pending: BTreeMap::new(),
            outbox: VecDeque::from([Message::Hello(hello)]),
            events: VecDeque::new(),
        }
    }

    /// Takes in a message from the ambulance.
    pub fn handle_message(&mut self, now: Instant, message: Message) {
        match (&mut self.phase, message) {
            (Phase::Ended, _) => {}
            (Phase::AwaitingAck { .. }, Message::HelloAck(ack)) => {
                // Beat often enough for the ambulance's timeout, and give it as long as its
                // own interval needs, whatever our local settings say.
                let agreed = self.config.heartbeat.agreed_with(
                    Duration::from_millis(u64::from(ack.heartbeat_interval_ms)),
                    Duration::from_millis(u64::from(ack.peer_timeout_ms)),
                );
                let heartbeat = HeartbeatMonitor::new(agreed, self.epoch, now);
                self.events.push_back(MasterEvent::Connected(ack.clone()));
                self.phase = Phase::Established { ack, heartbeat };
                self.handle_timeout(now);
            }
            (Phase::AwaitingAck { .. }, Message::HelloReject(reject)) => {
                self.phase = Phase::Ended;
                self.events.push_back(MasterEvent::Rejected(reject));
            }
            (Phase::Established { heartbeat, .. }, Message::Heartbeat(beat)) => {
                if let Ok(Some(LinkEvent::PeerRecovered)) = heartbeat.on_heartbeat(now, &beat) {
                    self.events.push_back(MasterEvent::PeerRecovered);
                }
            }
            (Phase::Established { .. }, Message::Ack(ack)) => self.on_ack(ack.command_seq),
            (Phase::Established { .. }, Message::Nack(nack)) => {
                let in_flight = self.in_flight.remove(&nack.command_seq);
                if let Some(plan_id) = in_flight.and_then(|f| f.plan) {
                    self.pending.remove(&plan_id);
                }
                self.events.push_back(MasterEvent::Nacked {
                    seq: nack.command_seq,
                    command: in_flight.map_or("unknown", |f| f.command),
                    reason: nack.reason,
                });
            }
            (Phase::Established { .. }, Message::RobotState(state)) => {
                self.events.push_back(MasterEvent::RobotState(state));
            }
            (Phase::Established { .. }, Message::WrenchSample(wrench)) => {
                self.events.push_back(MasterEvent::Wrench(wrench));
            }
            (Phase::Established { .. }, Message::Status(status)) => {
                if status.awaiting_approval.is_none() {
                    // The ambulance no longer holds any proposal (aborted, link loss, e-stop).
                    self.pending.retain(|_, p| !p.held);
                }
                self.events.push_back(MasterEvent::Status(status));
            }
            (Phase::Established { .. }, Message::Fault(fault)) => {
                self.events.push_back(MasterEvent::Fault(fault));
            }
            (_, other) => self
                .events
                .push_back(MasterEvent::ProtocolViolation(format!(
                    "unexpected {} from the ambulance",
                    other.kind()
                ))),
        }
    }

    /// Sends due heartbeats, detects a lost ambulance or a handshake timeout.
    pub fn handle_timeout(&mut self, now: Instant) {
        match &mut self.phase {
            Phase::AwaitingAck { deadline } if now >= *deadline => {
                self.phase = Phase::Ended;
                self.events.push_back(MasterEvent::HandshakeTimedOut);
            }
            Phase::Established { heartbeat, .. } => {
                if let Some(LinkEvent::PeerLost { silent_for }) = heartbeat.handle_timeout(now) {
                    self.events.push_back(MasterEvent::PeerLost { silent_for });
                }
                if let Some(beat) = heartbeat.poll_heartbeat(now) {
                    self.outbox.push_back(Message::Heartbeat(beat));
                }
            }
            Phase::AwaitingAck { .. } | Phase::Ended => {}
        }
    }

    /// When to call [`MasterSession::handle_timeout`] next; `None` once ended.
    pub fn poll_timeout(&self) -> Option<Instant> {
        match &self.phase {
            Phase::AwaitingAck { deadline } => Some(*deadline),
            Phase::Established { heartbeat, .. } => Some(heartbeat.poll_timeout()),
            Phase::Ended => None,
        }
    }

    /// The next message to send.
    pub fn poll_transmit(&mut self) -> Option<Message> {
        self.outbox.pop_front()
    }

    /// The next event for the application.
    pub fn poll_event(&mut self) -> Option<MasterEvent> {
        self.events.pop_front()
    }

    /// Whether the handshake completed and the session has not ended.
    pub fn is_established(&self) -> bool {
        matches!(self.phase, Phase::Established { .. })
    }

    /// Whether the session ended (refused or timed out in the handshake).
    pub fn is_ended(&self) -> bool {
        matches!(self.phase, Phase::Ended)
    }

    /// The ambulance's HelloAck, once established.
    pub fn hello_ack(&self) -> Option<&HelloAck> {
        match &self.phase {
            Phase::Established { ack, .. } => Some(ack),
            Phase::AwaitingAck { .. } | Phase::Ended => None,
        }
    }

    /// Link health, once established.
    pub fn link(&self, now: Instant) -> Option<LinkSummary> {
        match &self.phase {
            Phase::Established { ack, heartbeat } => Some(LinkSummary {
                ambulance_id: ack.ambulance_id.clone(),
                granted_role: ack.granted_role,
                rtt: heartbeat.smoothed_rtt(),
                heartbeat_age: heartbeat.heartbeat_age(now),
                peer_lost: heartbeat.is_peer_lost(),
            }),
            Phase::AwaitingAck { .. } | Phase::Ended => None,
        }
    }

    /// Sends a command (abort, e-stop, mode request, ...) and returns its sequence number.
    /// The ambulance answers with an Ack or a Nack event naming it.
    pub fn command(&mut self, body: CommandBody) -> Result<u64, SessionError> {
        let plan = match &body {
            CommandBody::Plan(plan) => Some(plan.plan_id),
            _ => None,
        };
        let Phase::Established { ack, .. } = &self.phase else {
            return Err(SessionError::NotConnected);
        };
        let command = Command {
            nonce: ack.session_nonce,
            seq: self.next_seq,
            body,
        };
        command.validate().map_err(EncodeError::Invalid)?;
        self.next_seq += 1;
        self.in_flight.insert(
            command.seq,
            InFlight {
                command: command.body.name(),
                plan,
            },
        );
        let seq = command.seq;
        self.outbox.push_back(Message::Command(command));
        Ok(seq)
    }

    /// Proposes a plan: sends it to the ambulance, which checks it against its envelope and
    /// holds it. Nothing moves. Returns the hash the operator's approval will name.
    pub fn propose(&mut self, plan: Plan) -> Result<PlanHash, SessionError> {
        self.propose_with_seq(plan).map(|(_, hash)| hash)
    }

    /// [`MasterSession::propose`], also returning the proposal's command sequence number,
    /// which the ambulance's Ack (held) or Nack (refused, with its reason) names: with it a
    /// caller tells the answer to this proposal from the answer to an earlier one.
    pub fn propose_with_seq(&mut self, plan: Plan) -> Result<(u64, PlanHash), SessionError> {
        let hash = PlanHash::of(&plan).map_err(EncodeError::Serialize)?;
        let plan_id = plan.plan_id;
        let seq = self.command(CommandBody::Plan(plan.clone()))?;
        self.pending.insert(
            plan_id,
            PendingPlan {
                plan,
                hash,
                held: false,
            },
        );
        Ok((seq, hash))
    }

    /// The operator approves a held plan. This is the only way an Approval is sent: it names
    /// the plan's hash and expires `approval_validity` from now on the ambulance's clock
    /// (estimated conservatively from its last heartbeat).
    pub fn approve(
        &mut self,
        now: Instant,
        plan_id: PlanId,
        operator: &str,
    ) -> Result<u64, SessionError> {
        let Phase::Established { heartbeat, .. } = &self.phase else {
            return Err(SessionError::NotConnected);
        };
        let pending = self
            .pending
            .get(&plan_id)
            .ok_or(SessionError::NoSuchPlan(plan_id))?;
        if !pending.held {
            return Err(SessionError::NotYetHeld(plan_id));
        }
        let ambulance_now_us = heartbeat
            .peer_clock_lower_bound_us(now)
            .ok_or(SessionError::NoPeerClock)?;
        let validity_us =
            u64::try_from(self.config.approval_validity.as_micros()).unwrap_or(u64::MAX);
        let approval = Approval {
            plan_id,
            plan_hash: pending.hash,
            operator: operator.to_owned(),
            expires_at_us: ambulance_now_us.saturating_add(validity_us),
        };
        let seq = self.command(CommandBody::Approval(approval))?;
        self.pending.remove(&plan_id);
        Ok(seq)
    }

    /// A plan awaiting approval.
    pub fn pending_plan(&self, plan_id: PlanId) -> Option<&PendingPlan> {
        self.pending.get(&plan_id)
    }

    fn on_ack(&mut self, seq: u64) {
        let Some(in_flight) = self.in_flight.remove(&seq) else {
            self.events
                .push_back(MasterEvent::ProtocolViolation(format!(
                    "ack for unknown command {seq}"
                )));
            return;
        };
        self.events.push_back(MasterEvent::Acked {
            seq,
            command: in_flight.command,
        });
        if let Some(plan_id) = in_flight.plan
            && let Some(pending) = self.pending.get_mut(&plan_id)
        {
            pending.held = true;
            self.events.push_back(MasterEvent::AwaitingApproval {
                plan_id,
                hash: pending.hash,
            });
        }
    }
}
