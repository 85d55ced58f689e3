//! The core task: the one task that owns the [`SlaveCore`], feeds it the connections'
//! messages, the robot loop's reports and the clock, and carries out what it queues
//! (messages to sessions, requests to the robot loop). It never awaits a send: a console
//! that cannot keep up is disconnected, the core is not slowed.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Duration;

use quinn::{Connection, Endpoint, VarInt};
use teleecho_link::clock;
use teleecho_protocol::{CloseCode, Message, RobotState, WrenchSample};
use teleecho_robot_model::Arm;
use teleecho_slave_core::robot::pose::pose_from_isometry;
use teleecho_slave_core::robot::surface::SurfaceView;
use teleecho_slave_core::robot::{RobotLimits, RobotView};
use teleecho_slave_core::{ExecRequest, Outgoing, SessionId, SlaveCore};
use tokio::sync::{broadcast, mpsc, watch};
use tracing::{info, warn};

use crate::cloud_stream::CloudStream;
use crate::connection::{self, CoreInput, WriterCommand};
use crate::data_plane::PublisherTask;
use crate::robot_loop::{FromRobot, RobotLoop, ToRobot};

/// How often the arm's state goes out on the control link.
const ROBOT_STATE_PERIOD: Duration = Duration::from_millis(100);
/// How often the robot loop's watchdog is fed while the console in command is heard.
const LINK_PULSE_PERIOD: Duration = Duration::from_millis(20);

/// The core task's side of the robot loop.
pub(crate) struct RobotSide {
    pub(crate) robot_loop: RobotLoop,
    pub(crate) from_robot: mpsc::Receiver<FromRobot>,
    pub(crate) snapshots: mpsc::Receiver<FromRobot>,
    /// The arm as the robot loop moves it (with the loop's joint margin).
    pub(crate) arm: Arm,
    pub(crate) limits: RobotLimits,
    /// The patient surface the loop checks against, if the hardware knows one.
    pub(crate) surface: Option<Arc<SurfaceView>>,
    pub(crate) latest: Option<FromRobot>,
    /// The point-cloud stream, stopped with the agent.
    pub(crate) cloud_stream: Option<CloudStream>,
}

impl RobotSide {
    /// Takes in one report from the loop.
    fn on_report(&mut self, core: &mut SlaveCore, report: FromRobot) {
        match &report {
            FromRobot::Event(event) => {
                info!(?event, "robot loop");
                core.on_controller_event(clock::now(), event);
            }
            FromRobot::Snapshot { arm, .. } => {
                core.set_robot_view(RobotView {
                    arm: self.arm,
                    limits: self.limits.clone(),
                    sample: arm.clone(),
                    surface: self.surface.clone(),
                });
                self.latest = Some(report);
            }
        }
    }

    /// The latest robot state and wrench as control-link messages.
    fn telemetry(&self, measured_at_us: u64) -> Option<(RobotState, WrenchSample)> {
        let Some(FromRobot::Snapshot {
            status,
            arm,
            wrench,
        }) = &self.latest
        else {
            return None;
        };
        let state = RobotState {
            measured_at_us,
            mode: status.mode,
            robot_base_from_probe_tip: pose_from_isometry(&arm.robot_base_from_probe_tip),
            joint_positions_rad: arm.joint_positions_rad,
            joint_velocities_rad_per_s: arm.joint_velocities_rad_per_s,
            active_plan: status.active_plan,
        };
        let finite = |v: &nalgebra::Vector3<f64>| -> [f64; 3] {
            [v.x, v.y, v.z].map(|c| if c.is_finite() { c } else { 0.0 })
        };
        let sample = WrenchSample {
            measured_at_us,
            force_n: finite(&wrench.force_n),
            torque_n_m: finite(&wrench.torque_n_m),
        };
        Some((state, sample))
    }
}

pub(crate) async fn accept_loop(
    endpoint: Endpoint,
    inputs: mpsc::Sender<CoreInput>,
    handshake: Duration,
) {
    let mut next_id = 1u64;
    while let Some(incoming) = endpoint.accept().await {
        let id = SessionId(next_id);
        next_id += 1;
        tokio::spawn(connection::serve(incoming, id, inputs.clone(), handshake));
    }
}

struct Peer {
    connection: Connection,
    writer: mpsc::Sender<WriterCommand>,
}

