//! The control link over real QUIC on 127.0.0.1: mutual TLS, roles, replay and nonce checks
//! through the real agent, dead-peer detection on real sockets. Every await has a deadline.
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]

mod common_plan;

use std::time::Duration;

use teleecho_console::{Console, ConsoleError};
use teleecho_link::{CertificateAuthority, IdentityRequest, clock};
use teleecho_master_core::{MasterConfig, MasterEvent};
use teleecho_protocol::{
    Approval, CloseCode, Command, CommandBody, Message, NackReason, PlanHash, PlanId, RejectReason,
    RequestedMode, Role, SessionNonce,
};
use teleecho_slave_core::{ExecRequest, SlaveConfig};
use teleecho_tests::quic::{DEADLINE, RawConsole, SilentAmbulance, TestFleet, issue};

async fn connect(fleet: &TestFleet, role: Role) -> Result<Console, ConsoleError> {
    let identity = fleet.identity(role, &format!("{role}-test"));
    let session = MasterConfig {
        role,
        ..MasterConfig::default()
    };
    tokio::time::timeout(
        DEADLINE,
        Console::connect(fleet.console(Some(identity), session)),
    )
    .await
    .expect("connect finished in time")
}

async fn expect_refused(options: teleecho_console::ConsoleOptions) -> ConsoleError {
    match tokio::time::timeout(DEADLINE, Console::connect(options))
        .await
        .expect("connect finished in time")
    {
        Ok(_) => panic!("the ambulance accepted a connection it must refuse"),
        Err(error) => error,
    }
}

#[tokio::test]
async fn a_console_certificate_connects_and_exchanges_heartbeats() {
    let fleet = TestFleet::start(SlaveConfig::default()).await;
    let mut console = connect(&fleet, Role::Console).await.expect("connected");
    let ack = console.hello_ack().expect("ack").clone();
    assert_eq!(ack.granted_role, Role::Console);
    assert_eq!(ack.ambulance_id, teleecho_tests::quic::AMBULANCE);
    // Heartbeats have gone both ways once we have an RTT (it needs our beat echoed).
    tokio::time::timeout(DEADLINE, async {
        loop {
            console.next_event().await.expect("session alive");
            if console.link().is_some_and(|l| l.rtt.is_some()) {
                return;
            }
        }
    })
    .await
    .expect("RTT measured in time");
    let link = console.link().expect("link");
    assert!(!link.peer_lost);
    assert!(link.rtt.expect("rtt") < Duration::from_millis(100));
    console.close().await;
    fleet.agent.shutdown().await;
}

#[tokio::test]
async fn a_missing_client_certificate_is_refused() {
    let fleet = TestFleet::start(SlaveConfig::default()).await;
    let error = expect_refused(fleet.console(None, MasterConfig::default())).await;
    // TLS alert 116: certificate_required.
    assert!(
        matches!(
            error,
            ConsoleError::CertificateRefused {
                alert: Some(116),
                ..
            }
        ),
        "{error:?}"
    );
}

#[tokio::test]
async fn a_certificate_from_another_ca_is_refused() {
    let fleet = TestFleet::start(SlaveConfig::default()).await;
    let stranger = CertificateAuthority::generate("elsewhere", 1).expect("CA");
    let identity = issue(&stranger, Role::Console, "intruder");
    let error = expect_refused(fleet.console(Some(identity), MasterConfig::default())).await;
    // TLS alert 48: unknown_ca.
    assert!(
        matches!(
            error,
            ConsoleError::CertificateRefused {
                alert: Some(48),
                ..
            }
        ),
        "{error:?}"
    );
}

#[tokio::test]
async fn an_expired_certificate_is_refused() {
    let fleet = TestFleet::start(SlaveConfig::default()).await;
    let now = time::OffsetDateTime::now_utc();
    let expired = fleet
        .ca
        .issue(&IdentityRequest {
            role: Role::Console,
            name: "console-expired".into(),
            not_before: now - time::Duration::days(30),
            not_after: now - time::Duration::days(1),
        })
        .expect("issue")
        .identity();
    let error = expect_refused(fleet.console(Some(expired), MasterConfig::default())).await;
    // TLS alert 45: certificate_expired.
    assert!(
        matches!(
            error,
            ConsoleError::CertificateRefused {
                alert: Some(45),
                ..
            }
        ),
        "{error:?}"
    );
}

