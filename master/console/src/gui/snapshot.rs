//! What the backend publishes for the UI to draw: one [`Snapshot`] of the session, the
//! stream, the fit, the targets, the plan and the robot. The UI reads a copy each frame
//! (the large arrays are shared, not copied) and never writes it.

use std::collections::VecDeque;
use std::sync::{Arc, Condvar, Mutex, MutexGuard, PoisonError};
use std::time::Duration;

use nalgebra::Isometry3;
use teleecho_cloud::{CloudQuality, UplinkBudgetMeta};
use teleecho_master_core::StreamReport;
use teleecho_master_core::plan::PlanSummary;
use teleecho_master_core::shape::Protocol;
use teleecho_protocol::{PlanHash, PlanId, RobotMode, Role};

/// Log lines kept for the UI.
pub const LOG_LINES: usize = 400;
/// Seconds of force history kept for the plot.
pub const FORCE_WINDOW_S: f64 = 30.0;

/// Where the session is.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Phase {
    /// No session.
    #[default]
    Disconnected,
    /// Starting a loopback ambulance or connecting; what is happening.
    Connecting(String),
    /// In session.
    Connected,
    /// The last attempt or the session failed; why.
    Failed(String),
}

/// The connection panel's figures.
#[derive(Debug, Clone, Default)]
pub struct ConnectionView {
    /// Where the session is.
    pub phase: Phase,
    /// Whether the ambulance is the in-process simulation.
    pub loopback: bool,
    /// The ambulance's name.
    pub ambulance: Option<String>,
    /// Its software version.
    pub software: Option<String>,
    /// The role the ambulance granted us.
    pub role: Option<Role>,
    /// Round-trip time of the heartbeats, milliseconds.
    pub rtt_ms: Option<f64>,
    /// Age of the ambulance's last heartbeat, milliseconds.
    pub heartbeat_age_ms: Option<f64>,
    /// Whether the ambulance counts as lost right now.
    pub peer_lost: bool,
    /// The point-cloud stream so far.
    pub stream: Option<StreamReport>,
    /// The last frame's quality (points, voxel, step), from its metadata.
    pub cloud_quality: Option<CloudQuality>,
    /// The ambulance's uplink budget as of the last frame, from its metadata.
    pub uplink_budget: Option<UplinkBudgetMeta>,
    /// Ambulances of the fleet seen online (liveliness), from the last listing.
    pub ambulances_seen: Vec<String>,
}

/// The latest point cloud, robot base frame.
#[derive(Debug, Clone)]
pub struct CloudView {
    /// The points, metres.
    pub points_m: Arc<Vec<[f32; 3]>>,
    /// The cameras' colour per point, if the stream carries colour.
    pub colours: Option<Arc<Vec<[u8; 3]>>>,
    /// Increases with every new frame.
    pub version: u64,
    /// The frame's sequence number.
    pub sequence: u64,
}

/// The latest fit.
#[derive(Debug, Clone)]
pub struct FitView {
    /// RMS residual, millimetres.
    pub rms_mm: f64,
    /// Share of front vertices with a correspondence.
    pub inlier_share: f64,
    /// Whether it may be used.
    pub trustworthy: bool,
    /// Why not, when not.
    pub reason: Option<String>,
    /// Shape parameters in standard deviations of their modes.
    pub params_sd: Vec<f64>,
    /// The fitted torso's vertices, robot base frame, metres.
    pub vertices_m: Arc<Vec<[f32; 3]>>,
    /// Increases with every fit.
    pub version: u64,
    /// The model frame in the robot base frame (the patient's axes).
    pub robot_base_from_model: Isometry3<f64>,
    /// The last update's time, milliseconds.
    pub update_ms: f64,
    /// Fits made since the session started.
    pub updates: u64,
}

/// Where a target is in the exam.
#[derive(Debug, Clone, PartialEq)]
pub enum TargetStatus {
    /// Not visited.
    Open,
    /// A plan is being made.
    Planning,
    /// A plan was proposed and awaits approval.
    Proposed,
    /// The approved plan runs.
    Executing,
    /// The probe reached it and retracted.
    Reached,
    /// The planner refused it; why.
    Refused(String),
    /// The landing stopped; why.
    Failed(String),
}

impl TargetStatus {
    /// Short text for the list.
    pub fn label(&self) -> String {
        match self {
            TargetStatus::Open => "open".into(),
            TargetStatus::Planning => "planning…".into(),
            TargetStatus::Proposed => "plan awaits approval".into(),
            TargetStatus::Executing => "executing".into(),
            TargetStatus::Reached => "reached".into(),
            TargetStatus::Refused(why) => format!("refused: {why}"),
            TargetStatus::Failed(why) => format!("failed: {why}"),
        }
    }
}

/// One exam target.
#[derive(Debug, Clone)]
pub struct TargetView {
    /// The landmark's name.
    pub name: String,
    /// Where it is on the current fit, robot base frame, metres.
    pub position_m: Option<[f32; 3]>,
    /// Its status.
    pub status: TargetStatus,
}

/// A plan shown to the operator.
#[derive(Debug, Clone)]
pub struct PlanView {
    /// Its id.
    pub plan_id: PlanId,
    /// Its hash, which the approval names.
    pub hash: PlanHash,
    /// What it goes to.
    pub target: String,
    /// The summary the operator approves.
    pub summary: PlanSummary,
    /// The probe tip along the path, robot base frame, metres.
    pub path_m: Vec<[f32; 3]>,
    /// The tip's clearance from the patient at each path point, metres.
    pub clearance_m: Vec<f64>,
    /// The landing pose (robot base from probe tip).
    pub robot_base_from_goal: Isometry3<f64>,
    /// Contact force setpoint, newtons.
    pub contact_force_n: f64,
    /// The ambulance holds it (checked against its envelope) and it may be approved.
    pub held: bool,
    /// The approval was sent.
    pub approved: bool,
}

