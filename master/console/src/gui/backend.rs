//! The console's backend: one task on its own tokio runtime that owns the session (the
//! QUIC link to the ambulance, the cloud stream, the tracker, the plans) and carries out
//! the operator's [`Command`]s. It publishes a [`Snapshot`] after every change; the UI
//! draws from that and sends commands, nothing else. Long work (a fit, a plan, a
//! connection) runs off the task and comes back as a [`Job`], so the control link's
//! heartbeats never wait for it.

use std::collections::HashMap;
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context;
use nalgebra::{Isometry3, Point3, Vector3};
use teleecho_link::{FleetFiles, LinkSettings, clock};
use teleecho_master_core::fit::{Fit, FitOptions, Tracker};
use teleecho_master_core::plan::{ObstacleSet, TargetGoal, isometry_from_pose};
use teleecho_master_core::shape::TorsoModel;
use teleecho_master_core::{MasterConfig, MasterEvent, StreamReport};
use teleecho_protocol::{
    Abort, CommandBody, EStop, ModeRequest, PlanId, RequestedMode, RobotMode, RobotState, Role,
};
use teleecho_robot_model::{Arm, RobotModel};
use tokio::sync::{mpsc, watch};

use super::command::{Command, Issued, LoopbackRequest, RemoteRequest, Source};
use super::snapshot::{
    CloudView, ExecutionView, FORCE_WINDOW_S, FitView, LOG_LINES, LogLine, Phase, PlanView, Shared,
    Snapshot, TargetStatus, TargetView,
};
use crate::console::{Console, ConsoleOptions};
use crate::local::{LocalAmbulance, LocalStop};
use crate::planning::{PlanRequest, Planned};
use crate::stream::{CloudSubscriber, ReceivedCloud, StreamEndpoints};

/// How long to wait for zenoh and the ambulance when connecting.
const CONNECT_TIMEOUT: Duration = Duration::from_secs(10);
/// How long a liveliness listing waits for ambulances to show up.
const LISTING_WAIT: Duration = Duration::from_secs(3);
/// Force samples closer together than this are thinned out of the plot's history.
const FORCE_PLOT_STEP_S: f64 = 0.02;
/// Commands queued for the backend: far more than a person issues between two of its
/// turns (a full queue drops the command and says so in the log).
const COMMANDS: usize = 256;
/// Results of off-task work in flight (one fit, one plan, a connection, a listing).
const JOBS: usize = 16;
/// How often a changed snapshot is published (the window redraws at 30 Hz).
const PUBLISH: Duration = Duration::from_millis(10);
/// Plans are made only on a cloud frame younger than this.
const MAX_FRAME_AGE: Duration = Duration::from_secs(1);
/// A picked point farther than this from the fitted surface is refused, metres.
const MAX_PICK_OFF_SURFACE_M: f64 = 0.01;
/// How often the link figures are refreshed without other events, seconds.
const LINK_REFRESH: Duration = Duration::from_millis(250);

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

/// A connected session.
struct Live {
    console: Console,
    /// The loopback ambulance, if we started it.
    local: Option<LocalStop>,
    /// The zenoh session carrying the cloud.
    zenoh: zenoh::Session,
    /// Decoded frames from the cloud task, until the engine takes them.
    clouds: Option<Clouds>,
    cloud_task: tokio::task::JoinHandle<()>,
    /// The arm's kinematics for planning, as the ambulance described them.
    arm: Arm,
    /// The ambulance's force cap, newtons.
    cap_n: f64,
}

impl Live {
    async fn close(self) {
        self.cloud_task.abort();
        self.console.close().await;
        let _ = self.zenoh.close().await;
        if let Some(local) = self.local {
            local.shutdown().await;
        }
    }
}

/// Work done off the engine's task.
enum Job {
    Connected {
        /// Which connection attempt this answers (only the latest counts).
        attempt: u64,
        live: Result<Box<Live>, String>,
    },
    Fitted {
        tracker: Tracker,
        /// The fit generation the frame was fitted in (a re-fit or a new session starts
        /// a new one; a fit from an older one is dropped).
        generation: u64,
        fit: Result<Fit, String>,
        ms: f64,
    },
    Planned {
        /// The plan generation it was asked in (an abort, an e-stop, a re-fit or a new
        /// session starts a new one; a plan from an older one is never proposed).
        generation: u64,
        plan_id: PlanId,
        target: String,
        result: Result<Planned, String>,
    },
    Ambulances(Result<Vec<String>, String>),
}

impl Proposal {
    /// The approval went out: the plan may run whatever the console does next.
    fn sent_to_run(&self) -> bool {
        self.running || self.approval_seq.is_some()
    }
}

/// The plan proposed to the ambulance, or approved and running.
struct Proposal {
    planned: Planned,
    target: String,
    /// Sequence number of the approval command, once sent.
    approval_seq: Option<u64>,
    /// The ambulance accepted the approval: the plan runs.
    running: bool,
    /// The probe touched the skin during this plan.
    contact: bool,
    /// The operator aborted it while it ran.
    aborted: bool,
}

