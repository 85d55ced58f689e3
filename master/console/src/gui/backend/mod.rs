//! The console's backend: one task on its own tokio runtime that owns the session (the
//! QUIC link to the ambulance, the cloud stream, the tracker, the exam flow) and carries
//! out the operator's [`Command`]s. It publishes a [`Snapshot`] after every change; the UI
//! draws from that and sends commands, nothing else. Long work (a fit, a plan, a
//! connection) runs off the task and comes back as a job, so the control link's
//! heartbeats never wait for it.
//!
//! - `engine.rs`: the task's state and loop, the fit, the telemetry shown;
//! - `exam.rs`: the operator's exam acts through the [`ExamFlow`] and what it reports;
//! - `connect.rs`: starting a loopback ambulance, connecting to a remote one, listing.
//!
//! [`Command`]: super::command::Command
//! [`Snapshot`]: super::snapshot::Snapshot
//! [`ExamFlow`]: teleecho_master_core::flow::ExamFlow

mod connect;
mod engine;
mod exam;

use std::sync::Arc;
use std::time::Duration;

use anyhow::Context;
use teleecho_link::LinkSettings;
use teleecho_master_core::MasterConfig;
use teleecho_master_core::shape::TorsoModel;
use tokio::sync::mpsc;

use super::command::Issued;
use super::snapshot::{Shared, Snapshot};
use crate::local::LocalAmbulance;
use engine::Engine;

/// Commands queued for the backend: far more than a person issues between two of its
/// turns (a full queue drops the command and says so in the log).
const COMMANDS: usize = 256;

/// How long to wait for zenoh and the ambulance when connecting.
const CONNECT_TIMEOUT: Duration = Duration::from_secs(10);

/// The backend's settings.
#[derive(Clone)]
pub struct BackendOptions {
    /// Who approves, for the approvals and the log.
    pub operator: String,
    /// Session settings (role, heartbeat).
    pub session: MasterConfig,
    /// QUIC settings.
    pub link: LinkSettings,
    /// The torso model to fit.
    pub model: Arc<TorsoModel>,
    /// Starts the loopback menu's ambulance in this process; `None`: this build has none.
    pub local: Option<Arc<dyn LocalAmbulance>>,
}

/// The UI's handle on the backend: send commands, read snapshots.
pub struct Backend {
    commands: Option<mpsc::Sender<Issued>>,
    shared: Arc<Shared>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Backend {
    /// Starts the backend on its own thread and runtime.
    pub fn spawn(options: BackendOptions) -> anyhow::Result<Backend> {
        let (commands, receiver) = mpsc::channel(COMMANDS);
        let shared = Arc::new(Shared::default());
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .thread_name("teleecho-console")
            .build()
            .context("starting the console's runtime")?;
        let engine_shared = Arc::clone(&shared);
        let thread = std::thread::Builder::new()
            .name("teleecho-backend".into())
            .spawn(move || {
                runtime.block_on(async move {
                    let mut engine = Engine::new(options, engine_shared);
                    engine.run(receiver).await;
                });
            })
            .context("starting the console's backend thread")?;
        Ok(Backend {
            commands: Some(commands),
            shared,
            thread: Some(thread),
        })
    }

    /// Hands the frame's commands to the backend.
    pub fn send(&self, issued: Issued) {
        let sent = self.commands.as_ref().map(|c| c.try_send(issued).is_ok());
        if sent != Some(true) {
            tracing::error!("the console's backend is not taking commands; command dropped");
        }
    }

    /// The snapshot the backend published last.
    pub fn snapshot(&self) -> Snapshot {
        self.shared.snapshot()
    }

    /// The shared snapshot, to wait for changes (tests, the screenshot command).
    pub fn shared(&self) -> &Arc<Shared> {
        &self.shared
    }
}

impl Drop for Backend {
    fn drop(&mut self) {
        // Closing the command channel ends the engine, which closes the session cleanly.
        self.commands = None;
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}
