//! [`Agent`]: binds the endpoint, accepts connections, runs the core task.

use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use quinn::{Connection, Endpoint, VarInt};
use rustls::pki_types::CertificateDer;
use teleecho_link::{Identity, LinkSettings, clock, server_config};
use teleecho_protocol::{CloseCode, Message};
use teleecho_protocol::{RobotState, WrenchSample};
use teleecho_slave_core::robot::pose::pose_from_isometry;
use teleecho_slave_core::robot::{Controller, ControllerConfig, RobotView};
use teleecho_slave_core::{ExecRequest, Outgoing, SessionId, SlaveConfig, SlaveCore};
use teleecho_slave_sim::world::{World, WorldOptions};
use tokio::sync::{broadcast, mpsc, watch};
use tokio::task::JoinHandle;
use tracing::{info, warn};

use crate::cloud_stream::{CloudStream, ZenohCloudSink, serve_registration};
use crate::connection::{self, CoreInput, WriterCommand};
use crate::data_plane::{DataPlane, DataPlaneOptions, PublisherTask};
use crate::robot_loop::{FromRobot, OUTBOX, RobotLoop, Telemetry, ToRobot};
use crate::sim_cameras::sim_perception;

/// Inputs queued from all connections to the core task.
const CORE_QUEUE: usize = 1024;
/// How often the arm's state goes out on the control link.
const ROBOT_STATE_PERIOD: Duration = Duration::from_millis(100);
/// How often the robot loop's watchdog is fed while the console in command is heard.
const LINK_PULSE_PERIOD: Duration = Duration::from_millis(20);
/// Telemetry samples queued towards zenoh before new ones are dropped.
const TELEMETRY_QUEUE: usize = 512;

/// Everything the agent needs to start.
pub struct AgentOptions {
    /// UDP address to listen on.
    pub listen: SocketAddr,
    /// The fleet CA every console certificate must chain to.
    pub ca: CertificateDer<'static>,
    /// This ambulance's identity.
    pub identity: Identity,
    /// The core's settings.
    pub core: SlaveConfig,
    /// QUIC transport settings.
    pub link: LinkSettings,
    /// The robot loop's controller settings (limits, gains).
    pub controller: ControllerConfig,
    /// The simulated ambulance (patient, arm).
    pub world: WorldOptions,
    /// The zenoh data plane, if telemetry should go out on it.
    pub data_plane: Option<DataPlaneOptions>,
    /// The simulated cameras' point-cloud stream, published on the data plane (ignored
    /// without one).
    pub cloud: Option<crate::sim_cameras::CloudOptions>,
}

/// A running agent.
pub struct AgentHandle {
    local_addr: SocketAddr,
    loop_stats: Arc<crate::loop_stats::LoopStats>,
    exec: broadcast::Sender<ExecRequest>,
    shutdown: watch::Sender<bool>,
    task: JoinHandle<()>,
}

impl AgentHandle {
    /// The address actually bound (useful with port 0).
    pub fn local_addr(&self) -> SocketAddr {
        self.local_addr
    }

    /// The robot loop's timing statistics (tick lateness, work time, missed deadlines).
    pub fn loop_stats(&self) -> Arc<crate::loop_stats::LoopStats> {
        Arc::clone(&self.loop_stats)
    }

    /// Every request the core hands to the robot loop from now on (for monitoring and tests).
    pub fn subscribe_exec(&self) -> broadcast::Receiver<ExecRequest> {
        self.exec.subscribe()
    }

    /// Closes every session with `Shutdown` and stops the agent.
    pub async fn shutdown(self) {
        let _ = self.shutdown.send(true);
        if let Err(e) = self.task.await {
            warn!(error = %e, "agent task ended abnormally");
        }
    }
}

/// The ambulance agent.
pub struct Agent;

