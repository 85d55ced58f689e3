//! The operator's exam acts through the session's [`ExamFlow`], and what the flow reports
//! turned into the snapshot: the registration, a target or a picked point planned off the
//! task, the plan on show, its approval, the stops, the running plan's progress and each
//! target's end. The flow decides the sequence; this file only draws it.

use nalgebra::{Isometry3, Point3, Vector3};
use teleecho_link::clock;
use teleecho_master_core::flow::{
    Approver, FlowError, FlowOutput, LogLine, Outcome, PlanFate, PlanTicket, TargetOutcome,
};
use teleecho_master_core::plan::{ObstacleSet, TargetGoal, isometry_from_pose};
use teleecho_protocol::{CommandBody, RobotMode};

use super::engine::{Engine, Job, PlanResult};
use crate::gui::command::{Command, Source};
use crate::gui::snapshot::{ExecutionView, PlanView, TargetStatus};
use crate::planning::PlanRequest;

/// Plans are made only on a cloud frame younger than this.
const MAX_FRAME_AGE: std::time::Duration = std::time::Duration::from_secs(1);
/// A picked point farther than this from the fitted surface is refused, metres.
const MAX_PICK_OFF_SURFACE_M: f64 = 0.01;

impl Engine {
    /// The operator's acts on the exam (all through the flow but the e-stop release).
    pub(super) fn exam_command(&mut self, source: Source, command: Command) {
        let approver = self.approver(source);
        let what = match &command {
            Command::ApproveFit => "approve the registration",
            Command::ApprovePlan { .. } => "approve the plan",
            Command::DiscardPlan => "discard the plan",
            Command::Retract => "retract",
            Command::Abort => "abort",
            Command::EStop => "e-stop",
            _ => "act",
        };
        let done = match command {
            Command::ApproveFit => self
                .flow
                .approve_fit(&approver)
                .map(|()| None)
                .map_err(anyhow::Error::from),
            Command::PlanTarget(name) => {
                self.plan_target(&name);
                Ok(None)
            }
            Command::PlanPicked {
                point_m,
                outward_normal,
            } => {
                self.plan_picked(point_m, outward_normal);
                Ok(None)
            }
            Command::ApprovePlan { plan_id, hash } => {
                let shown = self
                    .view
                    .plan
                    .as_ref()
                    .is_some_and(|p| p.plan_id == plan_id && p.hash == hash && p.held);
                if shown {
                    self.with_flow(|flow, session, now| {
                        flow.approve(now, plan_id, hash, approver.clone(), session)
                    })
                    .map(Some)
                } else {
                    Err(anyhow::anyhow!(
                        "approval of {plan_id} ignored: it is not the plan on show, awaiting approval"
                    ))
                }
            }
            Command::DiscardPlan => self
                .with_flow(|flow, session, _| flow.discard(session))
                .map(Some),
            Command::Retract => self
                .with_flow(|flow, session, now| flow.retract(now, session))
                .map(Some),
            Command::Abort => self
                .with_flow(|flow, session, now| flow.abort(now, session))
                .map(Some),
            Command::EStop => {
                let reason = format!("{} e-stop on the console", source.as_str());
                self.with_flow(|flow, session, now| flow.estop(now, &reason, session))
                    .map(Some)
            }
            Command::ClearEStop => {
                self.send("clear the e-stop", CommandBody::EStopClear);
                Ok(None)
            }
            other => {
                tracing::debug!(?other, "not an exam command");
                Ok(None)
            }
        };
        if let Err(e) = done {
            self.log_fault(format!("cannot {what}: {e}"));
        }
        self.apply_flow();
    }

    /// Who acts: the operator (a person, at the window or a device), or the autopilot
    /// standing in for them (the flow refuses its approvals but on the simulated
    /// ambulance).
    fn approver(&self, source: Source) -> Approver {
        match source {
            Source::Autopilot => Approver::Autopilot(self.options.operator.clone()),
            Source::Operator | Source::Device => Approver::Operator(self.options.operator.clone()),
        }
    }