pub(crate) async fn run_core(
    mut core: SlaveCore,
    endpoint: Endpoint,
    mut inputs: mpsc::Receiver<CoreInput>,
    exec: broadcast::Sender<ExecRequest>,
    mut shutdown: watch::Receiver<bool>,
    mut robot: RobotSide,
    publisher: Option<PublisherTask>,
) {
    let mut peers: BTreeMap<SessionId, Peer> = BTreeMap::new();
    let mut robot_state = tokio::time::interval(ROBOT_STATE_PERIOD);
    let mut pulse = tokio::time::interval(LINK_PULSE_PERIOD);
    loop {
        let deadline = tokio::time::Instant::from_std(core.poll_timeout());
        tokio::select! {
            input = inputs.recv() => {
                let now = clock::now();
                match input {
                    Some(CoreInput::Opened { id, peer, nonce, connection, writer }) => {
                        core.open_session(now, id, peer, nonce);
                        peers.insert(id, Peer { connection, writer });
                    }
                    Some(CoreInput::Message { id, message }) => core.handle_message(now, id, message),
                    Some(CoreInput::Undecodable { id, error }) => core.handle_decode_error(now, id, &error),
                    Some(CoreInput::Closed { id }) => {
                        core.session_closed(now, id);
                        peers.remove(&id);
                    }
                    None => break,
                }
            }
            Some(snapshot) = robot.snapshots.recv() => robot.on_report(&mut core, snapshot),
            report = robot.from_robot.recv() => match report {
                Some(report) => robot.on_report(&mut core, report),
                None => {
                    warn!("the robot loop stopped");
                    break;
                }
            },
            () = tokio::time::sleep_until(deadline) => core.handle_timeout(clock::now()),
            _ = robot_state.tick() => {
                let at_us = core.link_time_us(clock::now());
                if let Some((state, wrench)) = robot.telemetry(at_us) {
                    core.broadcast(&Message::RobotState(state));
                    core.broadcast(&Message::WrenchSample(wrench));
                }
            }
            _ = pulse.tick() => {
                if core.commander_alive() {
                    robot.robot_loop.link_alive(clock::now());
                }
            }
            _ = shutdown.changed() => break,
        }
        flush(&mut core, &mut peers, &exec, &robot.robot_loop);
    }
    for (_, peer) in peers {
        peer.connection.close(
            VarInt::from_u32(CloseCode::Shutdown.code()),
            b"agent shutting down",
        );
    }
    endpoint.close(
        VarInt::from_u32(CloseCode::Shutdown.code()),
        b"agent shutting down",
    );
    robot.robot_loop.shutdown();
    if let Some(stream) = robot.cloud_stream.take()
        && tokio::task::spawn_blocking(move || stream.stop())
            .await
            .is_err()
    {
        warn!("the point-cloud stream did not stop cleanly");
    }
    if let Some(publisher) = publisher
        && let Err(e) = publisher.close().await
    {
        warn!(error = %e, "closing the data plane");
    }
    endpoint.wait_idle().await;
}

/// Carries out everything the core queued. Never awaits: a full writer queue closes that
/// connection instead of stalling the core.
fn flush(
    core: &mut SlaveCore,
    peers: &mut BTreeMap<SessionId, Peer>,
    exec: &broadcast::Sender<ExecRequest>,
    robot_loop: &RobotLoop,
) {
    while let Some(out) = core.poll_outgoing() {
        match out {
            Outgoing::Send { session, message } => {
                let Some(peer) = peers.get(&session) else {
                    continue;
                };
                if peer.writer.try_send(WriterCommand::Send(message)).is_err() {
                    warn!(session = session.0, "console cannot keep up; closing");
                    peer.connection.close(
                        VarInt::from_u32(CloseCode::Overloaded.code()),
                        b"send queue full",
                    );
                }
            }
            Outgoing::Close {
                session,
                code,
                reason,
            } => {
                if let Some(peer) = peers.get(&session) {
                    let command = WriterCommand::Close {
                        code,
                        reason: Arc::from(reason.as_str()),
                    };
                    if peer.writer.try_send(command).is_err() {
                        peer.connection
                            .close(VarInt::from_u32(code.code()), reason.as_bytes());
                    }
                }
            }
        }
    }
    while let Some(request) = core.poll_exec() {
        match &request {
            ExecRequest::RunPlan(approved) => info!(
                plan = %approved.plan.plan_id,
                hash = %approved.hash,
                operator = %approved.operator,
                console = %approved.console,
                "approved plan to the robot loop"
            ),
            other => info!(request = ?other, "to the robot loop"),
        }
        // The robot loop gets its own bounded queue; monitors and tests may tap a copy.
        if !robot_loop.send(ToRobot::Exec(request.clone())) {
            core.exec_undelivered();
        }
        let _ = exec.send(request);
    }
}