struct Engine {
    shared: Arc<Shared>,
    view: Snapshot,
    options: BackendOptions,
    epoch: Instant,
    live: Option<Live>,
    /// The session's decoded cloud frames (beside `live`, so both can be awaited at once).
    clouds: Option<Clouds>,
    jobs_tx: mpsc::Sender<Job>,
    jobs: mpsc::Receiver<Job>,
    /// `None` while a fit runs off the task.
    tracker: Option<Tracker>,
    fit: Option<Fit>,
    fitted_m: Option<Vec<Point3<f64>>>,
    frame: Option<ReceivedCloud>,
    state: Option<RobotState>,
    /// When the latest frame arrived.
    frame_at: Option<Instant>,
    proposal: Option<Proposal>,
    /// The target being planned, while a plan job runs.
    planning: Option<String>,
    /// Bumped by a re-fit and a new session: fits of older generations are dropped.
    fit_generation: u64,
    /// Bumped by an abort, an e-stop, a re-fit and a new session: plans of older
    /// generations are never proposed.
    plan_generation: u64,
    /// Bumped by every connection attempt and by a disconnect.
    attempt: u64,
    /// The last frame's fit failed (its fault is logged once per run of failures).
    fit_failing: bool,
    statuses: HashMap<String, TargetStatus>,
    next_plan_id: u64,
    last_force_s: f64,
}

impl Engine {
    fn new(options: BackendOptions, shared: Arc<Shared>) -> Engine {
        let (jobs_tx, jobs) = mpsc::channel(JOBS);
        let mut view = Snapshot {
            triangles: Arc::new(options.model.model.triangles.clone()),
            ..Snapshot::default()
        };
        view.robot.cap_n = teleecho_robot_model::description::DEFAULT_FORCE_CAP_N;
        let tracker = Tracker::new(Arc::new(options.model.model.clone()), FitOptions::default());
        let mut engine = Engine {
            shared,
            view,
            options,
            epoch: clock::now(),
            live: None,
            clouds: None,
            jobs_tx,
            jobs,
            tracker: None,
            fit: None,
            fitted_m: None,
            frame: None,
            state: None,
            frame_at: None,
            proposal: None,
            planning: None,
            fit_generation: 0,
            plan_generation: 0,
            attempt: 0,
            fit_failing: false,
            statuses: HashMap::new(),
            next_plan_id: 1,
            last_force_s: f64::NEG_INFINITY,
        };
        match tracker {
            Ok(tracker) => engine.tracker = Some(tracker),
            Err(e) => engine.log_fault(format!("the torso model cannot be fitted: {e}")),
        }
        engine.refresh_targets();
        engine.publish();
        engine
    }

    async fn run(&mut self, mut commands: mpsc::Receiver<Issued>) {
        let mut link_refresh = tokio::time::interval(LINK_REFRESH);
        let mut publish = tokio::time::interval(PUBLISH);
        publish.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        let mut dirty = false;
        loop {
            tokio::select! {
                _ = publish.tick() => {
                    if dirty {
                        self.publish();
                        dirty = false;
                    }
                    continue;
                }
                issued = commands.recv() => match issued {
                    Some(issued) => self.handle_command(issued).await,
                    None => break,
                },
                Some(job) = self.jobs.recv() => self.handle_job(job),
                event = next_event(&mut self.live) => match event {
                    Ok(event) => self.handle_event(event),
                    Err(error) => self.session_failed(format!("{error}")).await,
                },
                cloud = next_cloud(&mut self.clouds) => match cloud {
                    Ok((frame, report)) => self.handle_frame(frame, report),
                    Err(why) => {
                        self.log_fault(format!("the point-cloud stream ended: {why}"));
                        self.clouds = None;
                    }
                },
                _ = link_refresh.tick() => self.refresh_link(),
            }
            // Telemetry arrives at hundreds of hertz: the UI sees it at the publish rate.
            dirty = true;
        }
        if let Some(live) = self.live.take() {
            live.close().await;
        }
    }

    fn now_s(&self) -> f64 {
        (clock::now() - self.epoch).as_secs_f64()
    }

    fn publish(&mut self) {
        self.view.now_s = self.now_s();
        self.view.targets = self
            .options
            .model
            .landmarks
            .iter()
            .filter(|l| l.protocol == self.view.protocol)
            .map(|l| TargetView {
                name: l.name.clone(),
                position_m: self.target_position(l),
                status: self
                    .statuses
                    .get(&l.name)
                    .cloned()
                    .unwrap_or(TargetStatus::Open),
            })
            .collect();
        self.view.version = self.shared.publish(self.view.clone());
    }

    fn target_position(
        &self,
        landmark: &teleecho_master_core::shape::ModelLandmark,
    ) -> Option<[f32; 3]> {
        let fitted = self.fitted_m.as_ref()?;
        let resolved = landmark.resolve(&self.options.model.original_index).ok()?;
        let p = resolved.position(fitted)?;
        Some([p.x as f32, p.y as f32, p.z as f32])
    }

