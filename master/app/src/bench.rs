//! `teleecho-master bench link`: command round trip over loopback QUIC, and codec
//! throughput. Prints medians (this machine is shared and noisy).

use std::io::Write;
use std::time::{Duration, Instant};
use teleecho_geometry::stats::{quantile, quantile_of_sorted};

use quinn::Endpoint;
use teleecho_link::{
    CertificateAuthority, IdentityRequest, LinkSettings, client_config, clock, server_config,
};
use teleecho_master_core::{MasterConfig, MasterEvent};
use teleecho_protocol::{
    CommandBody, Heartbeat, HeartbeatEcho, Message, ModeRequest, Plan, PlanId, Pose, RequestedMode,
    RobotMode, RobotState, Role, Waypoint, decode_frame, encode_frame,
};
use teleecho_slave_core::SlaveConfig;

use teleecho_console::Console;

use crate::loopback;

/// Round trips of a harmless command (hold) through the real agent, over loopback QUIC.
pub async fn link(iterations: usize, out: &mut impl Write) -> anyhow::Result<()> {
    let setup = loopback::SimSetup::from_request(&teleecho_console::local::LoopbackRequest {
        zenoh_listen: None,
        ..teleecho_console::local::LoopbackRequest::new(String::new())
    })?;
    let lb = loopback::start(
        SlaveConfig::default(),
        MasterConfig::default(),
        LinkSettings::default(),
        setup,
    )
    .await?;
    let connect_start = clock::now();
    let mut console = Console::connect(lb.console).await?;
    let handshake = connect_start.elapsed();
    let mut samples = Vec::with_capacity(iterations);
    for _ in 0..iterations {
        let sent = clock::now();
        let seq = console.act(|session, _| {
            session.command(CommandBody::ModeRequest(ModeRequest {
                mode: RequestedMode::Hold,
            }))
        })?;
        console
            .wait_for("the command's ack", Duration::from_secs(5), |event| {
                matches!(event, MasterEvent::Acked { seq: s, .. } if s == seq).then_some(())
            })
            .await?;
        samples.push(sent.elapsed());
    }
    console.close().await;
    lb.agent.shutdown().await;
    let command_len = encode_frame(&Message::Command(teleecho_protocol::Command {
        nonce: teleecho_protocol::SessionNonce([0; 16]),
        seq: 1,
        body: CommandBody::ModeRequest(ModeRequest {
            mode: RequestedMode::Hold,
        }),
    }))?
    .len();
    let mut baseline = raw_echo(iterations, command_len).await?;
    samples.sort();
    baseline.sort();
    writeln!(
        out,
        "link: connect + TLS + hello handshake {:.2} ms",
        ms(handshake)
    )?;
    summary(
        out,
        "command round trip (ModeRequest -> Ack through the agent)",
        &samples,
    )?;
    summary(
        out,
        &format!("baseline: raw QUIC echo of {command_len} bytes, same TLS"),
        &baseline,
    )?;
    writeln!(
        out,
        "  command / baseline median: {:.2}x",
        ms(percentile(&samples, 0.5)) / ms(percentile(&baseline, 0.5))
    )?;
    codec(out)?;
    Ok(())
}

fn summary(out: &mut impl Write, what: &str, sorted: &[Duration]) -> std::io::Result<()> {
    writeln!(
        out,
        "{what}, {} samples: median {:.3} ms, p90 {:.3} ms, p99 {:.3} ms, min {:.3} ms",
        sorted.len(),
        ms(percentile(sorted, 0.5)),
        ms(percentile(sorted, 0.9)),
        ms(percentile(sorted, 0.99)),
        ms(percentile(sorted, 0.0)),
    )
}

/// The floor under the command round trip: the same QUIC and TLS set-up echoing
/// `len` bytes, with no cores, tasks or codec in the way.
async fn raw_echo(iterations: usize, len: usize) -> anyhow::Result<Vec<Duration>> {
    let ca = CertificateAuthority::generate("bench", 1)?;
    let server_identity = ca.issue(&IdentityRequest::valid_for_days(
        Role::Ambulance,
        "bench-echo",
        1,
    ))?;
    let client_identity = ca.issue(&IdentityRequest::valid_for_days(Role::Console, "bench", 1))?;
    let settings = LinkSettings::default();
    let server = Endpoint::server(
        server_config(&ca.cert_der(), server_identity.identity(), &settings)?,
        "127.0.0.1:0".parse()?,
    )?;
    let addr = server.local_addr()?;
    let echo = tokio::spawn(async move {
        let Some(incoming) = server.accept().await else {
            return;
        };
        let Ok(connection) = incoming.await else {
            return;
        };
        let Ok((mut send, mut recv)) = connection.accept_bi().await else {
            return;
        };
        let mut buffer = vec![0u8; len];
        while recv.read_exact(&mut buffer).await.is_ok() {
            if send.write_all(&buffer).await.is_err() {
                return;
            }
        }
    });
    let mut client = Endpoint::client("127.0.0.1:0".parse()?)?;
    client.set_default_client_config(client_config(
        &ca.cert_der(),
        Some(client_identity.identity()),
        &settings,
    )?);
    let connection = client.connect(addr, "bench-echo")?.await?;
    let (mut send, mut recv) = connection.open_bi().await?;
    let message = vec![7u8; len];
    let mut reply = vec![0u8; len];
    let mut samples = Vec::with_capacity(iterations);
    for _ in 0..iterations {
        let sent = clock::now();
        send.write_all(&message).await?;
        recv.read_exact(&mut reply).await?;
        samples.push(sent.elapsed());
    }
    connection.close(0u32.into(), b"done");
    echo.abort();
    Ok(samples)
}

