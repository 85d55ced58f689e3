//! [`Engine`]: the backend task's state and loop. It takes the operator's commands, the
//! session's events, the cloud frames and the results of work done off the task; keeps
//! the fit; shows the telemetry; and publishes the snapshot. The exam's acts and what the
//! exam flow reports are in `exam.rs`.

use std::collections::HashMap;
use std::sync::Arc;
use std::time::{Duration, Instant};

use nalgebra::Point3;
use teleecho_link::clock;
use teleecho_master_core::fit::{Fit, FitOptions, Tracker};
use teleecho_master_core::flow::{ExamFlow, FlowConfig};
use teleecho_master_core::plan::isometry_from_pose;
use teleecho_master_core::{MasterEvent, StreamReport};
use teleecho_protocol::PlanId;
use tokio::sync::mpsc;

use super::BackendOptions;
use super::connect::{
    Clouds, Live, Start, connect_remote, list_ambulances, next_cloud, next_event, start_loopback,
};
use crate::gui::command::{Command, Issued};
use crate::gui::snapshot::{
    CloudView, ConnectionView, FORCE_WINDOW_S, FitView, LOG_LINES, LogLine, Phase, RobotView,
    Shared, Snapshot, TargetStatus, TargetView,
};
use crate::planning::Planned;
use crate::stream::ReceivedCloud;

/// Force samples closer together than this are thinned out of the plot's history.
const FORCE_PLOT_STEP_S: f64 = 0.02;
/// Results of off-task work in flight (one fit, one plan, a connection, a listing).
const JOBS: usize = 16;
/// How often a changed snapshot is published (the window redraws at 30 Hz).
const PUBLISH: Duration = Duration::from_millis(10);
/// How often the link figures are refreshed without other events, seconds.
const LINK_REFRESH: Duration = Duration::from_millis(250);

/// Work done off the engine's task.
pub(super) enum Job {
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
    /// A plan the flow asked for (it drops a stale one by its plan id).
    Planned(PlanResult),
    Ambulances(Result<Vec<String>, String>),
}

/// A plan made off the task, for the flow to propose (or drop, if it is stale).
pub(super) struct PlanResult {
    pub(super) plan_id: PlanId,
    pub(super) target: String,
    pub(super) result: Result<Planned, String>,
}

/// The backend task.
pub(super) struct Engine {
    pub(super) shared: Arc<Shared>,
    pub(super) view: Snapshot,
    pub(super) options: BackendOptions,
    epoch: Instant,
    pub(super) live: Option<Live>,
    /// The session's decoded cloud frames (beside `live`, so both can be awaited at once).
    clouds: Option<Clouds>,
    pub(super) jobs_tx: mpsc::Sender<Job>,
    jobs: mpsc::Receiver<Job>,
    /// `None` while a fit runs off the task.
    tracker: Option<Tracker>,
    pub(super) fit: Option<Fit>,
    pub(super) fitted_m: Option<Vec<Point3<f64>>>,
    pub(super) frame: Option<ReceivedCloud>,
    /// When the latest frame arrived.
    pub(super) frame_at: Option<Instant>,
    /// The exam flow of the session (a new one per session).
    pub(super) flow: ExamFlow,
    /// Bumped by a re-fit and a new session: fits of older generations are dropped.
    fit_generation: u64,
    /// Bumped by every connection attempt and by a disconnect.
    attempt: u64,
    /// The last frame's fit failed (its fault is logged once per run of failures).
    fit_failing: bool,
    pub(super) statuses: HashMap<String, TargetStatus>,
    last_force_s: f64,
}