    fn refresh_targets(&mut self) {
        self.statuses
            .retain(|_, s| !matches!(s, TargetStatus::Open));
    }

    fn log(&mut self, text: String) {
        tracing::info!("{text}");
        self.push_log(text, false);
    }

    fn log_fault(&mut self, text: String) {
        tracing::warn!("{text}");
        self.push_log(text, true);
    }

    fn push_log(&mut self, text: String, fault: bool) {
        let at_s = self.now_s();
        self.view.log.push_back(LogLine { at_s, fault, text });
        while self.view.log.len() > LOG_LINES {
            self.view.log.pop_front();
        }
    }

    async fn handle_command(&mut self, issued: Issued) {
        let Issued { source, command } = issued;
        self.log(format!("{}: {}", source.as_str(), command.describe()));
        match command {
            Command::StartLoopback(request) => self.start(Start::Loopback(request)),
            Command::Connect(request) => self.start(Start::Remote(request)),
            Command::ListAmbulances {
                zenoh_connect,
                fleet,
            } => {
                let jobs = self.jobs_tx.clone();
                tokio::spawn(async move {
                    let names = list_ambulances(zenoh_connect, &fleet)
                        .await
                        .map_err(|e| format!("{e:#}"));
                    let _ = jobs.send(Job::Ambulances(names)).await;
                });
            }
            Command::Disconnect => {
                // A connection still being made is dropped (and closed) when it answers.
                self.attempt += 1;
                if let Some(live) = self.live.take() {
                    live.close().await;
                }
                self.clouds = None;
                self.reset_session();
                self.view.connection.phase = Phase::Disconnected;
                self.log("session closed".into());
            }
            Command::ApproveFit => match &self.fit {
                Some(fit) if fit.quality.trustworthy => {
                    self.view.fit_approved = true;
                    self.log("registration approved: targets and plans use this fit".into());
                }
                Some(_) => self.log_fault(
                    "the fit is not trustworthy: it cannot be approved (re-fit or wait)".into(),
                ),
                None => self.log_fault("there is no fit to approve yet".into()),
            },
            Command::Refit => {
                self.view.fit_approved = false;
                self.new_fit_generation();
                self.invalidate_planning();
            }
            Command::SelectProtocol(protocol) => self.view.protocol = protocol,
            Command::PlanTarget(name) => self.plan_target(&name),
            Command::PlanPicked {
                point_m,
                outward_normal,
            } => self.plan_picked(point_m, outward_normal),
            Command::ApprovePlan { plan_id, hash } => self.approve(source, plan_id, hash),
            Command::DiscardPlan => {
                if self.proposal.as_ref().is_some_and(|p| !p.sent_to_run()) {
                    self.send_abort();
                }
            }
            Command::Retract => self.send(
                "retract",
                CommandBody::ModeRequest(ModeRequest {
                    mode: RequestedMode::Retract,
                }),
            ),
            Command::Abort => self.send_abort(),
            Command::EStop => {
                self.invalidate_planning();
                self.send(
                    "e-stop",
                    CommandBody::EStop(EStop {
                        reason: format!("{} e-stop on the console", source.as_str()),
                    }),
                );
            }
            Command::ClearEStop => self.send("clear the e-stop", CommandBody::EStopClear),
        }
    }

    fn reset_session(&mut self) {
        self.view.connection = super::snapshot::ConnectionView {
            ambulances_seen: std::mem::take(&mut self.view.connection.ambulances_seen),
            ..Default::default()
        };
        self.view.cloud = None;
        self.view.fit = None;
        self.view.fit_approved = false;
        self.view.plan = None;
        self.view.execution = None;
        self.view.robot = super::snapshot::RobotView {
            cap_n: self.view.robot.cap_n,
            ..Default::default()
        };
        self.frame = None;
        self.frame_at = None;
        self.state = None;
        self.proposal = None;
        self.statuses.clear();
        self.new_fit_generation();
        self.invalidate_planning();
    }

    /// Forgets the fit and starts the tracker afresh; a fit still running is dropped
    /// when it comes back.
    fn new_fit_generation(&mut self) {
        self.fit_generation += 1;
        if let Some(tracker) = &mut self.tracker {
            tracker.reset();
        }
        self.fit = None;
        self.fitted_m = None;
        self.view.fit = None;
        self.fit_failing = false;
    }

    /// A plan still being made will not be proposed: the operator stopped, or what it was
    /// made from is gone.
    fn invalidate_planning(&mut self) {
        self.plan_generation += 1;
        if let Some(target) = self.planning.take() {
            self.statuses.remove(&target);
            self.log(format!("{target}: the plan being made is dropped"));
        }
    }

