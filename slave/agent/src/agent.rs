//! [`Agent`]: binds the endpoint, accepts connections, runs the core task.

use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use quinn::{Connection, Endpoint, VarInt};
use rustls::pki_types::CertificateDer;
use teleecho_link::{Identity, LinkSettings, clock, server_config};
use teleecho_protocol::{CloseCode, Message};
use teleecho_slave_core::{ExecRequest, Outgoing, SessionId, SlaveConfig, SlaveCore};
use teleecho_slave_sim::SimArm;
use tokio::sync::{broadcast, mpsc, watch};
use tokio::task::JoinHandle;
use tracing::{info, warn};

use crate::connection::{self, CoreInput, WriterCommand};

/// Messages queued per connection before it counts as too slow and is closed.
pub(crate) const WRITER_QUEUE_LEN: usize = 256;
/// Inputs queued from all connections to the core task.
const CORE_QUEUE: usize = 1024;
/// How often the arm's state goes out on the control link.
const ROBOT_STATE_PERIOD: Duration = Duration::from_millis(100);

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
}

/// A running agent.
pub struct AgentHandle {
    local_addr: SocketAddr,
    exec: broadcast::Sender<ExecRequest>,
    shutdown: watch::Sender<bool>,
    task: JoinHandle<()>,
}

impl AgentHandle {
    /// The address actually bound (useful with port 0).
    pub fn local_addr(&self) -> SocketAddr {
        self.local_addr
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
    /// Binds the endpoint and starts serving. Must be called inside a tokio runtime.
    pub fn spawn(options: AgentOptions) -> anyhow::Result<AgentHandle> {
        let config = server_config(&options.ca, options.identity, &options.link)?;
        let endpoint = Endpoint::server(config, options.listen)?;
        let local_addr = endpoint.local_addr()?;
        info!(%local_addr, ambulance = %options.core.ambulance_id, "control link listening");
        let (exec, _) = broadcast::channel(256);
        let (shutdown, shutdown_rx) = watch::channel(false);
        let (inputs_tx, inputs_rx) = mpsc::channel(CORE_QUEUE);
        let handshake_timeout = options.core.handshake_timeout;
        let core = SlaveCore::new(options.core, clock::now());
        tokio::spawn(accept_loop(endpoint.clone(), inputs_tx, handshake_timeout));
        let task = tokio::spawn(run_core(
            core,
            endpoint,
            inputs_rx,
            exec.clone(),
            shutdown_rx,
        ));
        Ok(AgentHandle {
            local_addr,
            exec,
            shutdown,
            task,
        })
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
) {
    let arm = SimArm::new();
    let mut peers: BTreeMap<SessionId, Peer> = BTreeMap::new();
    let mut robot_state = tokio::time::interval(ROBOT_STATE_PERIOD);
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
            () = tokio::time::sleep_until(deadline) => core.handle_timeout(clock::now()),
            _ = robot_state.tick() => {
                let now = clock::now();
                let supervisor = core.supervisor();
                let state = arm.state(core.link_time_us(now), supervisor.mode(), supervisor.active_plan());
                core.broadcast(&Message::RobotState(state));
            }
            _ = shutdown.changed() => break,
        }
        flush(&mut core, &mut peers, &exec);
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
    endpoint.wait_idle().await;
}

/// Carries out everything the core queued. Never awaits: a full writer queue closes that
/// connection instead of stalling the core.
fn flush(
    core: &mut SlaveCore,
    peers: &mut BTreeMap<SessionId, Peer>,
    exec: &broadcast::Sender<ExecRequest>,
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
        // No receiver is fine: the robot loop (robot-loop issue) and monitors subscribe.
        let _ = exec.send(request);
    }
}