/// The approved plan running on the ambulance.
#[derive(Debug, Clone)]
pub struct ExecutionView {
    /// The plan.
    pub plan_id: PlanId,
    /// Its target.
    pub target: String,
    /// 0 at the start, 1 in contact.
    pub progress: f64,
    /// What it is doing, for the operator.
    pub stage: String,
    /// Whether the probe has touched the skin.
    pub contact: bool,
}

/// The robot panel.
#[derive(Debug, Clone, Default)]
pub struct RobotView {
    /// The arm's mode.
    pub mode: Option<RobotMode>,
    /// Whether an emergency stop is latched.
    pub estop_latched: bool,
    /// The probe tip pose, robot base frame.
    pub robot_base_from_probe_tip: Option<Isometry3<f64>>,
    /// Axial force over the last [`FORCE_WINDOW_S`]: (seconds since the backend started,
    /// newtons).
    pub force_history: VecDeque<[f64; 2]>,
    /// The latest axial force, newtons.
    pub force_n: Option<f64>,
    /// The running plan's contact force setpoint, newtons.
    pub setpoint_n: Option<f64>,
    /// The ambulance's force cap, newtons (its default envelope).
    pub cap_n: f64,
}

/// A log line.
#[derive(Debug, Clone, PartialEq)]
pub struct LogLine {
    /// Seconds since the backend started.
    pub at_s: f64,
    /// A fault or refusal (shown in the faults list too).
    pub fault: bool,
    /// What happened.
    pub text: String,
}

/// Everything the UI shows.
#[derive(Debug, Clone, Default)]
pub struct Snapshot {
    /// Increases with every change.
    pub version: u64,
    /// Seconds since the backend started, at this snapshot.
    pub now_s: f64,
    /// The connection.
    pub connection: ConnectionView,
    /// The latest cloud.
    pub cloud: Option<CloudView>,
    /// The latest fit.
    pub fit: Option<FitView>,
    /// The model's triangles (for drawing the fit).
    pub triangles: Arc<Vec<[u32; 3]>>,
    /// The operator approved the fit.
    pub fit_approved: bool,
    /// The protocol shown.
    pub protocol: Protocol,
    /// Its targets.
    pub targets: Vec<TargetView>,
    /// The plan shown, if any.
    pub plan: Option<PlanView>,
    /// The plan running, if any.
    pub execution: Option<ExecutionView>,
    /// The robot.
    pub robot: RobotView,
    /// The log, oldest first.
    pub log: VecDeque<LogLine>,
}

/// The snapshot shared between the backend (writer) and the UI (reader), with a signal on
/// every change so a test can wait for one instead of sleeping.
#[derive(Debug, Default)]
pub struct Shared {
    snapshot: Mutex<Snapshot>,
    changed: Condvar,
}

impl Shared {
    /// A copy of the latest snapshot.
    pub fn snapshot(&self) -> Snapshot {
        self.lock().clone()
    }

    /// Replaces the snapshot (bumping its version) and wakes the waiters; returns the new
    /// version.
    pub fn publish(&self, mut snapshot: Snapshot) -> u64 {
        let mut guard = self.lock();
        snapshot.version = guard.version + 1;
        let version = snapshot.version;
        *guard = snapshot;
        drop(guard);
        self.changed.notify_all();
        version
    }

    /// Blocks until the version exceeds `seen` or `timeout` passes; returns the latest
    /// version.
    pub fn wait_newer(&self, seen: u64, timeout: Duration) -> u64 {
        let guard = self.lock();
        let (guard, _) = self
            .changed
            .wait_timeout_while(guard, timeout, |s| s.version <= seen)
            .unwrap_or_else(PoisonError::into_inner);
        guard.version
    }

    fn lock(&self) -> MutexGuard<'_, Snapshot> {
        self.snapshot.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use nalgebra::Point3;
    use teleecho_master_core::plan::PlanSummary;

    /// A plan held by the ambulance, as the backend shows it.
    pub(crate) fn held_plan(id: u64) -> PlanView {
        PlanView {
            plan_id: PlanId(id),
            hash: PlanHash([id as u8; 32]),
            target: "fast_subxiphoid".into(),
            summary: PlanSummary {
                length_m: 0.3,
                duration_s: 3.0,
                min_clearance_m: 0.04,
                middle_m: Point3::origin(),
                radius_m: 0.2,
                waypoints: 2,
                hash: PlanHash([id as u8; 32]),
            },
            path_m: vec![[0.0; 3], [0.1, 0.0, 0.0]],
            clearance_m: vec![0.05, 0.04],
            robot_base_from_goal: Isometry3::identity(),
            contact_force_n: 5.0,
            held: true,
            approved: false,
        }
    }

    #[test]
    fn a_waiter_wakes_on_a_publish_and_gives_up_at_its_timeout() {
        let shared = Arc::new(Shared::default());
        assert_eq!(shared.wait_newer(0, Duration::from_millis(20)), 0);
        let publisher = Arc::clone(&shared);
        let thread = std::thread::Builder::new()
            .name("publisher".into())
            .spawn(move || {
                publisher.publish(Snapshot::default());
            })
            .unwrap();
        assert_eq!(shared.wait_newer(0, Duration::from_secs(30)), 1);
        thread.join().unwrap();
        assert_eq!(shared.snapshot().version, 1);
    }
}