impl Agent {
    /// Binds the endpoint, builds the simulated ambulance, starts the robot loop thread
    /// and (if configured) the zenoh data plane, and starts serving. Must be called inside
    /// a tokio runtime.
    pub async fn spawn(options: AgentOptions) -> anyhow::Result<AgentHandle> {
        let config = server_config(&options.ca, options.identity, &options.link)?;
        let endpoint = Endpoint::server(config, options.listen)?;
        let local_addr = endpoint.local_addr()?;
        info!(%local_addr, ambulance = %options.core.ambulance_id, "control link listening");
        let (exec, _) = broadcast::channel(256);
        let (shutdown, shutdown_rx) = watch::channel(false);
        let (inputs_tx, inputs_rx) = mpsc::channel(CORE_QUEUE);
        let handshake_timeout = options.core.handshake_timeout;
        let epoch = clock::now();
        let core = SlaveCore::new(options.core, epoch);
        let World {
            robot,
            view,
            patient,
        } = World::build(&options.world)?;
        let (telemetry, publisher, cloud_sink) = match options.data_plane {
            Some(data_plane) => {
                let plane = DataPlane::open(data_plane).await?;
                info!(keys = ?plane.keys(), "zenoh data plane open");
                let cloud_sink = match &options.cloud {
                    Some(_) => Some((
                        ZenohCloudSink::declare(plane.session(), plane.keys().cloud.clone())?,
                        plane.session().clone(),
                        plane.keys().registration.clone(),
                    )),
                    None => None,
                };
                let (feed, task) = plane.spawn_publisher(TELEMETRY_QUEUE);
                (Some(Telemetry { feed }), Some(task), cloud_sink)
            }
            None => (None, None, None),
        };
        let (cloud_stream, camera_world) = match (cloud_sink, &options.cloud) {
            (Some((sink, session, registration_key)), Some(cloud)) => {
                let (perception, camera_world) = sim_perception(
                    patient,
                    *robot.arm(),
                    robot.bed_from_robot_base(),
                    robot.arm_sample().joint_positions_rad,
                    cloud,
                    epoch,
                )?;
                let stream = CloudStream::spawn(perception, Box::new(sink))?;
                serve_registration(&session, registration_key, stream.registration()).await?;
                (Some(stream), Some(camera_world))
            }
            _ => (None, None),
        };
        let view = Arc::new(view);
        let arm = *robot.arm();
        let controller_arm = teleecho_slave_core::robot::kinematics::Arm {
            joint_margin_rad: options.controller.limits.joint_margin_rad,
            ..arm
        };
        let limits = options.controller.limits.clone();
        let mut controller = Controller::new(options.controller, controller_arm);
        controller.set_surface(Arc::clone(&view));
        let (events_tx, from_robot) = mpsc::channel(OUTBOX);
        let (snapshots_tx, snapshots) = mpsc::channel(1);
        let robot_loop = RobotLoop::spawn(
            Box::new(crate::sim_driver::RealTimeSim::new(robot, camera_world)),
            controller,
            events_tx,
            snapshots_tx,
            telemetry,
            epoch,
        )?;
        let loop_stats = robot_loop.stats();
        let robot = RobotSide {
            robot_loop,
            from_robot,
            snapshots,
            arm: controller_arm,
            limits,
            view,
            latest: None,
            cloud_stream,
        };
        tokio::spawn(accept_loop(endpoint.clone(), inputs_tx, handshake_timeout));
        let task = tokio::spawn(run_core(
            core,
            endpoint,
            inputs_rx,
            exec.clone(),
            shutdown_rx,
            robot,
            publisher,
        ));
        Ok(AgentHandle {
            local_addr,
            loop_stats,
            exec,
            shutdown,
            task,
        })
    }
}

/// The core task's side of the robot loop.
struct RobotSide {
    robot_loop: RobotLoop,
    from_robot: mpsc::Receiver<FromRobot>,
    snapshots: mpsc::Receiver<FromRobot>,
    arm: teleecho_slave_core::robot::kinematics::Arm,
    limits: teleecho_slave_core::robot::RobotLimits,
    view: Arc<teleecho_slave_core::robot::surface::SurfaceView>,
    latest: Option<FromRobot>,
    /// The point-cloud stream, stopped with the agent.
    cloud_stream: Option<CloudStream>,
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
                    surface: Some(Arc::clone(&self.view)),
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

async fn accept_loop(endpoint: Endpoint, inputs: mpsc::Sender<CoreInput>, handshake: Duration) {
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

async fn run_core(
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