    /// Runs `act` on the flow with the session, or fails without one.
    fn with_flow<T>(
        &mut self,
        act: impl FnOnce(
            &mut teleecho_master_core::flow::ExamFlow,
            &mut teleecho_master_core::MasterSession,
            std::time::Instant,
        ) -> Result<T, FlowError>,
    ) -> anyhow::Result<T> {
        let Some(live) = self.live.as_mut() else {
            return Err(FlowError::NotConnected.into());
        };
        let flow = &mut self.flow;
        Ok(live
            .console
            .act(|session, now| Ok(act(flow, session, now)))??)
    }

    /// Sends a command outside the exam's sequence (releasing an e-stop).
    fn send(&mut self, what: &str, body: CommandBody) {
        let Some(live) = self.live.as_mut() else {
            self.log_fault(format!("cannot {what}: not connected"));
            return;
        };
        if let Err(e) = live.console.act(|session, _| session.command(body)) {
            self.log_fault(format!("cannot {what}: {e}"));
        }
    }

    /// What a plan needs besides the goal, if the shell can plan now (connected, a fit
    /// and a fresh cloud frame); the flow checks the rest when the goal is chosen.
    fn plan_inputs(&mut self) -> Option<(teleecho_master_core::fit::Fit, Vec<Point3<f64>>)> {
        let problem = if self.live.is_none() {
            Some("not connected")
        } else if self.fit.is_none() || self.frame.is_none() {
            Some("no fit or cloud yet")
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
        Some((self.fit.clone()?, self.fitted_m.clone()?))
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
        let Some((fit, fitted_m)) = self.plan_inputs() else {
            return;
        };
        match TargetGoal::landmark(&fit, &self.options.model, &landmark) {
            Ok(goal) => self.spawn_plan(goal, fitted_m),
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
        let Some((fit, fitted_m)) = self.plan_inputs() else {
            return;
        };
        // The point must lie on this fit's surface (not a stale pick from an earlier fit).
        let surface = ObstacleSet::from_mesh(&fitted_m, &self.options.model.model.triangles);
        let off_m = surface.distance_m(&point, 0.1);
        if off_m > MAX_PICK_OFF_SURFACE_M {
            self.log_fault(format!(
                "the picked point is {:.0} mm off the fitted surface: pick it again",
                off_m * 1e3
            ));
            return;
        }
        match TargetGoal::picked(&fit, point, normal.normalize()) {
            Ok(goal) => self.spawn_plan(goal, fitted_m),
            Err(refusal) => self.log_fault(format!("picked point: {refusal}")),
        }
    }

    /// Asks the flow for a plan of `goal` and makes it off the task from the state the
    /// flow gave; the result comes back as a job.
    fn spawn_plan(&mut self, goal: TargetGoal, fitted_m: Vec<Point3<f64>>) {
        let Some(live) = self.live.as_mut() else {
            return;
        };
        let arm = live.arm;
        let flow = &mut self.flow;
        let chosen = live
            .console
            .act(|session, _| Ok(flow.choose(&goal.name, session)));
        let PlanTicket { plan_id, state } = match chosen {
            Ok(Ok(ticket)) => ticket,
            Ok(Err(e)) => {
                self.log_fault(format!("cannot plan: {e}"));
                return;
            }
            Err(e) => {
                self.log_fault(format!("cannot plan: {e}"));
                return;
            }
        };
        let Some(cloud_m) = self.frame.as_ref().map(|f| f.cloud.points_m.clone()) else {
            return;
        };
        let target = goal.name.clone();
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
            let _ = jobs.blocking_send(Job::Planned(PlanResult {
                plan_id,
                target,
                result,
            }));
        });
        self.apply_flow();
    }

