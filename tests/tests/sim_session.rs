//! The control session on virtual time: handshake, heartbeats, exact loss detection,
//! replay and nonce checks, approvals, e-stop, link loss. Fast and the same every run.
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]

mod common_plan;

use std::time::Duration;

use teleecho_master_core::{MasterConfig, MasterEvent};
use teleecho_protocol::link::HeartbeatConfig;
use teleecho_protocol::{
    Approval, CloseCode, Command, CommandBody, EStop, Message, NackReason, PlanHash, PlanId,
    RejectReason, Role, SessionNonce,
};
use teleecho_slave_core::{ExecRequest, SlaveConfig};
use teleecho_tests::sim::{NONCE, SimLink};

const LIMIT: Duration = Duration::from_secs(5);

fn ms(n: u64) -> Duration {
    Duration::from_millis(n)
}

fn runs(link: &SimLink) -> usize {
    link.exec
        .iter()
        .filter(|(_, r)| matches!(r, ExecRequest::RunPlan(_)))
        .count()
}

/// Proposes `plan` and waits until the ambulance holds it.
fn propose_and_hold(link: &mut SimLink, id: u64) -> PlanHash {
    let hash = link
        .act(|s, _| s.propose(common_plan::descent(id)))
        .expect("propose");
    link.run_until_event(LIMIT, |e| matches!(e, MasterEvent::AwaitingApproval { .. }))
        .expect("held for approval");
    hash
}

fn nack_for(link: &mut SimLink, seq: u64) -> NackReason {
    match link.run_until_event(LIMIT, |e| {
        matches!(e, MasterEvent::Nacked { seq: s, .. } | MasterEvent::Acked { seq: s, .. } if *s == seq)
    }) {
        Some((_, MasterEvent::Nacked { reason, .. })) => reason,
        other => panic!("expected a nack for {seq}, got {other:?}"),
    }
}

fn raw_nack(link: &mut SimLink, seq: u64) -> NackReason {
    // Injected commands bypass the console's bookkeeping; its event says "unknown".
    nack_for(link, seq)
}

#[test]
fn handshake_grants_the_certified_role_and_measures_rtt_exactly() {
    let mut link = SimLink::connected();
    let ack = link.master.hello_ack().expect("established").clone();
    assert_eq!(ack.granted_role, Role::Console);
    assert_eq!(ack.session_nonce, NONCE);
    link.run_for(Duration::from_secs(1));
    let summary = link.master.link(link.now).expect("link");
    assert_eq!(summary.rtt, Some(ms(10)), "RTT is twice the 5 ms latency");
    assert!(!summary.peer_lost);
    assert!(summary.heartbeat_age <= ms(55));
    // Heartbeats every 50 ms both ways: ~20 in a second from the console.
    let beats = link
        .sent_by_master
        .iter()
        .filter(|(_, m)| matches!(m, Message::Heartbeat(_)))
        .count();
    assert!((20..=23).contains(&beats), "{beats} heartbeats");
}

#[test]
fn each_side_detects_a_dead_peer_exactly_at_the_timeout() {
    let mut link = SimLink::connected();
    link.run_for(ms(333));
    link.cut = true;
    let (lost_at, _) = link
        .run_until_event(LIMIT, |e| matches!(e, MasterEvent::PeerLost { .. }))
        .expect("console notices");
    let last_to_master = link.last_delivery_to_master.expect("deliveries");
    assert_eq!(
        lost_at - last_to_master,
        ms(200),
        "console: exactly the timeout"
    );

    link.run_for(ms(300));
    let (slave_lost_at, _) = link
        .exec
        .iter()
        .find(|(_, r)| *r == ExecRequest::LinkLost)
        .expect("ambulance notices")
        .clone();
    let last_to_slave = link.last_delivery_to_slave.expect("deliveries");
    assert_eq!(
        slave_lost_at - last_to_slave,
        ms(200),
        "ambulance: exactly the timeout"
    );
}

#[test]
fn a_custom_timeout_is_honoured_exactly() {
    let heartbeat = HeartbeatConfig {
        interval: ms(20),
        peer_timeout: ms(75),
    };
    let mut link = SimLink::new(
        SlaveConfig {
            heartbeat,
            ..SlaveConfig::default()
        },
        MasterConfig {
            heartbeat,
            ..MasterConfig::default()
        },
        Role::Console,
        ms(3),
    );
    link.run_for(ms(500));
    link.cut = true;
    let (lost_at, _) = link
        .run_until_event(LIMIT, |e| matches!(e, MasterEvent::PeerLost { .. }))
        .expect("console notices");
    assert_eq!(
        lost_at - link.last_delivery_to_master.expect("deliveries"),
        ms(75)
    );
}

