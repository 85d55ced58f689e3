//! One target of the headless exam: its goal on the fit, the plan (the planning job both
//! the window and the exam run), the exam flow through the ambulance with the autopilot
//! approving, and the target's report, held against the patient's truth when the
//! ambulance knows it.

use nalgebra::Vector3;
use teleecho_master_core::fit::Fit;
use teleecho_master_core::flow::{Approver, ExamFlow, Outcome as FlowOutcome};
use teleecho_master_core::plan::{
    ObstacleSet, PlannerConfig, TargetGoal, isometry_from_pose, min_plan_clearance_m,
};
use teleecho_master_core::shape::{ModelLandmark, TorsoModel};
use teleecho_robot_model::RobotModel;

use super::ExamOptions;
use super::report::{Outcome, TargetReport};
use crate::Console;
use crate::local::GroundTruth;
use crate::planning::{PlanRequest, Planned};
use crate::stream::ReceivedCloud;
use crate::unattended::{self, VisitError};

/// What one target is planned from.
pub(super) struct Scene<'a> {
    /// The ambulance's arm, probe and mount (its `HelloAck`).
    pub robot: &'a RobotModel,
    /// The torso model.
    pub model: &'a TorsoModel,
    /// The latest fit.
    pub fit: &'a Fit,
    /// The latest cloud frame.
    pub frame: &'a ReceivedCloud,
    /// The patient's truth, if the ambulance knows it.
    pub truth: Option<&'a dyn GroundTruth>,
}

/// Plans, approves (as the autopilot) and follows one target through `flow`.
pub(super) async fn visit(
    console: &mut Console,
    flow: &mut ExamFlow,
    scene: &Scene<'_>,
    landmark: &ModelLandmark,
    options: &ExamOptions,
    out: &mut impl std::io::Write,
) -> anyhow::Result<TargetReport> {
    let mut report = TargetReport::refused(&landmark.name);
    let shape = &scene.model.model;
    let fitted = scene.fit.shape_in_robot_base(shape)?;
    let goal = match TargetGoal::landmark(scene.fit, scene.model, landmark) {
        Ok(goal) => goal,
        Err(refusal) => {
            writeln!(out, "{}: no goal on the fit: {refusal}", landmark.name)?;
            report.problem = Some(format!("no goal on the fit: {refusal}"));
            return Ok(report);
        }
    };
    let (label, cloud_m, triangles, arm) = (
        format!("{} {}", options.protocol.as_str(), landmark.name),
        scene.frame.cloud.points_m.clone(),
        shape.triangles.clone(),
        scene.robot.arm,
    );
    let plan = move |ticket: teleecho_master_core::flow::PlanTicket| {
        let request = PlanRequest {
            goal,
            plan_id: ticket.plan_id,
            label,
            state: ticket.state,
            cloud_m,
            fitted_m: fitted,
            triangles,
            arm,
        };
        request
            .run()
            .map(|planned| (planned.landing.plan.clone(), planned))
            .map_err(|refusal| refusal.to_string())
    };
    let approver = Approver::Autopilot(options.operator.clone());
    let visit = match unattended::visit(console, flow, &landmark.name, &approver, plan, out).await {
        Ok(visit) => visit,
        Err(VisitError::Console(e)) => return Err(e.into()),
        Err(other) => {
            writeln!(out, "{}: {other}", landmark.name)?;
            report.problem = Some(other.to_string());
            return Ok(report);
        }
    };
    if let Some(planned) = &visit.planned {
        describe_plan(&mut report, planned, landmark, out)?;
        if let Some(truth) = scene.truth {
            let truth_figures = held_against_truth(planned, landmark, truth);
            report.true_clearance_mm =
                unattended::drive(console, flow, tokio::task::spawn_blocking(truth_figures.1))
                    .await??
                    .map(|m| m * 1e3);
            truth_figures.0.apply(&mut report);
        }
    }
    let outcome = visit.outcome;
    report.max_force_n = outcome.max_force_n();
    report.median_force_n = outcome.median_force_n();
    report.plan_hash = outcome.hash.map(|h| h.to_string());
    report.reached = outcome.outcome == FlowOutcome::Reached;
    report.outcome = match (&outcome.outcome, outcome.hash) {
        (FlowOutcome::Reached, _) => Outcome::Reached,
        // Refused before anything was sent: the planner's reason, nothing moved.
        (FlowOutcome::Refused(_), None) => Outcome::Refused,
        // A plan that was sent and did not end in contact is a failure of the exam.
        _ => Outcome::Failed,
    };
    report.problem = match outcome.outcome {
        FlowOutcome::Reached => None,
        FlowOutcome::Refused(why) | FlowOutcome::Failed(why) | FlowOutcome::Aborted(why) => {
            writeln!(out, "{}: {why}", landmark.name)?;
            Some(why)
        }
    };
    Ok(report)
}