    fn start(&mut self, start: Start) {
        if self.live.is_some() || matches!(self.view.connection.phase, Phase::Connecting(_)) {
            self.log_fault("already in a session: disconnect first".into());
            return;
        }
        let what = match &start {
            Start::Loopback(_) => "starting the simulated ambulance".to_string(),
            Start::Remote(r) => format!("connecting to {} at {}", r.ambulance, r.address),
        };
        self.view.connection.loopback = matches!(start, Start::Loopback(_));
        self.view.connection.phase = Phase::Connecting(what);
        self.attempt += 1;
        let attempt = self.attempt;
        let jobs = self.jobs_tx.clone();
        let (session, link) = (self.options.session.clone(), self.options.link);
        let local = self.options.local.clone();
        tokio::spawn(async move {
            let live = match start {
                Start::Loopback(request) => match local {
                    Some(local) => start_loopback(local.as_ref(), request, session, link).await,
                    None => Err(anyhow::anyhow!(
                        "this build of the console has no loopback ambulance"
                    )),
                },
                Start::Remote(request) => connect_remote(request, session, link).await,
            };
            let live = live.map(Box::new).map_err(|e| format!("{e:#}"));
            let _ = jobs.send(Job::Connected { attempt, live }).await;
        });
    }

    fn handle_job(&mut self, job: Job) {
        match job {
            Job::Connected { attempt, live } if attempt != self.attempt || self.live.is_some() => {
                // The operator disconnected (or started another attempt) meanwhile.
                if let Ok(live) = live {
                    self.log("a connection made after it was cancelled is closed".into());
                    tokio::spawn(live.close());
                }
            }
            Job::Connected { live: Ok(live), .. } => {
                if let Some(ack) = live.console.hello_ack() {
                    self.view.connection.ambulance = Some(ack.ambulance_id.clone());
                    self.view.connection.software = Some(ack.software_version.clone());
                    self.view.connection.role = Some(ack.granted_role);
                    self.log(format!(
                        "connected to {} ({}) as {}",
                        ack.ambulance_id, ack.software_version, ack.granted_role
                    ));
                }
                self.view.robot.cap_n = live.cap_n;
                self.view.connection.phase = Phase::Connected;
                let mut live = *live;
                self.clouds = live.clouds.take();
                self.live = Some(live);
            }
            Job::Connected { live: Err(why), .. } => {
                self.log_fault(format!("could not connect: {why}"));
                self.view.connection.phase = Phase::Failed(why);
            }
            Job::Fitted {
                mut tracker,
                generation,
                fit,
                ms,
            } => {
                if generation != self.fit_generation {
                    // Fitted before a re-fit or on the previous session's patient.
                    tracker.reset();
                    self.tracker = Some(tracker);
                    return;
                }
                self.tracker = Some(tracker);
                match fit {
                    Ok(fit) => {
                        self.fit_failing = false;
                        self.fitted(fit, ms);
                    }
                    Err(why) => {
                        if !self.fit_failing && self.view.fit.is_some() {
                            self.log_fault(format!("the fit fails: {why}"));
                        }
                        self.fit_failing = true;
                    }
                }
            }
            Job::Planned {
                generation,
                plan_id,
                target,
                result,
            } => {
                if generation == self.plan_generation {
                    self.planning = None;
                    self.planned(plan_id, target, result);
                }
            }

            Job::Ambulances(Ok(names)) => {
                self.log(format!(
                    "{} ambulance(s) online: {}",
                    names.len(),
                    names.join(", ")
                ));
                self.view.connection.ambulances_seen = names;
            }
            Job::Ambulances(Err(why)) => self.log_fault(format!("listing failed: {why}")),
        }
    }

    fn fitted(&mut self, fit: Fit, ms: f64) {
        let torso = Arc::clone(&self.options.model);
        let model = &torso.model;
        let Ok(fitted) = fit.shape_in_robot_base(model) else {
            return;
        };
        let was_trusted = self.view.fit.as_ref().is_some_and(|f| f.trustworthy);
        if was_trusted && !fit.quality.trustworthy {
            self.log_fault(format!(
                "the fit is no longer trustworthy ({:?}): planning waits{}",
                fit.quality.reason,
                if self.view.fit_approved {
                    "; the registration must be approved again"
                } else {
                    ""
                }
            ));
            // What the operator approved no longer holds.
            self.view.fit_approved = false;
        }
        let updates = self.view.fit.as_ref().map_or(0, |f| f.updates) + 1;
        let version = self.view.fit.as_ref().map_or(0, |f| f.version) + 1;
        self.view.fit = Some(FitView {
            rms_mm: fit.quality.rms_m * 1e3,
            inlier_share: fit.quality.inlier_share,
            trustworthy: fit.quality.trustworthy,
            reason: fit.quality.reason.map(|r| format!("{r:?}")),
            params_sd: fit
                .params
                .iter()
                .zip(&model.variances_m2)
                .map(|(l, b)| l / b.sqrt())
                .collect(),
            vertices_m: Arc::new(
                fitted
                    .iter()
                    .map(|p| [p.x as f32, p.y as f32, p.z as f32])
                    .collect(),
            ),
            version,
            robot_base_from_model: fit.robot_base_from_model,
            update_ms: ms,
            updates,
        });
        self.fitted_m = Some(fitted);
        self.fit = Some(fit);
    }