/// Encode and decode throughput for typical messages.
pub fn codec(out: &mut impl Write) -> anyhow::Result<()> {
    writeln!(out, "codec, median of 7 runs:")?;
    writeln!(
        out,
        "  {:<22} {:>7} {:>10} {:>12} {:>10} {:>12}",
        "message", "bytes", "encode ns", "encode MB/s", "decode ns", "decode MB/s"
    )?;
    for (name, message) in sample_messages() {
        let frame = encode_frame(&message)?;
        let n = (2_000_000 / frame.len()).clamp(200, 200_000);
        let mut encode = Vec::new();
        let mut decode = Vec::new();
        for _ in 0..7 {
            let t = clock::now();
            for _ in 0..n {
                std::hint::black_box(encode_frame(std::hint::black_box(&message))?);
            }
            encode.push(per_item(t, n));
            let t = clock::now();
            for _ in 0..n {
                std::hint::black_box(decode_frame(std::hint::black_box(&frame))?);
            }
            decode.push(per_item(t, n));
        }
        let (e, d) = (
            quantile(&encode, 0.5).unwrap_or(f64::NAN),
            quantile(&decode, 0.5).unwrap_or(f64::NAN),
        );
        let bytes = frame.len() as f64;
        writeln!(
            out,
            "  {name:<22} {:>7} {:>10.0} {:>12.1} {:>10.0} {:>12.1}",
            frame.len(),
            e,
            bytes / e * 1e3,
            d,
            bytes / d * 1e3,
        )?;
    }
    Ok(())
}

fn sample_messages() -> Vec<(&'static str, Message)> {
    let pose = Pose {
        translation_m: [0.512, -0.031, 0.284],
        rotation_xyzw: [0.9238795, 0.0, 0.3826834, 0.0],
    };
    let plan = |n: usize| Plan {
        plan_id: PlanId(7),
        label: "FAST RUQ".into(),
        waypoints: (0..n)
            .map(|i| Waypoint {
                time_from_start_s: i as f64 * 0.01,
                robot_base_from_probe_tip: pose,
            })
            .collect(),
        robot_base_from_goal: pose,
        contact_force_n: 5.0,
        max_speed_m_per_s: 0.1,
        scan: Vec::new(),
        force_band_n: 1.0,
    };
    let command = |body| {
        Message::Command(teleecho_protocol::Command {
            nonce: teleecho_protocol::SessionNonce([7; 16]),
            seq: 1234,
            body,
        })
    };
    vec![
        (
            "heartbeat",
            Message::Heartbeat(Heartbeat {
                seq: 123_456,
                sent_at_us: 1_234_567_890,
                last_seen: Some(HeartbeatEcho {
                    seq: 123_455,
                    sent_at_us: 1_234_500_000,
                    held_us: 12_000,
                }),
            }),
        ),
        (
            "robot_state",
            Message::RobotState(RobotState {
                measured_at_us: 1_234_567_890,
                mode: RobotMode::Contact,
                robot_base_from_probe_tip: pose,
                joint_positions_rad: [0.1, 0.5, -0.2, -1.5, 0.3, 1.0, 0.0],
                joint_velocities_rad_per_s: [0.01; 7],
                active_plan: Some(PlanId(7)),
            }),
        ),
        ("plan_100_waypoints", command(CommandBody::Plan(plan(100)))),
        (
            "plan_5000_waypoints",
            command(CommandBody::Plan(plan(5000))),
        ),
    ]
}

fn per_item(start: Instant, n: usize) -> f64 {
    start.elapsed().as_secs_f64() * 1e9 / n as f64
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// The `q` quantile of durations sorted ascending; zero for none.
fn percentile(sorted: &[Duration], q: f64) -> Duration {
    quantile_of_sorted(sorted, q).unwrap_or_default()
}