#[tokio::test]
async fn an_ambulance_with_the_wrong_name_is_not_trusted() {
    let fleet = TestFleet::start(SlaveConfig::default()).await;
    let mut options = fleet.console(
        Some(fleet.identity(Role::Console, "console-test")),
        MasterConfig::default(),
    );
    options.ambulance = "ambulance-elsewhere".into();
    let error = expect_refused(options).await;
    assert!(
        matches!(error, ConsoleError::AmbulanceNotTrusted { .. }),
        "{error:?}"
    );
    assert!(error.to_string().contains("--ambulance"), "{error}");
    fleet.agent.shutdown().await;
}

#[tokio::test]
async fn an_observer_may_watch_but_not_command() {
    let fleet = TestFleet::start(SlaveConfig::default()).await;
    let mut exec = fleet.agent.subscribe_exec();
    let mut observer = connect(&fleet, Role::Observer)
        .await
        .expect("observers connect");
    assert_eq!(
        observer.hello_ack().expect("ack").granted_role,
        Role::Observer
    );
    let seq = observer
        .act(|s, _| {
            s.command(CommandBody::ModeRequest(teleecho_protocol::ModeRequest {
                mode: RequestedMode::Retract,
            }))
        })
        .expect("sent");
    let reason = observer
        .wait_for("the ambulance's answer", DEADLINE, |e| match e {
            MasterEvent::Nacked { seq: s, reason, .. } if s == seq => Some(reason),
            _ => None,
        })
        .await
        .expect("answered");
    assert_eq!(
        reason,
        NackReason::NotPermitted {
            role: Role::Observer
        }
    );
    // The observer still receives telemetry.
    observer
        .wait_for("robot state", DEADLINE, |e| {
            matches!(e, MasterEvent::RobotState(_)).then_some(())
        })
        .await
        .expect("telemetry");
    assert!(exec.try_recv().is_err(), "nothing reached execution");
    observer.close().await;
    fleet.agent.shutdown().await;
}

#[tokio::test]
async fn replayed_and_foreign_commands_are_refused_and_never_reach_execution() {
    let fleet = TestFleet::start(SlaveConfig::default()).await;
    let mut exec = fleet.agent.subscribe_exec();
    let mut raw = RawConsole::connect(
        fleet.agent.local_addr(),
        &fleet.ca.cert_der(),
        fleet.identity(Role::Console, "console-raw"),
        Role::Console,
    )
    .await;
    let nonce = raw.ack.session_nonce;
    let plan = common_plan::landing(1);
    let hash = PlanHash::of(&plan).expect("hash");
    let answer = |seq: u64| {
        move |m: &Message| match m {
            Message::Ack(a) if a.command_seq == seq => Some(Ok(())),
            Message::Nack(n) if n.command_seq == seq => Some(Err(n.reason.clone())),
            _ => None,
        }
    };
    raw.send(&Message::Command(Command {
        nonce,
        seq: 1,
        body: CommandBody::Plan(plan),
    }))
    .await;
    assert_eq!(raw.wait_for(answer(1)).await, Ok(()));
    let ambulance_now_us = raw
        .wait_for(|m| match m {
            Message::Heartbeat(h) => Some(h.sent_at_us),
            _ => None,
        })
        .await;
    let approval = Message::Command(Command {
        nonce,
        seq: 2,
        body: CommandBody::Approval(Approval {
            plan_id: PlanId(1),
            plan_hash: hash,
            operator: "dr-raw".into(),
            expires_at_us: ambulance_now_us + 5_000_000,
        }),
    });
    raw.send(&approval).await;
    assert_eq!(raw.wait_for(answer(2)).await, Ok(()));
    let first = tokio::time::timeout(DEADLINE, exec.recv())
        .await
        .expect("in time")
        .expect("exec");
    assert!(
        matches!(first, ExecRequest::RunPlan(ref p) if p.hash == hash),
        "{first:?}"
    );

    // The very same frame again: refused.
    raw.send(&approval).await;
    assert_eq!(
        raw.wait_for(answer(2)).await,
        Err(NackReason::StaleSequence { last_accepted: 2 })
    );
    // Another session's nonce: refused.
    raw.send(&Message::Command(Command {
        nonce: SessionNonce([0xee; 16]),
        seq: 3,
        body: CommandBody::EStop(teleecho_protocol::EStop {
            reason: "forged".into(),
        }),
    }))
    .await;
    assert_eq!(raw.wait_for(answer(3)).await, Err(NackReason::ForeignNonce));
    // A valid abort goes through, and it is the very next thing execution sees.
    raw.send(&Message::Command(Command {
        nonce,
        seq: 3,
        body: CommandBody::Abort(teleecho_protocol::Abort { plan_id: None }),
    }))
    .await;
    assert_eq!(raw.wait_for(answer(3)).await, Ok(()));
    let next = tokio::time::timeout(DEADLINE, exec.recv())
        .await
        .expect("in time")
        .expect("exec");
    assert_eq!(
        next,
        ExecRequest::Abort,
        "the replay and the forgery never reached execution"
    );
    fleet.agent.shutdown().await;
}