#[test]
fn a_plan_runs_only_after_the_explicit_approval() {
    let mut link = SimLink::connected();
    let hash = propose_and_hold(&mut link, 1);
    link.run_for(Duration::from_secs(10));
    assert_eq!(runs(&link), 0, "nothing runs without approval");
    assert!(
        !link.sent_by_master.iter().any(|(_, m)| matches!(
            m,
            Message::Command(Command {
                body: CommandBody::Approval(_),
                ..
            })
        )),
        "no approval is sent without the operator's act"
    );
    link.act(|s, now| s.approve(now, PlanId(1), "dr-test"))
        .expect("approve");
    link.run_for(ms(50));
    let approved: Vec<_> = link
        .exec
        .iter()
        .filter_map(|(_, r)| match r {
            ExecRequest::RunPlan(p) => Some(p),
            _ => None,
        })
        .collect();
    assert_eq!(approved.len(), 1);
    assert_eq!(approved[0].hash, hash);
    assert_eq!(approved[0].operator, "dr-test");
    assert_eq!(approved[0].plan, common_plan::descent(1));
}

#[test]
fn a_replayed_command_is_refused_and_never_executed() {
    let mut link = SimLink::connected();
    propose_and_hold(&mut link, 1);
    link.act(|s, now| s.approve(now, PlanId(1), "dr-test"))
        .expect("approve");
    link.run_for(ms(50));
    assert_eq!(runs(&link), 1);
    let approval = link
        .sent_by_master
        .iter()
        .rev()
        .find_map(|(_, m)| match m {
            Message::Command(
                c @ Command {
                    body: CommandBody::Approval(_),
                    ..
                },
            ) => Some(c.clone()),
            _ => None,
        })
        .expect("the approval on the wire");
    link.inject_to_slave(&Message::Command(approval.clone()));
    assert_eq!(
        raw_nack(&mut link, approval.seq),
        NackReason::StaleSequence {
            last_accepted: approval.seq
        }
    );
    // Replayed with a fresh sequence number, the same approval is still refused.
    let mut bumped = approval.clone();
    bumped.seq += 100;
    link.inject_to_slave(&Message::Command(bumped.clone()));
    assert_eq!(
        raw_nack(&mut link, bumped.seq),
        NackReason::ApprovalReplayed
    );
    assert_eq!(runs(&link), 1, "the replay never reached execution");
}

#[test]
fn a_command_with_a_foreign_nonce_is_refused_and_never_executed() {
    let mut link = SimLink::connected();
    let forged = Command {
        nonce: SessionNonce([0xee; 16]),
        seq: 50,
        body: CommandBody::EStop(EStop {
            reason: "forged".into(),
        }),
    };
    link.inject_to_slave(&Message::Command(forged));
    assert_eq!(raw_nack(&mut link, 50), NackReason::ForeignNonce);
    assert!(link.exec.is_empty(), "{:?}", link.exec);
    assert!(!link.slave.supervisor().estop_latched());
}

#[test]
fn an_approval_that_expires_in_transit_is_refused() {
    // 10 ms validity, 20 ms one-way latency: void on arrival.
    let mut link = SimLink::new(
        SlaveConfig::default(),
        MasterConfig {
            approval_validity: ms(10),
            ..MasterConfig::default()
        },
        Role::Console,
        ms(20),
    );
    link.run_for(ms(200));
    propose_and_hold(&mut link, 1);
    let seq = link
        .act(|s, now| s.approve(now, PlanId(1), "dr-test"))
        .expect("approve");
    assert!(matches!(
        nack_for(&mut link, seq),
        NackReason::ApprovalExpired { .. }
    ));
    assert_eq!(runs(&link), 0);
}

