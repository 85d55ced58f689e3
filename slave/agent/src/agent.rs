//! [`Agent`]: binds the endpoint, starts the robot loop over the hardware it is given, the
//! camera pipeline and the data plane, and runs the core task.

use std::net::SocketAddr;
use std::sync::Arc;

use quinn::Endpoint;
use rustls::pki_types::CertificateDer;
use teleecho_dataplane::DataPlaneOptions;
use teleecho_link::{Identity, LinkSettings, server_config};
use teleecho_slave_core::robot::{Controller, ControllerConfig};
use teleecho_slave_core::{ExecRequest, Hardware, MAX_FORCE_CAP_N, SlaveConfig, SlaveCore};
use tokio::sync::{broadcast, mpsc, watch};
use tokio::task::JoinHandle;
use tracing::{info, warn};

use crate::cloud_settings::CloudSettings;
use crate::cloud_stream::{CloudStream, ZenohCloudSink, serve_registration};
use crate::core_task::{RobotSide, accept_loop, run_core};
use crate::data_plane::DataPlane;
use crate::robot_loop::{OUTBOX, RobotLoop, Telemetry};
use crate::uplink::UplinkBudget;

/// Inputs queued from all connections to the core task.
const CORE_QUEUE: usize = 1024;
/// Telemetry samples queued towards zenoh before new ones are dropped.
const TELEMETRY_QUEUE: usize = 512;

/// Everything the agent needs to start, besides its hardware.
pub struct AgentOptions {
    /// UDP address to listen on.
    pub listen: SocketAddr,
    /// The fleet CA every console certificate must chain to.
    pub ca: CertificateDer<'static>,
    /// This ambulance's identity.
    pub identity: Identity,
    /// The core's settings. Its `description` is replaced by the hardware's.
    pub core: SlaveConfig,
    /// QUIC transport settings.
    pub link: LinkSettings,
    /// The robot loop's controller settings (limits, gains).
    pub controller: ControllerConfig,
    /// The zenoh data plane, if telemetry should go out on it.
    pub data_plane: Option<DataPlaneOptions>,
    /// The cameras' point-cloud stream, published on the data plane (ignored without one
    /// or without cameras).
    pub cloud: Option<CloudSettings>,
}

impl std::fmt::Debug for AgentOptions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AgentOptions")
            .field("listen", &self.listen)
            .field("core", &self.core)
            .finish_non_exhaustive()
    }
}

/// A running agent.
pub struct AgentHandle {
    local_addr: SocketAddr,
    loop_stats: Arc<crate::loop_stats::LoopStats>,
    uplink_budget: Option<UplinkBudget>,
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

    /// The uplink budget's handle, to change the budget at run time and read its state
    /// (`None` without a cloud stream or with fixed cloud settings).
    pub fn uplink_budget(&self) -> Option<UplinkBudget> {
        self.uplink_budget.clone()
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
    /// Binds the endpoint, starts the robot loop thread over `hardware`, the camera
    /// pipeline and (if configured) the zenoh data plane, and starts serving. Consoles
    /// receive the hardware's arm, probe and mount in their `HelloAck`, with the joint
    /// margin and force cap this agent enforces. Must be called inside a tokio runtime.
    pub async fn spawn(options: AgentOptions, hardware: Hardware) -> anyhow::Result<AgentHandle> {
        let Hardware {
            robot,
            model,
            patient_surface,
            cameras,
            epoch,
        } = hardware;
        let config = server_config(&options.ca, options.identity, &options.link)?;
        let endpoint = Endpoint::server(config, options.listen)?;
        let local_addr = endpoint.local_addr()?;
        info!(%local_addr, ambulance = %options.core.ambulance_id, "control link listening");
        let (exec, _) = broadcast::channel(256);
        let (shutdown, shutdown_rx) = watch::channel(false);
        let (inputs_tx, inputs_rx) = mpsc::channel(CORE_QUEUE);
        let handshake_timeout = options.core.handshake_timeout;
        let limits = options.controller.limits.clone();
        // The arm as the loop moves it, and as consoles must plan for it: the loop's joint
        // margin and the envelope's force cap.
        let arm = model.arm.with_joint_margin(limits.joint_margin_rad);
        let described = teleecho_robot_model::RobotModel {
            arm,
            force_cap_n: options.core.envelope.force_cap_n.min(MAX_FORCE_CAP_N),
            ..model.clone()
        };
        let core = SlaveCore::new(
            SlaveConfig {
                description: described.describe(),
                ..options.core
            },
            epoch,
        );
        let (telemetry, publisher, cloud_sink) = match options.data_plane {
            Some(data_plane) => {
                let plane = DataPlane::open(data_plane).await?;
                info!(keys = ?plane.keys(), "zenoh data plane open");
                let cloud_sink = match (&options.cloud, &cameras) {
                    (Some(_), Some(_)) => Some((
                        ZenohCloudSink::declare(plane.session(), plane.keys().cloud.clone())?,
                        plane.session().clone(),
                        plane.keys().registration.clone(),
                    )),
                    _ => None,
                };
                let (feed, task) = plane.spawn_publisher(TELEMETRY_QUEUE);
                (Some(Telemetry { feed }), Some(task), cloud_sink)
            }
            None => (None, None, None),
        };
        let mut uplink_budget = None;
        let cloud_stream = match (cloud_sink, &options.cloud, cameras) {
            (Some((sink, session, registration_key)), Some(settings), Some(rig)) => {
                let perception = settings.perception(rig, &model.bed_from_robot_base, epoch)?;
                let telemetry_bytes = telemetry.as_ref().map(|t| t.feed.published_bytes());
                let governor =
                    match settings.governor(telemetry_bytes, perception.seconds_since_epoch())? {
                        Some((handle, governor)) => {
                            info!(
                                budget_mbit_per_s = handle.bit_per_s() / 1e6,
                                "uplink budget"
                            );
                            uplink_budget = Some(handle);
                            Some(governor)
                        }
                        None => None,
                    };
                let stream = CloudStream::spawn(perception, Box::new(sink), governor)?;
                serve_registration(&session, registration_key, stream.registration()).await?;
                Some(stream)
            }
            _ => None,
        };
        let surface = patient_surface.map(Arc::new);
        let mut controller = Controller::new(options.controller, arm);
        if let Some(surface) = &surface {
            controller.set_surface(Arc::clone(surface));
        }
        let (events_tx, from_robot) = mpsc::channel(OUTBOX);
        let (snapshots_tx, snapshots) = mpsc::channel(1);
        let robot_loop =
            RobotLoop::spawn(robot, controller, events_tx, snapshots_tx, telemetry, epoch)?;
        let loop_stats = robot_loop.stats();
        let robot = RobotSide {
            robot_loop,
            from_robot,
            snapshots,
            arm,
            limits,
            surface,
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
            uplink_budget,
            exec,
            shutdown,
            task,
        })
    }
}