/// The plan's own figures: clearance, hash, the landing patch's hidden points.
fn describe_plan(
    report: &mut TargetReport,
    planned: &Planned,
    landmark: &ModelLandmark,
    out: &mut impl std::io::Write,
) -> std::io::Result<()> {
    let summary = &planned.landing.summary;
    report.plan_clearance_mm = Some(summary.min_clearance_m * 1e3);
    let hidden = planned.landing.landing.hidden_points;
    report.hidden_patch_points = Some(hidden);
    if hidden > 0 {
        writeln!(
            out,
            "{}: {hidden} of the landing patch's 9 points hidden from the cameras, taken from the fitted surface",
            landmark.name
        )?;
    }
    writeln!(
        out,
        "{}: plan {} ({} waypoints, {:.2} s, clearance {:.1} mm)",
        landmark.name,
        planned.landing.plan.plan_id,
        summary.waypoints,
        summary.duration_s,
        summary.min_clearance_m * 1e3
    )
}

/// The landing's errors against the true landmark.
#[derive(Debug, Default)]
struct TruthErrors {
    position_error_mm: Option<f64>,
    across_error_mm: Option<f64>,
    depth_error_mm: Option<f64>,
    axis_error_deg: Option<f64>,
}

impl TruthErrors {
    fn apply(self, report: &mut TargetReport) {
        report.position_error_mm = self.position_error_mm;
        report.across_error_mm = self.across_error_mm;
        report.depth_error_mm = self.depth_error_mm;
        report.axis_error_deg = self.axis_error_deg;
    }
}

/// Where the plan lands against the true landmark (split into across the skin and along
/// its true normal), and a job computing the plan's least clearance from the true skin
/// over the breath (seconds of CPU: run it off the async task).
fn held_against_truth(
    planned: &Planned,
    landmark: &ModelLandmark,
    truth: &dyn GroundTruth,
) -> (TruthErrors, impl FnOnce() -> Option<f64> + Send + 'static) {
    let goal = isometry_from_pose(&planned.landing.plan.robot_base_from_goal);
    let mut errors = TruthErrors::default();
    if let Some((point, outward_true)) = truth.landmark(landmark) {
        let error_m = goal.translation.vector - point.coords;
        let depth_m = error_m.dot(&outward_true);
        errors.position_error_mm = Some(error_m.norm() * 1e3);
        errors.depth_error_mm = Some(depth_m * 1e3);
        errors.across_error_mm = Some((error_m - outward_true * depth_m).norm() * 1e3);
        let axis = goal.rotation * Vector3::z();
        errors.axis_error_deg = Some(axis.angle(&-outward_true).to_degrees());
    }
    let (meshes, plan, probe) = (
        truth.meshes().to_vec(),
        planned.landing.plan.clone(),
        PlannerConfig::default().probe,
    );
    let clearance = move || {
        meshes
            .iter()
            .map(|mesh| {
                let surface = ObstacleSet::from_mesh(&mesh.vertices_m, &mesh.triangles);
                min_plan_clearance_m(&plan, &surface, &probe, 0.005, 0.1)
            })
            .reduce(f64::min)
    };
    (errors, clearance)
}