#[test]
fn approvals_must_name_the_held_plan_its_hash_and_a_short_validity() {
    let mut link = SimLink::connected();
    let hash = propose_and_hold(&mut link, 1);
    let now_us = link.slave.link_time_us(link.now);
    let approval = |plan_id, plan_hash, expires_at_us| Approval {
        plan_id: PlanId(plan_id),
        plan_hash,
        operator: "mallory".into(),
        expires_at_us,
    };
    let cases = [
        (
            10,
            approval(1, PlanHash([0; 32]), now_us + 1_000_000),
            NackReason::HashMismatch,
        ),
        (
            11,
            approval(2, hash, now_us + 1_000_000),
            NackReason::UnknownPlan { plan_id: PlanId(2) },
        ),
        (
            12,
            approval(1, hash, now_us + 3_600_000_000),
            NackReason::ApprovalTooLong {
                max_validity_ms: 30_000,
            },
        ),
    ];
    for (seq, body, expected) in cases {
        link.inject_to_slave(&Message::Command(Command {
            nonce: NONCE,
            seq,
            body: CommandBody::Approval(body),
        }));
        assert_eq!(raw_nack(&mut link, seq), expected);
    }
    assert_eq!(runs(&link), 0);
}

#[test]
fn a_plan_outside_the_envelope_is_refused_with_the_reason() {
    let mut link = SimLink::connected();
    let mut strong = common_plan::descent(1);
    strong.contact_force_n = 18.0;
    link.act(|s, _| s.propose(strong)).expect("propose");
    let (_, event) = link
        .run_until_event(LIMIT, |e| matches!(e, MasterEvent::Nacked { .. }))
        .expect("refused");
    let MasterEvent::Nacked {
        reason: NackReason::OutsideEnvelope { detail },
        ..
    } = event
    else {
        panic!("{event:?}");
    };
    assert!(detail.contains("18 N exceeds the 15 N cap"), "{detail}");
    assert!(link.master.pending_plan(PlanId(1)).is_none());
}

#[test]
fn observers_are_refused_every_command() {
    let mut link = SimLink::new(
        SlaveConfig::default(),
        MasterConfig {
            role: Role::Observer,
            ..MasterConfig::default()
        },
        Role::Observer,
        ms(5),
    );
    link.run_for(ms(100));
    for body in [
        CommandBody::Plan(common_plan::descent(1)),
        CommandBody::EStopClear,
        CommandBody::EStop(EStop {
            reason: "watching".into(),
        }),
    ] {
        let seq = link.act(|s, _| s.command(body)).expect("sent");
        assert_eq!(
            nack_for(&mut link, seq),
            NackReason::NotPermitted {
                role: Role::Observer
            }
        );
    }
    assert!(link.exec.is_empty());
}

#[test]
fn a_version_mismatch_is_refused_with_both_versions() {
    let mut link = SimLink::new(
        SlaveConfig::default(),
        MasterConfig {
            protocol_version: 99,
            ..MasterConfig::default()
        },
        Role::Console,
        ms(5),
    );
    let (_, event) = link
        .run_until_event(LIMIT, |e| matches!(e, MasterEvent::Rejected(_)))
        .expect("rejected");
    let MasterEvent::Rejected(reject) = event else {
        unreachable!()
    };
    assert_eq!(
        reject.reason,
        RejectReason::VersionMismatch {
            ambulance: teleecho_protocol::PROTOCOL_VERSION,
            console: 99
        }
    );
    assert_eq!(link.closes.len(), 1);
    assert_eq!(link.closes[0].1, CloseCode::VersionMismatch);
    assert!(link.master.is_ended());
}

#[test]
fn a_claimed_role_must_match_the_certificate() {
    // The certificate says observer; the hello claims console.
    let mut link = SimLink::new(
        SlaveConfig::default(),
        MasterConfig::default(),
        Role::Observer,
        ms(5),
    );
    let (_, event) = link
        .run_until_event(LIMIT, |e| matches!(e, MasterEvent::Rejected(_)))
        .expect("rejected");
    assert!(matches!(
        event,
        MasterEvent::Rejected(r) if r.reason == RejectReason::RoleMismatch { claimed: Role::Console, certified: Role::Observer }
    ));
}

#[test]
fn a_silent_connection_is_closed_at_the_handshake_timeout() {
    let mut link = SimLink::connected();
    // A second connection that never says hello.
    let other = teleecho_slave_core::SessionId(2);
    let opened = link.now;
    link.slave.open_session(
        opened,
        other,
        teleecho_slave_core::PeerIdentity {
            role: Role::Observer,
            name: "mute".into(),
        },
        SessionNonce([2; 16]),
    );
    let deadline = opened + SlaveConfig::default().handshake_timeout;
    link.slave.handle_timeout(deadline - ms(1));
    let mut closes = Vec::new();
    while let Some(out) = link.slave.poll_outgoing() {
        closes.push(out);
    }
    assert!(
        !closes
            .iter()
            .any(|o| matches!(o, teleecho_slave_core::Outgoing::Close { .. }))
    );
    link.slave.handle_timeout(deadline);
    let mut closed = false;
    while let Some(out) = link.slave.poll_outgoing() {
        closed |= matches!(out, teleecho_slave_core::Outgoing::Close { session, code: CloseCode::HandshakeTimeout, .. } if session == other);
    }
    assert!(closed);
}