impl Engine {
    pub(super) fn new(options: BackendOptions, shared: Arc<Shared>) -> Engine {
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
            frame_at: None,
            flow: ExamFlow::new(FlowConfig::window()),
            fit_generation: 0,
            attempt: 0,
            fit_failing: false,
            statuses: HashMap::new(),
            last_force_s: f64::NEG_INFINITY,
        };
        match tracker {
            Ok(tracker) => engine.tracker = Some(tracker),
            Err(e) => engine.log_fault(format!("the torso model cannot be fitted: {e}")),
        }
        engine.publish();
        engine
    }

    pub(super) async fn run(&mut self, mut commands: mpsc::Receiver<Issued>) {
        let mut link_refresh = tokio::time::interval(LINK_REFRESH);
        let mut publish = tokio::time::interval(PUBLISH);
        publish.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        let mut dirty = false;
        loop {
            let deadline = self.flow.poll_timeout();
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
                () = flow_timer(deadline) => self.flow_timeout(),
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

    pub(super) fn publish(&mut self) {
        self.view.now_s = self.now_s();
        self.view.fit_approved = self.flow.fit_approved();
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

    pub(super) fn log(&mut self, text: String) {
        tracing::info!("{text}");
        self.push_log(text, false);
    }

    pub(super) fn log_fault(&mut self, text: String) {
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
                self.end_flow("the operator disconnected");
                if let Some(live) = self.live.take() {
                    live.close().await;
                }
                self.clouds = None;
                self.reset_session();
                self.view.connection.phase = Phase::Disconnected;
                self.log("session closed".into());
            }
            Command::Refit => {
                self.flow.refit();
                self.new_fit_generation();
                self.apply_flow();
            }
            Command::SelectProtocol(protocol) => self.view.protocol = protocol,
            Command::ApproveFit
            | Command::PlanTarget(_)
            | Command::PlanPicked { .. }
            | Command::ApprovePlan { .. }
            | Command::DiscardPlan
            | Command::Retract
            | Command::Abort
            | Command::EStop
            | Command::ClearEStop => self.exam_command(source, command),
        }
    }

    fn reset_session(&mut self) {
        self.view.connection = ConnectionView {
            ambulances_seen: std::mem::take(&mut self.view.connection.ambulances_seen),
            ..Default::default()
        };
        self.view.cloud = None;
        self.view.fit = None;
        self.view.plan = None;
        self.view.execution = None;
        self.view.robot = RobotView {
            cap_n: self.view.robot.cap_n,
            ..Default::default()
        };
        self.frame = None;
        self.frame_at = None;
        self.statuses.clear();
        self.new_fit_generation();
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
                        "connected to {} ({}) as {}; its arm: {}, probe {}",
                        ack.ambulance_id,
                        ack.software_version,
                        ack.granted_role,
                        ack.ambulance.arm.model,
                        ack.ambulance.probe.model
                    ));
                }
                self.view.robot.cap_n = live.cap_n;
                self.view.connection.phase = Phase::Connected;
                // The autopilot stands in for the operator only on the simulated ambulance.
                self.flow = ExamFlow::new(FlowConfig {
                    allow_autopilot: self.view.connection.loopback,
                    ..FlowConfig::window()
                });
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
            Job::Planned(result) => self.planned(result),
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
        // The flow withdraws an approval whose fit stopped being trustworthy (and logs it).
        self.flow.fit_updated(&fit.quality);
        self.apply_flow();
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
        self.view.connection.cloud_quality = frame.meta.quality.clone();
        self.view.connection.uplink_budget = frame.meta.budget.clone();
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

    /// One session event: the flow takes it first (the exam's sequence, its log lines for
    /// faults, refusals and the link); what is shown of the arm is kept here.
    fn handle_event(&mut self, event: MasterEvent) {
        if let Some(live) = self.live.as_mut() {
            let flow = &mut self.flow;
            let _ = live.console.act(|session, now| {
                flow.handle_event(now, &event, session);
                Ok(())
            });
        }
        self.apply_flow();
        match event {
            MasterEvent::RobotState(state) => {
                let tip = isometry_from_pose(&state.robot_base_from_probe_tip);
                self.view.robot.robot_base_from_probe_tip = Some(tip);
                self.view.robot.mode = Some(state.mode);
                self.track_progress(&tip, state.mode);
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
            }
            MasterEvent::PeerLost { .. } => self.view.connection.peer_lost = true,
            MasterEvent::PeerRecovered => self.view.connection.peer_lost = false,
            MasterEvent::Acked { seq, command } => {
                tracing::debug!(seq, command, "acknowledged");
            }
            MasterEvent::Nacked { .. }
            | MasterEvent::Fault(_)
            | MasterEvent::AwaitingApproval { .. }
            | MasterEvent::Connected(_)
            | MasterEvent::Rejected(_)
            | MasterEvent::HandshakeTimedOut
            | MasterEvent::ProtocolViolation(_) => {}
        }
    }

    /// One of the flow's deadlines is due.
    fn flow_timeout(&mut self) {
        if let Some(live) = self.live.as_mut() {
            let flow = &mut self.flow;
            let _ = live.console.act(|session, now| {
                flow.handle_timeout(now, session);
                Ok(())
            });
        }
        self.apply_flow();
    }

    /// The session is over for the flow: what was in progress ends (and is shown so).
    fn end_flow(&mut self, why: &str) {
        self.flow.session_ended(why);
        self.apply_flow();
    }

    async fn session_failed(&mut self, why: String) {
        self.log_fault(format!("the session ended: {why}"));
        self.end_flow(&why);
        if let Some(live) = self.live.take() {
            live.close().await;
        }
        self.clouds = None;
        self.reset_session();
        self.view.connection.phase = Phase::Failed(why);
    }
}

/// Sleeps until the flow's next deadline; never resolves without one.
async fn flow_timer(deadline: Option<Instant>) {
    match deadline {
        Some(at) => tokio::time::sleep_until(tokio::time::Instant::from_std(at)).await,
        None => std::future::pending().await,
    }
}