    /// A plan came back: the flow proposes it (or drops it, if it is stale), and the plan
    /// goes on show with its path.
    pub(super) fn planned(&mut self, made: PlanResult) {
        let PlanResult {
            plan_id,
            target,
            result,
        } = made;
        let plan = result
            .as_ref()
            .map(|planned| planned.landing.plan.clone())
            .map_err(Clone::clone);
        let fate =
            self.with_flow(|flow, session, now| Ok(flow.planned(now, plan_id, plan, session)));
        if let Err(e) = &fate {
            self.log_fault(format!("{target}: the plan could not be handed on: {e}"));
        }
        if let (Ok(PlanFate::Proposed(hash)), Ok(planned)) = (fate, result) {
            self.view.plan = Some(PlanView {
                plan_id,
                hash,
                target,
                summary: planned.landing.summary,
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
                robot_base_from_goal: isometry_from_pose(
                    &planned.landing.plan.robot_base_from_goal,
                ),
                contact_force_n: planned.landing.plan.contact_force_n,
                held: false,
                approved: false,
            });
        }
        self.apply_flow();
    }

    /// Drains what the flow reports into the snapshot and the log.
    pub(super) fn apply_flow(&mut self) {
        while let Some(output) = self.flow.poll_output() {
            match output {
                FlowOutput::PlanRequested { target, .. } => {
                    self.statuses.insert(target, TargetStatus::Planning);
                }
                FlowOutput::Proposed { target, .. } => {
                    self.statuses.insert(target, TargetStatus::Proposed);
                }
                FlowOutput::Held { plan_id, hash } => {
                    if let Some(plan) = self.view.plan.as_mut().filter(|p| p.plan_id == plan_id) {
                        plan.held = plan.hash == hash;
                    }
                }
                FlowOutput::Approved { plan_id, .. } => {
                    if let Some(plan) = self.view.plan.as_mut().filter(|p| p.plan_id == plan_id) {
                        plan.approved = true;
                    }
                }
                FlowOutput::Accepted {
                    plan_id,
                    contact_force_n,
                } => {
                    let target = self.flow.stage().target().unwrap_or_default().to_owned();
                    self.statuses
                        .insert(target.clone(), TargetStatus::Executing);
                    self.view.robot.setpoint_n = Some(contact_force_n);
                    self.view.execution = Some(ExecutionView {
                        plan_id,
                        target,
                        progress: 0.0,
                        stage: "accepted by the ambulance".into(),
                        contact: false,
                    });
                }
                FlowOutput::Contact { .. } => {
                    if let Some(execution) = self.view.execution.as_mut() {
                        execution.contact = true;
                    }
                }
                FlowOutput::Following { .. } | FlowOutput::RetractRequested { .. } => {}
                FlowOutput::Outcome(outcome) => self.target_ended(outcome),
                FlowOutput::Log(LogLine { text, fault }) => {
                    if fault {
                        self.log_fault(text);
                    } else {
                        self.log(text);
                    }
                }
            }
        }
    }

    /// A target ended: its status in the list, and the plan leaves the screen. A target
    /// the operator stopped before anything moved is open again; stopped after the probe
    /// touched the skin, it counts as reached (the image could be taken).
    fn target_ended(&mut self, outcome: TargetOutcome) {
        let status = match outcome.outcome {
            Outcome::Reached => Some(TargetStatus::Reached),
            Outcome::Refused(why) => Some(TargetStatus::Refused(why)),
            Outcome::Failed(why) => Some(TargetStatus::Failed(why)),
            Outcome::Aborted(_) if outcome.contact => Some(TargetStatus::Reached),
            Outcome::Aborted(why) if outcome.approver.is_some() => Some(TargetStatus::Failed(why)),
            Outcome::Aborted(_) => None,
        };
        match status {
            Some(status) => {
                self.statuses.insert(outcome.target, status);
            }
            None => {
                self.statuses.remove(&outcome.target);
            }
        }
        if self
            .view
            .plan
            .as_ref()
            .is_some_and(|p| p.plan_id == outcome.plan_id)
        {
            self.view.plan = None;
        }
        self.view.execution = None;
        self.view.robot.setpoint_n = None;
    }

    /// The running plan's progress from the probe's pose: along the free path while
    /// moving, then the approach, then contact.
    pub(super) fn track_progress(&mut self, tip: &Isometry3<f64>, mode: RobotMode) {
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
    }
}