#[test]
fn the_estop_latches_until_cleared() {
    let mut link = SimLink::connected();
    propose_and_hold(&mut link, 1);
    let stop = link
        .act(|s, _| {
            s.command(CommandBody::EStop(EStop {
                reason: "key".into(),
            }))
        })
        .expect("estop");
    link.run_until_event(
        LIMIT,
        |e| matches!(e, MasterEvent::Acked { seq, .. } if *seq == stop),
    )
    .expect("acked");
    assert!(
        link.exec
            .iter()
            .any(|(_, r)| matches!(r, ExecRequest::EStop { .. }))
    );
    // The held plan was voided; new plans are refused while latched.
    link.act(|s, _| s.propose(common_plan::descent(2)))
        .expect("propose");
    let (_, refused) = link
        .run_until_event(LIMIT, |e| matches!(e, MasterEvent::Nacked { .. }))
        .expect("refused");
    assert!(matches!(
        refused,
        MasterEvent::Nacked {
            reason: NackReason::EStopLatched,
            ..
        }
    ));
    let clear = link
        .act(|s, _| s.command(CommandBody::EStopClear))
        .expect("clear");
    link.run_until_event(
        LIMIT,
        |e| matches!(e, MasterEvent::Acked { seq, .. } if *seq == clear),
    )
    .expect("cleared");
    assert!(!link.slave.supervisor().estop_latched());
    propose_and_hold(&mut link, 3);
    assert_eq!(runs(&link), 0, "clearing the e-stop moves nothing");
}

#[test]
fn after_link_loss_nothing_moves_without_a_fresh_approval() {
    let mut link = SimLink::connected();
    propose_and_hold(&mut link, 1);
    link.act(|s, now| s.approve(now, PlanId(1), "dr-test"))
        .expect("approve");
    link.run_for(ms(50));
    assert_eq!(runs(&link), 1);
    link.cut = true;
    link.run_for(ms(400));
    assert!(link.exec.iter().any(|(_, r)| *r == ExecRequest::LinkLost));
    assert_eq!(link.slave.supervisor().active_plan(), None);
    link.cut = false;
    link.run_until_event(LIMIT, |e| matches!(e, MasterEvent::PeerRecovered))
        .expect("recovered");
    link.run_for(ms(100));
    assert!(
        link.exec
            .iter()
            .any(|(_, r)| *r == ExecRequest::LinkRestored)
    );
    // The old plan is gone from the ambulance: approving it again is refused.
    let now_us = link.slave.link_time_us(link.now);
    let hash = PlanHash::of(&common_plan::descent(1)).expect("hash");
    let seq = link
        .act(|s, _| {
            s.command(CommandBody::Approval(Approval {
                plan_id: PlanId(1),
                plan_hash: hash,
                operator: "dr-test".into(),
                expires_at_us: now_us + 1_000_000,
            }))
        })
        .expect("sent");
    assert_eq!(nack_for(&mut link, seq), NackReason::ApprovalReplayed);
    // A new plan, freshly approved, runs.
    propose_and_hold(&mut link, 2);
    link.act(|s, now| s.approve(now, PlanId(2), "dr-test"))
        .expect("approve");
    link.run_for(ms(50));
    assert_eq!(runs(&link), 2);
}

#[test]
fn random_loss_below_the_timeout_keeps_the_session_alive() {
    let mut link = SimLink::connected();
    // 20 % loss: losing four heartbeats in a row (200 ms) has probability 0.16 %
    // per slot; with this seed the run has none, and the result is the same every time.
    link.loss = 0.2;
    link.run_for(Duration::from_secs(20));
    let losses = link
        .master_events
        .iter()
        .filter(|(_, e)| matches!(e, MasterEvent::PeerLost { .. }))
        .count();
    let slave_losses = link
        .exec
        .iter()
        .filter(|(_, r)| *r == ExecRequest::LinkLost)
        .count();
    assert_eq!((losses, slave_losses), (0, 0));
}

