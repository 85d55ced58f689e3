//! Sessions: starting the loopback ambulance, connecting to a remote one (both open the
//! cloud subscriber, then the control session, and take the ambulance's description from
//! its `HelloAck`), and listing the ambulances online.

use std::time::Duration;

use anyhow::Context;
use teleecho_link::{FleetFiles, LinkSettings};
use teleecho_master_core::{MasterConfig, MasterEvent, StreamReport};
use teleecho_protocol::Role;
use teleecho_robot_model::{Arm, RobotModel};
use tokio::sync::watch;

use super::CONNECT_TIMEOUT;
use crate::console::{Console, ConsoleError, ConsoleOptions};
use crate::gui::command::{LoopbackRequest, RemoteRequest};
use crate::local::{LocalAmbulance, LocalStop};
use crate::stream::{CloudSubscriber, ReceivedCloud, StreamEndpoints};

/// How long a liveliness listing waits for ambulances to show up.
const LISTING_WAIT: Duration = Duration::from_secs(3);

/// A connected session.
pub(super) struct Live {
    pub(super) console: Console,
    /// The loopback ambulance, if we started it.
    pub(super) local: Option<LocalStop>,
    /// The zenoh session carrying the cloud.
    pub(super) zenoh: zenoh::Session,
    /// Decoded frames from the cloud task, until the engine takes them.
    pub(super) clouds: Option<Clouds>,
    pub(super) cloud_task: tokio::task::JoinHandle<()>,
    /// The arm's kinematics for planning, as the ambulance described them.
    pub(super) arm: Arm,
    /// The ambulance's force cap, newtons.
    pub(super) cap_n: f64,
}

impl Live {
    pub(super) async fn close(self) {
        self.cloud_task.abort();
        self.console.close().await;
        let _ = self.zenoh.close().await;
        if let Some(local) = self.local {
            local.shutdown().await;
        }
    }
}

/// The newest decoded cloud frame with the stream's figures so far, or why the stream
/// ended.
pub(super) type Clouds = watch::Receiver<Option<Result<(ReceivedCloud, StreamReport), String>>>;

/// How to start a session.
pub(super) enum Start {
    Loopback(LoopbackRequest),
    Remote(RemoteRequest),
}

/// The next session event; never resolves without a session.
pub(super) async fn next_event(live: &mut Option<Live>) -> Result<MasterEvent, ConsoleError> {
    match live {
        Some(live) => live.console.next_event().await,
        None => std::future::pending().await,
    }
}

/// The next decoded cloud frame, or why the stream ended; never resolves without a
/// stream.
pub(super) async fn next_cloud(
    clouds: &mut Option<Clouds>,
) -> Result<(ReceivedCloud, StreamReport), String> {
    let Some(receiver) = clouds else {
        return std::future::pending().await;
    };
    if receiver.changed().await.is_err() {
        return Err("the cloud task stopped".into());
    }
    receiver
        .borrow_and_update()
        .clone()
        .unwrap_or_else(|| Err("no frame".into()))
}

/// Starts the local ambulance and connects to it.
pub(super) async fn start_loopback(
    local: &dyn LocalAmbulance,
    request: LoopbackRequest,
    session: MasterConfig,
    link: LinkSettings,
) -> anyhow::Result<Live> {
    let started = local.start(request, session, link).await?;
    let crate::local::LocalSession {
        console,
        zenoh,
        fleet,
        stop,
        ..
    } = started;
    let connected = async {
        let zenoh =
            zenoh.context("the window needs the point cloud: the ambulance streams none")?;
        let endpoints = StreamEndpoints {
            connect: vec![zenoh],
            listen: Vec::new(),
        };
        open(console, &endpoints, &fleet).await
    };
    match connected.await {
        Ok(live) => Ok(Live {
            local: Some(stop),
            ..live
        }),
        Err(e) => {
            // Nothing may keep the local ambulance (and its ports) alive.
            stop.shutdown().await;
            Err(e)
        }
    }
}

/// Connects to a remote ambulance with the certificate directory's identity.
pub(super) async fn connect_remote(
    request: RemoteRequest,
    session: MasterConfig,
    link: LinkSettings,
) -> anyhow::Result<Live> {
    let role = Role::from_name(&request.identity)
        .filter(|r| *r != Role::Ambulance)
        .with_context(|| {
            format!(
                "the identity must be console or observer, not {}",
                request.identity
            )
        })?;
    let fleet_files = FleetFiles::new(&request.certs);
    let options = ConsoleOptions {
        remote: request.address,
        ambulance: request.ambulance.clone(),
        ca: fleet_files.ca()?,
        identity: Some(fleet_files.identity(&request.identity)?),
        session: MasterConfig { role, ..session },
        link,
        connect_timeout: request.connect_timeout,
    };
    let endpoints = StreamEndpoints {
        connect: request.zenoh_connect,
        listen: Vec::new(),
    };
    open(options, &endpoints, &request.fleet).await
}

/// Subscribes to the ambulance's cloud, then opens the control session; plans are made
/// with the arm, probe and force cap the ambulance describes in its `HelloAck` (the
/// loopback's stop is added by the caller).
async fn open(
    options: ConsoleOptions,
    endpoints: &StreamEndpoints,
    fleet: &str,
) -> anyhow::Result<Live> {
    let ambulance = options.ambulance.clone();
    let zenoh = crate::stream::open_session(endpoints, CONNECT_TIMEOUT).await?;
    let opened = async {
        let subscriber = CloudSubscriber::declare(&zenoh, fleet, &ambulance).await?;
        let console = Console::connect(options).await?;
        anyhow::Ok((subscriber, console))
    };
    let (mut subscriber, console) = match opened.await {
        Ok(opened) => opened,
        Err(e) => {
            let _ = zenoh.close().await;
            return Err(e);
        }
    };
    let described = console
        .hello_ack()
        .map(|ack| RobotModel::from_description(&ack.ambulance));
    let robot = match described {
        Some(Ok(robot)) => robot,
        Some(Err(e)) => {
            console.close().await;
            let _ = zenoh.close().await;
            return Err(e.into());
        }
        None => {
            console.close().await;
            let _ = zenoh.close().await;
            anyhow::bail!("the session opened without a HelloAck");
        }
    };
    let (clouds_tx, clouds) = watch::channel(None);
    let cloud_task = tokio::spawn(async move {
        loop {
            match subscriber.next(Duration::from_secs(1)).await {
                // The engine takes the newest frame; one it has not taken is superseded.
                Ok(Some(frame)) => {
                    let report = subscriber.report();
                    clouds_tx.send_replace(Some(Ok((frame, report))));
                }
                Ok(None) => {}
                Err(e) => {
                    clouds_tx.send_replace(Some(Err(format!("{e:#}"))));
                    return;
                }
            }
        }
    });
    Ok(Live {
        console,
        local: None,
        zenoh,
        clouds: Some(clouds),
        cloud_task,
        arm: robot.arm,
        cap_n: robot.force_cap_n,
    })
}

/// The ambulances of `fleet` online, through `zenoh_connect`.
pub(super) async fn list_ambulances(
    zenoh_connect: Vec<String>,
    fleet: &str,
) -> anyhow::Result<Vec<String>> {
    let session = crate::stream::open_session(
        &StreamEndpoints {
            connect: zenoh_connect,
            listen: Vec::new(),
        },
        CONNECT_TIMEOUT,
    )
    .await?;
    let names = crate::stream::wait_for_ambulances(&session, fleet, 1, LISTING_WAIT).await;
    let _ = session.close().await;
    names
}