#[tokio::test]
async fn the_ambulance_detects_a_silent_console_within_twice_the_timeout() {
    let fleet = TestFleet::start(SlaveConfig::default()).await;
    let mut raw = RawConsole::connect(
        fleet.agent.local_addr(),
        &fleet.ca.cert_der(),
        fleet.identity(Role::Console, "console-mute"),
        Role::Console,
    )
    .await;
    // The raw console never sends a heartbeat; the ambulance's clock started before the ack.
    let since_ack = clock::now();
    raw.wait_for(|m| match m {
        Message::Fault(f) if f.code == teleecho_protocol::FaultCode::LinkLost => Some(()),
        _ => None,
    })
    .await;
    let detected = since_ack.elapsed();
    assert!(detected < Duration::from_millis(400), "took {detected:?}");
    assert!(
        detected > Duration::from_millis(150),
        "too early: {detected:?}"
    );
    fleet.agent.shutdown().await;
}

#[tokio::test]
async fn the_console_detects_a_hung_ambulance_within_twice_the_timeout() {
    let silent = SilentAmbulance::start();
    let identity = issue(&silent.ca, Role::Console, "console-test");
    let options = teleecho_console::ConsoleOptions {
        remote: silent.addr,
        ambulance: teleecho_tests::quic::AMBULANCE.into(),
        ca: silent.ca.cert_der(),
        identity: Some(identity),
        session: MasterConfig::default(),
        link: teleecho_link::LinkSettings::default(),
        connect_timeout: Duration::from_secs(5),
    };
    let mut console = tokio::time::timeout(DEADLINE, Console::connect(options))
        .await
        .expect("in time")
        .expect("connected");
    let since_ack = clock::now();
    let silent_for = console
        .wait_for("peer loss", DEADLINE, |e| match e {
            MasterEvent::PeerLost { silent_for } => Some(silent_for),
            _ => None,
        })
        .await
        .expect("detected");
    let detected = since_ack.elapsed();
    assert!(silent_for >= Duration::from_millis(200));
    assert!(detected < Duration::from_millis(400), "took {detected:?}");
}

#[tokio::test]
async fn a_version_mismatch_is_refused_with_advice() {
    let fleet = TestFleet::start(SlaveConfig::default()).await;
    let identity = fleet.identity(Role::Console, "console-future");
    let session = MasterConfig {
        protocol_version: 99,
        ..MasterConfig::default()
    };
    let error = expect_refused(fleet.console(Some(identity), session)).await;
    let ConsoleError::Rejected(reject) = &error else {
        panic!("{error:?}");
    };
    assert!(matches!(
        reject.reason,
        RejectReason::VersionMismatch { console: 99, .. }
    ));
    assert!(
        error.to_string().contains("update the older side"),
        "{error}"
    );
}

#[tokio::test]
async fn a_second_console_is_refused_while_one_commands() {
    let fleet = TestFleet::start(SlaveConfig::default()).await;
    let first = connect(&fleet, Role::Console).await.expect("first console");
    let second = fleet.identity(Role::Console, "console-second");
    let error = expect_refused(fleet.console(Some(second), MasterConfig::default())).await;
    assert!(
        matches!(&error, ConsoleError::Rejected(r) if matches!(r.reason, RejectReason::Busy { .. })),
        "{error:?}"
    );
    first.close().await;
    fleet.agent.shutdown().await;
}

#[tokio::test]
async fn hostile_bytes_close_only_that_connection() {
    let fleet = TestFleet::start(SlaveConfig::default()).await;
    let mut raw = RawConsole::connect(
        fleet.agent.local_addr(),
        &fleet.ca.cert_der(),
        fleet.identity(Role::Observer, "observer-hostile"),
        Role::Observer,
    )
    .await;
    raw.send_raw(b"TE\x01\x00\x05\x00\x00\x00\xff\xff\xff\xff\xff")
        .await;
    // The stream ends, then the connection closes with a protocol-violation code.
    while raw.next().await.is_some() {}
    let reason = tokio::time::timeout(DEADLINE, raw.connection.closed())
        .await
        .expect("closed");
    match reason {
        quinn::ConnectionError::ApplicationClosed(close) => {
            assert_eq!(
                u64::from(close.error_code),
                u64::from(CloseCode::ProtocolViolation.code())
            );
        }
        other => panic!("{other:?}"),
    }
    // The agent still serves others.
    let console = connect(&fleet, Role::Console).await.expect("still serving");
    console.close().await;
    fleet.agent.shutdown().await;
}