#[test]
fn mismatched_heartbeat_settings_are_reconciled_by_the_console() {
    // A slow ambulance (250 ms beats, 1 s timeout) and a default console: the console
    // must not count the ambulance lost between its beats.
    let mut link = SimLink::new(
        SlaveConfig {
            heartbeat: HeartbeatConfig {
                interval: ms(250),
                peer_timeout: ms(1000),
            },
            ..SlaveConfig::default()
        },
        MasterConfig::default(),
        Role::Console,
        ms(5),
    );
    link.run_for(Duration::from_secs(10));
    assert!(link.master.is_established());
    assert!(
        !link
            .master_events
            .iter()
            .any(|(_, e)| matches!(e, MasterEvent::PeerLost { .. })),
        "the console declared a healthy ambulance lost"
    );
    // And an impatient ambulance (10 ms beats, 40 ms timeout) is served fast enough.
    let mut link = SimLink::new(
        SlaveConfig {
            heartbeat: HeartbeatConfig {
                interval: ms(10),
                peer_timeout: ms(40),
            },
            ..SlaveConfig::default()
        },
        MasterConfig::default(),
        Role::Console,
        ms(2),
    );
    link.run_for(Duration::from_secs(5));
    assert!(!link.exec.iter().any(|(_, r)| *r == ExecRequest::LinkLost));
}

#[test]
fn a_command_arriving_after_the_loss_deadline_is_refused() {
    let mut link = SimLink::connected();
    propose_and_hold(&mut link, 1);
    let hash = PlanHash::of(&common_plan::descent(1)).expect("hash");
    let now_us = link.slave.link_time_us(link.now);
    // The console falls silent; 300 ms later its approval arrives before the ambulance's
    // timer has run (a backlog in the shell), together with a heartbeat.
    link.cut = true;
    link.now += ms(300);
    link.deliver_direct(
        teleecho_tests::sim::SESSION,
        Message::Command(Command {
            nonce: NONCE,
            seq: 99,
            body: CommandBody::Approval(Approval {
                plan_id: PlanId(1),
                plan_hash: hash,
                operator: "dr-late".into(),
                expires_at_us: now_us + 5_000_000,
            }),
        }),
    );
    assert_eq!(runs(&link), 0, "the late approval never ran");
    assert_eq!(
        link.exec.first().map(|(_, r)| r.clone()),
        Some(ExecRequest::LinkLost)
    );
}

#[test]
fn any_console_may_take_over_from_a_lost_one_but_not_from_a_live_one() {
    use teleecho_protocol::{Hello, PROTOCOL_VERSION};
    use teleecho_slave_core::{Outgoing, PeerIdentity, SessionId};

    let mut link = SimLink::connected();
    let colleague = SessionId(7);
    let hello = Message::Hello(Hello {
        protocol_version: PROTOCOL_VERSION,
        role: Role::Console,
        software_version: "colleague".into(),
    });
    let open = |link: &mut SimLink, id| {
        let now = link.now;
        link.slave.open_session(
            now,
            id,
            PeerIdentity {
                role: Role::Console,
                name: "console-colleague".into(),
            },
            SessionNonce([7; 16]),
        );
    };
    // While the first console is live, the colleague is refused as busy.
    open(&mut link, colleague);
    link.deliver_direct(colleague, hello.clone());
    assert!(link.other_sessions.iter().any(|(_, o)| matches!(o,
        Outgoing::Send { message: Message::HelloReject(r), .. } if matches!(r.reason, RejectReason::Busy { .. }))));
    // Once the first console is lost, a new colleague session takes command.
    link.cut = true;
    link.run_for(ms(400));
    let second = SessionId(8);
    open(&mut link, second);
    link.other_sessions.clear();
    link.deliver_direct(second, hello);
    assert!(link.other_sessions.iter().any(|(_, o)| matches!(o,
        Outgoing::Send { session, message: Message::HelloAck(_) } if *session == second)));
    assert!(
        link.closes
            .iter()
            .any(|(_, code, _)| *code == CloseCode::Refused),
        "the lost session is closed"
    );
    assert_eq!(
        link.slave.status(link.now).console.as_deref(),
        Some("console-colleague")
    );
    // Taking over restores the link for the robot loop, and nothing runs.
    assert_eq!(
        link.exec.last().map(|(_, r)| r.clone()),
        Some(ExecRequest::LinkRestored)
    );
    assert_eq!(runs(&link), 0);
}

