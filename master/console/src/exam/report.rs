//! The headless exam's JSON report. Field names are an interface: scripts read
//! `auto_approved`, `targets[].{name, reached, position_error_mm, axis_error_deg,
//! max_force_n}`, `fit.{rms_mm, modes, update_ms_p50, update_ms_p99}` and
//! `stream.{rate_hz, latency_ms_p50, latency_ms_p99, mbit_per_s}`. Extend, never rename.

use serde::Serialize;

/// The whole report.
#[derive(Debug, Clone, Serialize)]
pub struct ExamReport {
    /// The protocol examined (`fast`, `lung`, `cardiac`).
    pub protocol: String,
    /// Every approval was given by the program (headless loopback), not by a person.
    pub auto_approved: bool,
    /// One entry per target of the protocol, in exam order.
    pub targets: Vec<TargetReport>,
    /// The shape-model fit.
    pub fit: FitReport,
    /// The point-cloud stream as the console received it.
    pub stream: StreamSummary,
    /// What the errors are measured against.
    pub ground_truth: String,
}

/// One exam target.
#[derive(Debug, Clone, Serialize)]
pub struct TargetReport {
    /// The landmark's name in the model (e.g. `fast_ruq`).
    pub name: String,
    /// The probe touched the skin and held contact.
    pub reached: bool,
    /// Planned landing point to the true target on the simulated body, millimetres
    /// (`null` when the patient has no ground truth, e.g. a foreign OBJ, or no plan).
    pub position_error_mm: Option<f64>,
    /// `position_error_mm` along the true skin (where on the body the probe lands),
    /// millimetres. Breathing moves the skin mostly along its normal, which the force
    /// loop takes up, so this is the part that decides the view.
    pub across_error_mm: Option<f64>,
    /// `position_error_mm` along the true outward normal, millimetres (+: the planned
    /// point lies outside the skin).
    pub depth_error_mm: Option<f64>,
    /// Planned probe axis to the true inward surface normal at the true target, degrees.
    pub axis_error_deg: Option<f64>,
    /// Largest axial contact force reported while holding, newtons.
    pub max_force_n: Option<f64>,
    /// Median axial contact force while holding, newtons.
    pub median_force_n: Option<f64>,
    /// Least clearance of the plan's probe body to the fitted model and live cloud, mm.
    pub plan_clearance_mm: Option<f64>,
    /// Least clearance of the plan's probe body to the true surface, mm.
    pub true_clearance_mm: Option<f64>,
    /// The plan's hash the approval named.
    pub plan_hash: Option<String>,
    /// How many of the landing patch's 9 points came from the fitted surface because the
    /// cameras did not see the skin there (the arm in the way); 0 when all were seen.
    pub hidden_patch_points: Option<usize>,
    /// Why the target was not reached (plan refused, robot fault), if it was not.
    pub problem: Option<String>,
    /// `reached`; `refused`: the console declined to plan it (no clear, reachable path
    /// or no surface normal there; nothing moved); `failed`: a plan was sent and did not
    /// end in contact (a fault, the ambulance's refusal, no contact).
    pub outcome: Outcome,
}

impl TargetReport {
    /// The report of a target nothing was done for yet: refused, no figures.
    pub fn refused(name: &str) -> TargetReport {
        TargetReport {
            name: name.to_owned(),
            reached: false,
            position_error_mm: None,
            across_error_mm: None,
            depth_error_mm: None,
            axis_error_deg: None,
            max_force_n: None,
            median_force_n: None,
            plan_clearance_mm: None,
            true_clearance_mm: None,
            plan_hash: None,
            hidden_patch_points: None,
            problem: None,
            outcome: Outcome::Refused,
        }
    }
}

/// How one target ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Landed and held contact.
    Reached,
    /// Not planned: the planner refused it with a reason; the robot did not move for it.
    Refused,
    /// Planned and sent, but it did not end in held contact.
    Failed,
}

/// The fit's figures.
#[derive(Debug, Clone, Serialize)]
pub struct FitReport {
    /// RMS residual of the fit's front correspondences at the last update, millimetres.
    pub rms_mm: f64,
    /// RMS distance of the final fit's anterior torso to the true skin when its cloud was
    /// captured (so breathing does not count), millimetres (`null` without ground truth).
    pub true_rms_mm: Option<f64>,
    /// Shape modes in the model.
    pub modes: usize,
    /// Share of the front model vertices with a correspondence at the last update.
    pub inlier_share: f64,
    /// The last fit was trustworthy.
    pub trustworthy: bool,
    /// Tracker updates run.
    pub updates: usize,
    /// Median tracker update time, milliseconds (wall clock, in this process).
    pub update_ms_p50: f64,
    /// 99th-percentile tracker update time, milliseconds.
    pub update_ms_p99: f64,
    /// The first (acquisition) fit's time, milliseconds.
    pub acquire_ms: f64,
}

/// The stream's figures.
#[derive(Debug, Clone, Serialize)]
pub struct StreamSummary {
    /// Frames the console decoded (it takes the newest when it needs one).
    pub frames: u64,
    /// The stream's rate as it arrives at the console, frames per second.
    pub rate_hz: f64,
    /// Capture-to-arrival latency over every arriving frame, median, milliseconds.
    pub latency_ms_p50: f64,
    /// Capture-to-arrival latency, 99th percentile, milliseconds.
    pub latency_ms_p99: f64,
    /// The stream's bandwidth as it arrives, megabits per second.
    pub mbit_per_s: f64,
    /// Points per decoded frame (mean).
    pub points_per_frame: f64,
    /// Frames that arrived.
    pub received: u64,
    /// Frames that arrived and were replaced by a newer one before the console read them.
    pub superseded: u64,
    /// Gaps in the arriving sequence numbers (frames lost on the way).
    pub missed: u64,
    /// Capture-to-decoded latency (how old a frame is when used), median, milliseconds.
    pub decoded_latency_ms_p50: f64,
}