    fn handle_frame(&mut self, frame: ReceivedCloud, report: StreamReport) {
        self.view.connection.stream = Some(report);
        let version = self.view.cloud.as_ref().map_or(0, |c| c.version) + 1;
        // One copy of the frame's points serves the view and the fit.
        let points_m = Arc::new(frame.cloud.points_m.clone());
        self.view.cloud = Some(CloudView {
            points_m: Arc::clone(&points_m),
            colours: frame.cloud.colours.clone().map(Arc::new),
            version,
            sequence: frame.meta.sequence,
        });
        self.frame_at = Some(clock::now());
        if let Some(mut tracker) = self.tracker.take() {
            let generation = self.fit_generation;
            let jobs = self.jobs_tx.clone();
            tokio::task::spawn_blocking(move || {
                let t = clock::now();
                let fit = tracker
                    .update(&points_m)
                    .cloned()
                    .map_err(|e| e.to_string());
                let ms = (clock::now() - t).as_secs_f64() * 1e3;
                let _ = jobs.blocking_send(Job::Fitted {
                    tracker,
                    generation,
                    fit,
                    ms,
                });
            });
        }
        self.frame = Some(frame);
    }

    fn refresh_link(&mut self) {
        let Some(live) = &self.live else { return };
        if let Some(link) = live.console.link() {
            self.view.connection.rtt_ms = link.rtt.map(|d| d.as_secs_f64() * 1e3);
            self.view.connection.heartbeat_age_ms = Some(link.heartbeat_age.as_secs_f64() * 1e3);
            self.view.connection.peer_lost = link.peer_lost;
        }
    }

    fn handle_event(&mut self, event: MasterEvent) {
        match event {
            MasterEvent::RobotState(state) => {
                let tip = isometry_from_pose(&state.robot_base_from_probe_tip);
                self.view.robot.robot_base_from_probe_tip = Some(tip);
                self.view.robot.mode = Some(state.mode);
                self.track_progress(&tip, state.mode);
                self.state = Some(state);
            }
            MasterEvent::Wrench(sample) => {
                let now_s = self.now_s();
                let force_n = sample.force_n[2];
                self.view.robot.force_n = Some(force_n);
                if now_s - self.last_force_s >= FORCE_PLOT_STEP_S {
                    self.last_force_s = now_s;
                    let history = &mut self.view.robot.force_history;
                    history.push_back([now_s, force_n]);
                    while history
                        .front()
                        .is_some_and(|p| p[0] < now_s - FORCE_WINDOW_S)
                    {
                        history.pop_front();
                    }
                }
            }
            MasterEvent::Status(status) => {
                self.view.robot.mode = Some(status.mode);
                self.view.robot.estop_latched = status.estop_latched;
                self.voided_by_ambulance(status.awaiting_approval);
                self.status_changed(status.mode);
            }
            MasterEvent::AwaitingApproval { plan_id, hash } => {
                if let Some(plan) = self.view.plan.as_mut().filter(|p| p.plan_id == plan_id) {
                    if plan.hash == hash {
                        plan.held = true;
                        self.log(format!(
                            "{plan_id} held by the ambulance after its own checks: awaiting the operator's approval"
                        ));
                    } else {
                        self.log_fault(format!(
                            "{plan_id}: the ambulance holds a plan with another hash; not approvable"
                        ));
                    }
                }
            }
            MasterEvent::Acked { seq, command } => {
                let approval = self
                    .proposal
                    .as_mut()
                    .filter(|p| p.approval_seq == Some(seq));
                if let Some(proposal) = approval {
                    proposal.running = true;
                    let (plan_id, target) = (
                        proposal.planned.landing.plan.plan_id,
                        proposal.target.clone(),
                    );
                    self.statuses
                        .insert(target.clone(), TargetStatus::Executing);
                    self.view.robot.setpoint_n =
                        Some(proposal.planned.landing.plan.contact_force_n);
                    self.view.execution = Some(ExecutionView {
                        plan_id,
                        target,
                        progress: 0.0,
                        stage: "accepted by the ambulance".into(),
                        contact: false,
                    });
                    self.log(format!("{plan_id} accepted for execution by the ambulance"));
                } else {
                    tracing::debug!(seq, command, "acknowledged");
                }
            }
            MasterEvent::Nacked {
                seq,
                command,
                reason,
            } => {
                self.log_fault(format!(
                    "the ambulance refused the {command} (#{seq}): {reason}"
                ));
                if command == "plan" || command == "approval" {
                    if let Some(proposal) = self.proposal.take() {
                        self.statuses.insert(
                            proposal.target,
                            TargetStatus::Refused(format!("ambulance: {reason}")),
                        );
                    }
                    self.view.plan = None;
                    self.view.execution = None;
                }
            }
            MasterEvent::Fault(fault) => {
                self.log_fault(format!(
                    "ambulance fault {:?}: {}",
                    fault.code, fault.detail
                ));
                if let Some(proposal) = self.proposal.as_ref().filter(|p| p.sent_to_run()) {
                    self.statuses.insert(
                        proposal.target.clone(),
                        TargetStatus::Failed(format!("{:?}", fault.code)),
                    );
                }
            }
            MasterEvent::PeerLost { silent_for } => {
                self.view.connection.peer_lost = true;
                self.log_fault(format!(
                    "the ambulance is silent ({:.0} ms): it holds or retracts on its own",
                    silent_for.as_secs_f64() * 1e3
                ));
            }
            MasterEvent::PeerRecovered => {
                self.view.connection.peer_lost = false;
                self.log("the ambulance is heard again".into());
            }
            MasterEvent::Connected(_)
            | MasterEvent::Rejected(_)
            | MasterEvent::HandshakeTimedOut
            | MasterEvent::ProtocolViolation(_) => {}
        }
    }