#[test]
fn sessions_beyond_the_limit_are_refused() {
    use teleecho_protocol::{Hello, PROTOCOL_VERSION};
    use teleecho_slave_core::{Outgoing, PeerIdentity, SessionId};

    let mut link = SimLink::new(
        SlaveConfig {
            max_sessions: 2,
            ..SlaveConfig::default()
        },
        MasterConfig::default(),
        Role::Console,
        ms(5),
    );
    link.run_for(ms(100));
    let hello = Message::Hello(Hello {
        protocol_version: PROTOCOL_VERSION,
        role: Role::Observer,
        software_version: "watcher".into(),
    });
    for id in [SessionId(10), SessionId(11)] {
        let now = link.now;
        link.slave.open_session(
            now,
            id,
            PeerIdentity {
                role: Role::Observer,
                name: format!("observer-{}", id.0),
            },
            SessionNonce([id.0 as u8; 16]),
        );
        link.deliver_direct(id, hello.clone());
    }
    let answered = |id: SessionId, accepted: bool| {
        link.other_sessions.iter().any(|(_, o)| match o {
            Outgoing::Send {
                session,
                message: Message::HelloAck(_),
            } => *session == id && accepted,
            Outgoing::Send {
                session,
                message: Message::HelloReject(r),
            } => {
                *session == id && !accepted && r.reason == RejectReason::TooManySessions { max: 2 }
            }
            _ => false,
        })
    };
    assert!(answered(SessionId(10), true), "the second session fits");
    assert!(answered(SessionId(11), false), "the third is refused");
    assert!(link.master.is_established(), "the console is unaffected");
}

/// Sends a mode request from the console and runs until its Ack; returns its sequence.
fn mode_request_acked(link: &mut SimLink, mode: teleecho_protocol::RequestedMode) -> u64 {
    use teleecho_protocol::ModeRequest;
    let seq = link
        .act(|s, _| s.command(CommandBody::ModeRequest(ModeRequest { mode })))
        .expect("command");
    link.run_until_event(
        LIMIT,
        |e| matches!(e, MasterEvent::Acked { seq: s, .. } if *s == seq),
    )
    .expect("acked");
    seq
}

#[test]
fn a_mode_the_loop_reported_before_it_saw_a_request_is_not_the_status() {
    use teleecho_protocol::{RequestedMode, RobotMode};
    use teleecho_slave_core::robot::ControllerEvent;

    let mut link = SimLink::connected();
    let seq = mode_request_acked(&mut link, RequestedMode::Retract);
    assert_eq!(link.exec.len(), 1, "{:?}", link.exec);
    let status_now = |link: &SimLink| link.slave.status(link.now).mode;
    assert_eq!(status_now(&link), RobotMode::Retracting);
    // The loop's report from before it took the retraction reaches the core only now.
    let stale = ControllerEvent::ModeChanged {
        mode: RobotMode::Fault,
        requests_handled: 0,
    };
    link.slave.on_controller_event(link.now, &stale);
    link.pump_now();
    assert_eq!(status_now(&link), RobotMode::Retracting, "a stale report");
    // Its report having handled it is the status.
    let handled = ControllerEvent::ModeChanged {
        mode: RobotMode::Holding,
        requests_handled: 1,
    };
    link.slave.on_controller_event(link.now, &handled);
    link.pump_now();
    assert_eq!(status_now(&link), RobotMode::Holding);
    link.run_for(ms(100));
    let after_ack: Vec<RobotMode> = link
        .master_events
        .iter()
        .skip_while(|(_, e)| !matches!(e, MasterEvent::Acked { seq: s, .. } if *s == seq))
        .filter_map(|(_, e)| match e {
            MasterEvent::Status(status) => Some(status.mode),
            _ => None,
        })
        .collect();
    assert!(
        !after_ack.contains(&RobotMode::Fault),
        "the console heard the stale mode: {after_ack:?}"
    );
    assert_eq!(after_ack.last(), Some(&RobotMode::Holding));
}

#[test]
fn a_request_the_loop_never_got_does_not_hold_back_its_later_reports() {
    use teleecho_protocol::{RequestedMode, RobotMode};
    use teleecho_slave_core::robot::ControllerEvent;

    let mut link = SimLink::connected();
    mode_request_acked(&mut link, RequestedMode::Hold);
    // The loop's inbox was full: the shell says so, and the loop's reports count again.
    link.slave.exec_undelivered();
    let report = ControllerEvent::ModeChanged {
        mode: RobotMode::Idle,
        requests_handled: 0,
    };
    link.slave.on_controller_event(link.now, &report);
    assert_eq!(link.slave.status(link.now).mode, RobotMode::Idle);
}
