//! `teleecho-master bench link`: command round trip over loopback QUIC, and codec
//! throughput. Prints medians (this machine is shared and noisy).

use std::io::Write;
use std::time::{Duration, Instant};

use teleecho_link::{LinkSettings, clock};
use teleecho_master_core::{MasterConfig, MasterEvent};
use teleecho_protocol::{
    CommandBody, Heartbeat, HeartbeatEcho, Message, ModeRequest, Plan, PlanId, Pose, RequestedMode,
    RobotMode, RobotState, Waypoint, decode_frame, encode_frame,
};
use teleecho_slave_core::SlaveConfig;

use crate::console::Console;
use crate::loopback;

/// Round trips of a harmless command (hold) through the real agent, over loopback QUIC.
pub async fn link(iterations: usize, out: &mut impl Write) -> anyhow::Result<()> {
    let lb = loopback::start(
        SlaveConfig::default(),
        MasterConfig::default(),
        LinkSettings::default(),
    )?;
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
    samples.sort();
    writeln!(
        out,
        "link: connect+handshake {:.2} ms; command round trip over {iterations} commands: \
         median {:.3} ms, p90 {:.3} ms, p99 {:.3} ms, min {:.3} ms",
        ms(handshake),
        ms(percentile(&samples, 0.5)),
        ms(percentile(&samples, 0.9)),
        ms(percentile(&samples, 0.99)),
        ms(percentile(&samples, 0.0)),
    )?;
    codec(out)?;
    Ok(())
}

/// Encode and decode throughput for typical messages.
pub fn codec(out: &mut impl Write) -> anyhow::Result<()> {
    writeln!(
        out,
        "codec (median of 7 runs): {:<22} {:>7} {:>12} {:>11} {:>12} {:>11}",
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
        let (e, d) = (median(&mut encode), median(&mut decode));
        let bytes = frame.len() as f64;
        writeln!(
            out,
            "codec                      {name:<22} {:>7} {:>12.0} {:>11.1} {:>12.0} {:>11.1}",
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

fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    values.get(values.len() / 2).copied().unwrap_or(f64::NAN)
}

fn percentile(sorted: &[Duration], q: f64) -> Duration {
    let index = ((sorted.len().saturating_sub(1)) as f64 * q).round() as usize;
    sorted.get(index).copied().unwrap_or_default()
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}