    /// The running plan's progress from the probe's pose: along the free path while
    /// moving, then the approach, then contact.
    fn track_progress(&mut self, tip: &Isometry3<f64>, mode: RobotMode) {
        let (Some(execution), Some(plan)) = (self.view.execution.as_mut(), &self.view.plan) else {
            return;
        };
        let here = Point3::from(tip.translation.vector.cast::<f32>());
        let nearest = plan
            .path_m
            .iter()
            .enumerate()
            .map(|(i, p)| (i, (Point3::from(*p) - here).norm()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map_or(0, |(i, _)| i);
        let along = nearest as f64 / plan.path_m.len().saturating_sub(1).max(1) as f64;
        let (progress, stage) = match mode {
            RobotMode::Moving => (0.8 * along, "moving along the arc"),
            RobotMode::Approaching => (0.9, "approaching the skin"),
            RobotMode::Contact | RobotMode::Scanning => (1.0, "in contact: regulating the force"),
            RobotMode::Retracting => (execution.progress, "retracting to the entry pose"),
            RobotMode::Holding => (execution.progress, "holding"),
            RobotMode::Idle => (execution.progress, "idle"),
            RobotMode::Fault => (execution.progress, "stopped by a fault"),
            RobotMode::EStop => (execution.progress, "EMERGENCY STOP"),
        };
        execution.progress = progress;
        execution.stage = stage.into();
        if matches!(mode, RobotMode::Contact | RobotMode::Scanning) {
            execution.contact = true;
        }
    }

    /// A plan the ambulance held for approval and no longer holds (an e-stop, its own
    /// abort, a lost link) is void: it leaves the screen, so nobody approves a plan the
    /// ambulance has dropped.
    fn voided_by_ambulance(&mut self, awaiting_approval: Option<PlanId>) {
        let held = self.view.plan.as_ref().is_some_and(|p| p.held);
        let Some(proposal) = self.proposal.as_ref() else {
            return;
        };
        let plan_id = proposal.planned.landing.plan.plan_id;
        if held && !proposal.sent_to_run() && awaiting_approval != Some(plan_id) {
            let target = proposal.target.clone();
            self.log_fault(format!(
                "{plan_id} to {target} voided by the ambulance: it no longer awaits approval"
            ));
            self.statuses.insert(
                target,
                TargetStatus::Failed("voided by the ambulance".into()),
            );
            self.proposal = None;
            self.view.plan = None;
        }
    }

    fn status_changed(&mut self, mode: RobotMode) {
        let Some(proposal) = self.proposal.as_mut().filter(|p| p.running) else {
            return;
        };
        if matches!(mode, RobotMode::Contact | RobotMode::Scanning) && !proposal.contact {
            proposal.contact = true;
            let target = proposal.target.clone();
            self.log(format!("{target}: in contact; regulating the force"));
        }
        if matches!(
            mode,
            RobotMode::Holding | RobotMode::Idle | RobotMode::Fault | RobotMode::EStop
        ) {
            let Some(proposal) = self.proposal.take() else {
                return;
            };
            let failed = matches!(
                self.statuses.get(&proposal.target),
                Some(TargetStatus::Failed(_))
            );
            // A fault the ambulance reported stands; otherwise the probe touched the skin
            // or it did not, and the operator's abort says why not.
            let status = match (failed, proposal.contact, proposal.aborted) {
                (true, _, _) => None,
                (false, true, _) => Some(TargetStatus::Reached),
                (false, false, true) => {
                    Some(TargetStatus::Failed("aborted by the operator".into()))
                }
                (false, false, false) => Some(TargetStatus::Failed(format!(
                    "stopped in {mode:?} before contact"
                ))),
            };
            if let Some(status) = status {
                self.log(format!("{}: {}", proposal.target, status.label()));
                self.statuses.insert(proposal.target, status);
            }
            self.view.plan = None;
            self.view.execution = None;
            self.view.robot.setpoint_n = None;
        }
    }

    fn ready_to_plan(&mut self) -> Option<PlanInputs> {
        let problem = if self.live.is_none() {
            Some("not connected")
        } else if !self.view.fit_approved {
            Some("approve the registration (the fit) first")
        } else if self.planning.is_some() || self.proposal.is_some() {
            Some("a plan is already being made, proposed or running")
        } else if !self.fit.as_ref().is_some_and(|f| f.quality.trustworthy) {
            Some("the fit is not trustworthy right now")
        } else if self.state.is_none() || self.frame.is_none() {
            Some("no robot state or cloud yet")
        } else if self
            .frame_at
            .is_none_or(|at| clock::now() - at > MAX_FRAME_AGE)
        {
            Some("the point cloud is stale: no frame in the last second")
        } else {
            None
        };
        if let Some(problem) = problem {
            self.log_fault(format!("cannot plan: {problem}"));
            return None;
        }
        Some(PlanInputs {
            fit: self.fit.clone()?,
            fitted_m: self.fitted_m.clone()?,
            state: self.state.clone()?,
            cloud_m: self.frame.as_ref()?.cloud.points_m.clone(),
            arm: self.live.as_ref()?.arm,
        })
    }

    fn plan_target(&mut self, name: &str) {
        let Some(landmark) = self
            .options
            .model
            .landmarks
            .iter()
            .find(|l| l.name == name)
            .cloned()
        else {
            self.log_fault(format!("the model has no target {name:?}"));
            return;
        };
        let Some(inputs) = self.ready_to_plan() else {
            return;
        };
        match TargetGoal::landmark(&inputs.fit, &self.options.model, &landmark) {
            Ok(goal) => self.spawn_plan(goal, inputs),
            Err(refusal) => {
                self.log_fault(format!("{name}: no goal on the fit: {refusal}"));
                self.statuses
                    .insert(name.to_string(), TargetStatus::Refused(refusal.to_string()));
            }
        }
    }

    fn plan_picked(&mut self, point_m: [f64; 3], outward_normal: [f64; 3]) {
        let point = Point3::from(point_m);
        let normal = Vector3::from(outward_normal);
        if !point
            .coords
            .iter()
            .chain(normal.iter())
            .all(|c| c.is_finite())
            || normal.norm() < 1e-6
        {
            self.log_fault("the picked point is not a valid surface point".into());
            return;
        }
        let Some(inputs) = self.ready_to_plan() else {
            return;
        };
        // The point must lie on this fit's surface (not a stale pick from an earlier fit).
        let surface = ObstacleSet::from_mesh(&inputs.fitted_m, &self.options.model.model.triangles);
        let off_m = surface.distance_m(&point, 0.1);
        if off_m > MAX_PICK_OFF_SURFACE_M {
            self.log_fault(format!(
                "the picked point is {:.0} mm off the fitted surface: pick it again",
                off_m * 1e3
            ));
            return;
        }
        match TargetGoal::picked(&inputs.fit, point, normal.normalize()) {
            Ok(goal) => self.spawn_plan(goal, inputs),
            Err(refusal) => self.log_fault(format!("picked point: {refusal}")),
        }
    }

    fn spawn_plan(&mut self, goal: TargetGoal, inputs: PlanInputs) {
        let PlanInputs {
            fitted_m,
            state,
            cloud_m,
            arm,
            ..
        } = inputs;
        let plan_id = PlanId(self.next_plan_id);
        self.next_plan_id += 1;
        let target = goal.name.clone();
        self.statuses.insert(target.clone(), TargetStatus::Planning);
        self.planning = Some(target.clone());
        let generation = self.plan_generation;
        let request = PlanRequest {
            label: format!("{} {}", self.view.protocol.as_str(), goal.name),
            goal,
            plan_id,
            state,
            cloud_m,
            fitted_m,
            triangles: self.options.model.model.triangles.clone(),
            arm,
        };
        let jobs = self.jobs_tx.clone();
        tokio::task::spawn_blocking(move || {
            let result = request.run().map_err(|refusal| refusal.to_string());
            let _ = jobs.blocking_send(Job::Planned {
                generation,
                plan_id,
                target,
                result,
            });
        });
    }

    fn planned(&mut self, plan_id: PlanId, target: String, result: Result<Planned, String>) {
        let planned = match result {
            Ok(planned) => planned,
            Err(why) => {
                self.log_fault(format!("{target}: plan refused: {why}"));
                self.statuses.insert(target, TargetStatus::Refused(why));
                return;
            }
        };
        let Some(live) = self.live.as_mut() else {
            self.statuses.remove(&target);
            return;
        };
        let plan = planned.landing.plan.clone();
        let proposed = live.console.act(|session, _| session.propose(plan));
        let hash = match proposed {
            Ok(hash) => hash,
            Err(e) => {
                self.log_fault(format!("{target}: could not propose the plan: {e}"));
                self.statuses
                    .insert(target, TargetStatus::Failed(e.to_string()));
                return;
            }
        };
        let summary = planned.landing.summary;
        self.log(format!(
            "{plan_id} to {target} proposed: {} waypoints, {:.2} s, clearance {:.1} mm, hash {hash}",
            summary.waypoints,
            summary.duration_s,
            summary.min_clearance_m * 1e3
        ));
        self.statuses.insert(target.clone(), TargetStatus::Proposed);
        self.view.plan = Some(PlanView {
            plan_id,
            hash,
            target: target.clone(),
            summary,
            path_m: planned
                .landing
                .plan
                .waypoints
                .iter()
                .map(|w| {
                    let p = w.robot_base_from_probe_tip.translation_m;
                    [p[0] as f32, p[1] as f32, p[2] as f32]
                })
                .collect(),
            clearance_m: planned.waypoint_clearance_m.clone(),
            robot_base_from_goal: isometry_from_pose(&planned.landing.plan.robot_base_from_goal),
            contact_force_n: planned.landing.plan.contact_force_n,
            held: false,
            approved: false,
        });
        self.proposal = Some(Proposal {
            planned,
            target,
            approval_seq: None,
            running: false,
            contact: false,
            aborted: false,
        });
    }

    fn approve(&mut self, source: Source, plan_id: PlanId, hash: teleecho_protocol::PlanHash) {
        let shown = self
            .view
            .plan
            .as_ref()
            .is_some_and(|p| p.plan_id == plan_id && p.hash == hash && p.held && !p.approved);
        if !shown {
            self.log_fault(format!(
                "approval of {plan_id} ignored: it is not the plan on show, awaiting approval"
            ));
            return;
        }
        let operator = match source {
            Source::Autopilot if !self.view.connection.loopback => {
                self.log_fault(format!(
                    "approval of {plan_id} refused: the autopilot approves only on the simulated ambulance"
                ));
                return;
            }
            Source::Autopilot => format!("{} (autopilot)", self.options.operator),
            Source::Operator | Source::Device => self.options.operator.clone(),
        };
        let Some(live) = self.live.as_mut() else {
            return;
        };
        match live
            .console
            .act(|session, now| session.approve(now, plan_id, &operator))
        {
            Ok(seq) => {
                if let Some(proposal) = self.proposal.as_mut() {
                    proposal.approval_seq = Some(seq);
                }
                if let Some(plan) = self.view.plan.as_mut() {
                    plan.approved = true;
                }
                self.log(format!("{plan_id} approved by {operator}"));
            }
            Err(e) => self.log_fault(format!("approval of {plan_id} failed: {e}")),
        }
    }

    fn send_abort(&mut self) {
        let plan_id = self
            .proposal
            .as_ref()
            .map(|p| p.planned.landing.plan.plan_id);
        self.send("abort", CommandBody::Abort(Abort { plan_id }));
        self.invalidate_planning();
        // An approved plan may already move (its acknowledgement can be on the way): it
        // is followed to rest, as aborted.
        if let Some(proposal) = self.proposal.as_mut().filter(|p| p.sent_to_run()) {
            proposal.aborted = true;
        }
        if let Some(proposal) = self.proposal.as_ref().filter(|p| !p.sent_to_run()) {
            // A plan held for approval is void: nothing of it will run.
            self.statuses.remove(&proposal.target);
            self.proposal = None;
            self.view.plan = None;
        }
    }

    fn send(&mut self, what: &str, body: CommandBody) {
        let Some(live) = self.live.as_mut() else {
            self.log_fault(format!("cannot {what}: not connected"));
            return;
        };
        if let Err(e) = live.console.act(|session, _| session.command(body)) {
            self.log_fault(format!("cannot {what}: {e}"));
        }
    }

    async fn session_failed(&mut self, why: String) {
        self.log_fault(format!("the session ended: {why}"));
        if let Some(live) = self.live.take() {
            live.close().await;
        }
        self.clouds = None;
        self.reset_session();
        self.view.connection.phase = Phase::Failed(why);
    }
}

/// What a plan is made from, taken when the operator asks for it.
struct PlanInputs {
    fit: Fit,
    fitted_m: Vec<Point3<f64>>,
    state: RobotState,
    cloud_m: Vec<[f32; 3]>,
    arm: Arm,
}

/// The newest decoded cloud frame with the stream's figures so far, or why the stream
/// ended.
type Clouds = watch::Receiver<Option<Result<(ReceivedCloud, StreamReport), String>>>;

/// How to start a session.
enum Start {
    Loopback(LoopbackRequest),
    Remote(RemoteRequest),
}

/// The next session event; never resolves without a session.
async fn next_event(live: &mut Option<Live>) -> Result<MasterEvent, crate::console::ConsoleError> {
    match live {
        Some(live) => live.console.next_event().await,
        None => std::future::pending().await,
    }
}

/// The next decoded cloud frame, or why the stream ended; never resolves without a
/// stream.
async fn next_cloud(clouds: &mut Option<Clouds>) -> Result<(ReceivedCloud, StreamReport), String> {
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
async fn start_loopback(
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
async fn connect_remote(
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
async fn list_ambulances(zenoh_connect: Vec<String>, fleet: &str) -> anyhow::Result<Vec<String>> {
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
