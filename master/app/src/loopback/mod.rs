//! Loopback: the simulated ambulance in this process on 127.0.0.1 with a throwaway fleet of
//! certificates, and the console options to reach it. This is the one room of the
//! workspace that sees both wings: it builds the ambulance agent over the simulator's
//! drivers ([`SimLoopback`], the console's [`LocalAmbulance`]) and holds the console's
//! results against the simulated patient's truth ([`truth`]). This is what CI and the
//! tests run.

pub mod demo;
pub mod truth;

use std::sync::Arc;
use std::time::Duration;

use teleecho_console::ConsoleOptions;
use teleecho_console::local::{
    BoxFuture, LOOPBACK_AMBULANCE, LOOPBACK_FLEET, LocalAmbulance, LocalSession, LocalStop,
    LoopbackRequest,
};
use teleecho_dataplane::DataPlaneOptions;
use teleecho_link::{CertificateAuthority, IdentityRequest, LinkSettings, clock};
use teleecho_master_core::MasterConfig;
use teleecho_protocol::Role;
use teleecho_slave_agent::{Agent, AgentHandle, AgentOptions, CloudSettings};
use teleecho_slave_core::SlaveConfig;
use teleecho_slave_sim::drivers::{SimAmbulance, SimCameraOptions};
use teleecho_slave_sim::{PatientSource, WorldOptions};

use truth::Truth;

/// The simulated ambulance and its stream, as a loopback run asks for it.
#[derive(Debug, Clone, PartialEq)]
pub struct SimSetup {
    /// The patient, breathing and arm.
    pub world: WorldOptions,
    /// The simulated cameras.
    pub cameras: SimCameraOptions,
    /// The cloud stream's settings.
    pub cloud: CloudSettings,
    /// Where the data plane listens; `None`: no data plane, no cloud.
    pub zenoh_listen: Option<String>,
}

impl SimSetup {
    /// What `request` asks for. Fails on a voxel size outside 2 to 50 mm.
    pub fn from_request(request: &LoopbackRequest) -> anyhow::Result<SimSetup> {
        let mut world = WorldOptions::default();
        if let Some(path) = &request.patient {
            world.patient = PatientSource::Obj(path.clone());
        }
        if !request.breathing {
            world.breathing = teleecho_body::Breathing::off();
        }
        let mut cameras = SimCameraOptions::default();
        if let Some(seed) = request.seed {
            cameras.seed = seed;
        }
        let mut cloud = CloudSettings::default();
        if let Some(mm) = request.voxel_mm {
            anyhow::ensure!(
                mm.is_finite() && (2.0..=50.0).contains(&mm),
                "--voxel-mm must be between 2 and 50, got {mm}"
            );
            cloud.voxel_m = mm * 1e-3;
        }
        cloud.codec.colour = request.colour;
        Ok(SimSetup {
            world,
            cameras,
            cloud,
            zenoh_listen: request.zenoh_listen.clone(),
        })
    }
}

/// A running loopback ambulance and the options to connect to it.
pub struct Loopback {
    /// The in-process agent.
    pub agent: AgentHandle,
    /// How a console connects to it (as `console-loopback`).
    pub console: ConsoleOptions,
    /// The throwaway CA, to issue more identities (observers, tests).
    pub ca: CertificateAuthority,
    /// The simulated ambulance the agent runs.
    pub setup: SimSetup,
    /// The simulated patient's truth, if its mesh has MakeHuman's topology.
    pub truth: Option<Arc<Truth>>,
}

/// Starts the simulated ambulance of `setup` on 127.0.0.1 (ephemeral port) with fresh
/// certificates, for a console of `session`'s role.
pub async fn start(
    slave: SlaveConfig,
    session: MasterConfig,
    link: LinkSettings,
    setup: SimSetup,
) -> anyhow::Result<Loopback> {
    let data_plane = setup.zenoh_listen.as_ref().map(|endpoint| {
        let mut options = DataPlaneOptions::new(LOOPBACK_FLEET, LOOPBACK_AMBULANCE);
        options.listen.push(endpoint.clone());
        options
    });
    let cloud = data_plane.as_ref().map(|_| setup.cloud.clone());
    let ca = CertificateAuthority::generate("loopback", 1)?;
    let ambulance = ca.issue(&IdentityRequest::valid_for_days(
        Role::Ambulance,
        LOOPBACK_AMBULANCE,
        1,
    ))?;
    let console = ca.issue(&IdentityRequest::valid_for_days(
        session.role,
        "console-loopback",
        1,
    ))?;
    // Building the bodies takes a while in a debug build: off the async task.
    let (world, cameras) = (
        setup.world.clone(),
        cloud.as_ref().map(|_| setup.cameras.clone()),
    );
    let ambulance_sim = tokio::task::spawn_blocking(move || {
        SimAmbulance::build(&world, cameras.as_ref(), clock::now, clock::now())
    })
    .await??;
    let robot_base_from_bed = ambulance_sim.hardware.model.bed_from_robot_base.inverse();
    let patient = Arc::clone(&ambulance_sim.patient);
    let truth = tokio::task::spawn_blocking(move || Truth::new(&patient, &robot_base_from_bed))
        .await?
        .map(Arc::new);
    let agent = Agent::spawn(
        AgentOptions {
            listen: "127.0.0.1:0".parse()?,
            ca: ca.cert_der(),
            identity: ambulance.identity(),
            core: SlaveConfig {
                ambulance_id: LOOPBACK_AMBULANCE.into(),
                ..slave
            },
            link,
            controller: Default::default(),
            data_plane,
            cloud,
        },
        ambulance_sim.hardware,
    )
    .await?;
    let console = ConsoleOptions {
        remote: agent.local_addr(),
        ambulance: LOOPBACK_AMBULANCE.into(),
        ca: ca.cert_der(),
        identity: Some(console.identity()),
        session,
        link,
        connect_timeout: Duration::from_secs(5),
    };
    Ok(Loopback {
        agent,
        console,
        ca,
        setup,
        truth,
    })
}

impl Loopback {
    /// The running ambulance as the console's [`LocalSession`].
    pub fn into_local(self) -> LocalSession {
        let Loopback {
            agent,
            console,
            setup,
            truth,
            ..
        } = self;
        LocalSession {
            console,
            zenoh: setup.zenoh_listen,
            fleet: LOOPBACK_FLEET.into(),
            ambulance: LOOPBACK_AMBULANCE.into(),
            truth: truth.map(|t| t as Arc<dyn teleecho_console::local::GroundTruth>),
            stop: LocalStop::new(move || Box::pin(agent.shutdown()) as BoxFuture<'static, ()>),
        }
    }
}

/// The console's loopback menu and `--loopback`: starts the simulated ambulance.
#[derive(Debug, Default, Clone, Copy)]
pub struct SimLoopback;

impl LocalAmbulance for SimLoopback {
    fn start(
        &self,
        request: LoopbackRequest,
        session: MasterConfig,
        link: LinkSettings,
    ) -> BoxFuture<'_, anyhow::Result<LocalSession>> {
        Box::pin(async move {
            let setup = SimSetup::from_request(&request)?;
            let loopback = start(SlaveConfig::default(), session, link, setup).await?;
            Ok(loopback.into_local())
        })
    }
}
