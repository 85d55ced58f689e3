//! Loopback: an ambulance started inside this process for a session on 127.0.0.1. The
//! console does not know how such an ambulance is built: the program that links one (the
//! `teleecho-master` binary, with the simulated ambulance) hands the window and the
//! headless exam a [`LocalAmbulance`] that starts it. The exam's report can hold the
//! console's results against the local ambulance's [`GroundTruth`] when it has one.

use std::future::Future;
use std::path::PathBuf;
use std::pin::Pin;
use std::sync::Arc;

use nalgebra::{Point3, Vector3};
use teleecho_body::BodyMesh;
use teleecho_link::LinkSettings;
use teleecho_master_core::MasterConfig;
use teleecho_master_core::shape::ModelLandmark;

use crate::console::ConsoleOptions;

/// Name of the loopback ambulance (and its certificate).
pub const LOOPBACK_AMBULANCE: &str = "loopback-ambulance";

/// Fleet name of the loopback ambulance on zenoh.
pub const LOOPBACK_FLEET: &str = "loopback";

/// Where the loopback ambulance's zenoh data plane listens by default.
pub const LOOPBACK_ZENOH_LISTEN: &str = "tcp/127.0.0.1:7447";

/// A future a trait object can return.
pub type BoxFuture<'a, T> = Pin<Box<dyn Future<Output = T> + Send + 'a>>;

/// What the operator (or the command line) asks of a local ambulance.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopbackRequest {
    /// Whether the simulated patient breathes.
    pub breathing: bool,
    /// The simulated patient's mesh (OBJ, bed frame, metres); `None`: the average adult.
    pub patient: Option<PathBuf>,
    /// Seed of the simulated cameras' noise; `None`: the default.
    pub seed: Option<u64>,
    /// The cloud's downsampling voxel edge, millimetres; `None`: the default.
    pub voxel_mm: Option<f64>,
    /// Whether the cloud carries the cameras' colour.
    pub colour: bool,
    /// Where its zenoh data plane listens (the console subscribes there); `None`: no data
    /// plane and no point cloud.
    pub zenoh_listen: Option<String>,
}

impl LoopbackRequest {
    /// The default simulated ambulance with its patient breathing, streaming the cameras'
    /// colour (the console can colour the cloud by it), its data plane at `zenoh_listen`.
    pub fn new(zenoh_listen: String) -> LoopbackRequest {
        LoopbackRequest {
            breathing: true,
            patient: None,
            seed: None,
            voxel_mm: None,
            colour: true,
            zenoh_listen: Some(zenoh_listen),
        }
    }
}

/// Starts local ambulances.
pub trait LocalAmbulance: Send + Sync {
    /// Starts one as `request` asks, with certificates of its own for a console of
    /// `session`'s role, and says how to reach it.
    fn start(
        &self,
        request: LoopbackRequest,
        session: MasterConfig,
        link: LinkSettings,
    ) -> BoxFuture<'_, anyhow::Result<LocalSession>>;
}

/// A running local ambulance.
pub struct LocalSession {
    /// How a console connects to it.
    pub console: ConsoleOptions,
    /// Its zenoh data plane's endpoint, if it has one.
    pub zenoh: Option<String>,
    /// Its fleet on zenoh.
    pub fleet: String,
    /// Its name on zenoh and on its certificate.
    pub ambulance: String,
    /// What it truly simulates, if it can say.
    pub truth: Option<Arc<dyn GroundTruth>>,
    /// Stops it.
    pub stop: LocalStop,
}

impl LocalSession {
    /// Stops the ambulance (its sessions close as at a shutdown).
    pub async fn shutdown(self) {
        self.stop.shutdown().await;
    }
}

/// How a local ambulance is stopped.
pub struct LocalStop(Box<dyn FnOnce() -> BoxFuture<'static, ()> + Send>);

impl LocalStop {
    /// Stopped by `stop`.
    pub fn new(stop: impl FnOnce() -> BoxFuture<'static, ()> + Send + 'static) -> LocalStop {
        LocalStop(Box::new(stop))
    }

    /// Stops the ambulance (its sessions close as at a shutdown).
    pub async fn shutdown(self) {
        (self.0)().await;
    }
}

/// The truth of what a simulated ambulance simulates, in its robot base frame: what the
/// headless exam's report holds the console's fit and landings against.
pub trait GroundTruth: Send + Sync {
    /// The landmark's true point and outward unit normal, if this patient has it.
    fn landmark(&self, landmark: &ModelLandmark) -> Option<(Point3<f64>, Vector3<f64>)>;
    /// The true skin at simulation time `t_s` (a cloud frame's `capture_time_s`).
    fn surface_at(&self, t_s: f64) -> BodyMesh;
    /// The true skin over one breath (a plan's true clearance is the least over them).
    fn meshes(&self) -> &[BodyMesh];
    /// What the truth is, for the report (e.g. "the simulated body, mean over one breath").
    fn describe(&self) -> String;
}
