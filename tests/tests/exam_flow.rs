//! The console's exam flow against the real ambulance on virtual time: the flow drives the
//! console session over the simulated link to the ambulance core, its supervisor, the
//! 1 kHz controller and the simulated arm on the default patient. A landing is held,
//! approved, followed to contact, retracted and reached; an abort while moving ends at
//! rest as aborted; a link cut in contact fails the target while the ambulance retracts by
//! itself; a late plan after an abort never reaches the ambulance; the ambulance's
//! refusal reaches the outcome with its reason.
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]

use std::time::Duration;

use teleecho_master_core::fit::FitQuality;
use teleecho_master_core::flow::{
    Approver, ExamFlow, FlowConfig, FlowOutput, Outcome, PlanFate, TargetOutcome,
};
use teleecho_master_core::plan::pose_from_isometry;
use teleecho_protocol::{CommandBody, Message, Plan, PlanId, RobotMode, RobotState, WrenchSample};
use teleecho_slave_core::ExecRequest;
use teleecho_slave_sim::{World, WorldOptions};
use teleecho_tests::robot::{LinkedRig, Rig};

/// How often the ambulance sends robot state and wrench on the control link, seconds
/// (the agent's robot-state period).
const TELEMETRY_S: f64 = 0.01;

/// The flow, the console session it drives and the simulated ambulance behind it.
struct Exam {
    linked: LinkedRig,
    flow: ExamFlow,
    /// Session events already handed to the flow.
    seen: usize,
    outputs: Vec<FlowOutput>,
    next_telemetry_s: f64,
}

impl Exam {
    /// Connected to the default simulated ambulance, the registration approved by alice,
    /// the arm's state heard.
    fn ready(config: FlowConfig) -> Exam {
        let mut exam = Exam {
            linked: LinkedRig::new(Rig::default_world()),
            flow: ExamFlow::new(config),
            seen: 0,
            outputs: Vec::new(),
            next_telemetry_s: 0.0,
        };
        exam.flow.fit_updated(&trustworthy());
        exam.flow
            .approve_fit(&Approver::Operator("alice".into()))
            .expect("approvable");
        exam.run_until(1.0, |e| e.flow.robot_state().is_some());
        exam
    }

    /// One 1 ms tick of everything, then the flow driven as a shell drives it.
    fn tick(&mut self) {
        self.linked.tick();
        if self.linked.rig.now_s >= self.next_telemetry_s {
            self.next_telemetry_s += TELEMETRY_S;
            let at_us = self.linked.link.slave.link_time_us(self.linked.link.now);
            let (state, wrench) = telemetry(&self.linked.rig, at_us);
            self.linked
                .link
                .slave
                .broadcast(&Message::RobotState(state));
            self.linked
                .link
                .slave
                .broadcast(&Message::WrenchSample(wrench));
            self.linked.link.pump_now();
        }
        self.drive();
    }

    /// Session events into the flow, the flow's deadlines, its commands onto the link.
    fn drive(&mut self) {
        let now = self.linked.link.now;
        while let Some((_, event)) = self.linked.link.master_events.get(self.seen).cloned() {
            self.seen += 1;
            self.flow
                .handle_event(now, &event, &mut self.linked.link.master);
        }
        if self.flow.poll_timeout().is_some_and(|t| t <= now) {
            self.flow.handle_timeout(now, &mut self.linked.link.master);
        }
        self.linked.link.pump_now();
        while let Some(output) = self.flow.poll_output() {
            self.outputs.push(output);
        }
    }

    /// Runs until `done`, at most `limit_s` of virtual time.
    fn run_until(&mut self, limit_s: f64, mut done: impl FnMut(&Exam) -> bool) {
        let until = self.linked.rig.now_s + limit_s;
        while !done(self) {
            assert!(
                self.linked.rig.now_s < until,
                "not within {limit_s} s; outputs: {:#?}",
                self.outputs
            );
            self.tick();
        }
    }

    fn run_for(&mut self, seconds: f64) {
        let until = self.linked.rig.now_s + seconds;
        while self.linked.rig.now_s < until {
            self.tick();
        }
    }

    /// Chooses `target` and plans it with the ambulance's own landing planner to the skin
    /// a little above the default patient's xiphoid, as the shell's planning job would.
    fn plan(&mut self, target: &str) -> PlanId {
        let ticket = self
            .flow
            .choose(target, &self.linked.link.master)
            .expect("ready to plan");
        let plan = xiphoid_plan(&self.linked, ticket.plan_id);
        let fate = self.planned(ticket.plan_id, Ok(plan));
        assert!(matches!(fate, PlanFate::Proposed(_)), "{fate:?}");
        ticket.plan_id
    }

    fn planned(&mut self, plan_id: PlanId, result: Result<Plan, String>) -> PlanFate {
        let now = self.linked.link.now;
        let fate = self
            .flow
            .planned(now, plan_id, result, &mut self.linked.link.master);
        self.drive();
        fate
    }

    /// Plans `target`, waits until the ambulance holds it and approves it as `approver`.
    fn approved(&mut self, target: &str, approver: Approver) -> PlanId {
        let plan_id = self.plan(target);
        self.run_until(1.0, |e| e.flow.stage().is_held());
        let hash = self.flow.stage().hash().expect("held plans have a hash");
        let now = self.linked.link.now;
        self.flow
            .approve(now, plan_id, hash, approver, &mut self.linked.link.master)
            .expect("the held plan is approvable");
        self.drive();
        plan_id
    }

    /// Runs until the flow reports an outcome; returns it.
    fn outcome(&mut self, limit_s: f64) -> TargetOutcome {
        self.run_until(limit_s, |e| {
            e.outputs
                .iter()
                .any(|o| matches!(o, FlowOutput::Outcome(_)))
        });
        let outcomes: Vec<&TargetOutcome> = self
            .outputs
            .iter()
            .filter_map(|o| match o {
                FlowOutput::Outcome(outcome) => Some(outcome),
                _ => None,
            })
            .collect();
        assert_eq!(outcomes.len(), 1, "{outcomes:?}");
        outcomes[0].clone()
    }

    fn saw(&self, output: &FlowOutput) -> bool {
        self.outputs.contains(output)
    }

    /// The requests the ambulance handed its robot loop, by name.
    fn exec(&self) -> Vec<&'static str> {
        self.linked
            .link
            .exec
            .iter()
            .map(|(_, request)| match request {
                ExecRequest::RunPlan(_) => "run",
                ExecRequest::Retract => "retract",
                ExecRequest::Abort => "abort",
                ExecRequest::Hold => "hold",
                ExecRequest::LinkLost => "link lost",
                ExecRequest::LinkRestored => "link restored",
                _ => "other",
            })
            .collect()
    }

    fn tip_m(&self) -> nalgebra::Vector3<f64> {
        self.linked.rig.tip().translation.vector
    }
}

/// The arm's state and the controller's tared axial force, as the agent reports them.
fn telemetry(rig: &Rig, at_us: u64) -> (RobotState, WrenchSample) {
    let arm = rig.robot.arm_sample();
    let state = RobotState {
        measured_at_us: at_us,
        mode: rig.controller.mode(),
        robot_base_from_probe_tip: pose_from_isometry(&arm.robot_base_from_probe_tip),
        joint_positions_rad: arm.joint_positions_rad,
        joint_velocities_rad_per_s: arm.joint_velocities_rad_per_s,
        active_plan: rig.controller.status().active_plan,
    };
    let wrench = WrenchSample {
        measured_at_us: at_us,
        force_n: [0.0, 0.0, rig.controller.status().axial_force_n],
        torque_n_m: [0.0; 3],
    };
    (state, wrench)
}

fn trustworthy() -> FitQuality {
    FitQuality {
        rms_m: 0.002,
        offset_rms_m: 0.0,
        inlier_share: 0.9,
        front_vertices: 500,
        correspondences: 450,
        max_param_sd: 1.0,
        clamped: 0,
        iterations: 10,
        cloud_points: 10_000,
        rejected_points: 0,
        trustworthy: true,
        reason: None,
    }
}

/// A landing 5 cm above the default patient's xiphoid at 5 N, from the arm's pose now.
fn xiphoid_plan(linked: &LinkedRig, plan_id: PlanId) -> Plan {
    let world = World::build(&WorldOptions::default()).expect("the default world");
    let xiphoid = world.patient.landmarks().expect("landmarks").xiphoid_m;
    linked
        .rig
        .plan_to(plan_id.0, xiphoid.x, xiphoid.y + 0.05, 5.0)
}

#[test]
fn the_flow_lands_holds_retracts_and_reaches_the_target_on_the_simulated_ambulance() {
    let mut exam = Exam::ready(FlowConfig::unattended(Duration::from_secs(1)));
    let plan_id = exam.approved("xiphoid", Approver::Autopilot("alice".into()));
    let outcome = exam.outcome(40.0);

    assert_eq!(outcome.outcome, Outcome::Reached, "{outcome:?}");
    assert_eq!(outcome.plan_id, plan_id);
    assert!(outcome.contact);
    let median_n = outcome.median_force_n().expect("forces sampled in contact");
    assert!(
        (median_n - 5.0).abs() < 0.5,
        "median contact force {median_n:.2} N"
    );
    assert!(
        outcome.forces_n.len() >= 80,
        "about 1 s of 100 Hz samples: {}",
        outcome.forces_n.len()
    );
    for mode in [
        RobotMode::Moving,
        RobotMode::Approaching,
        RobotMode::Contact,
    ] {
        assert!(
            exam.saw(&FlowOutput::Following { plan_id, mode }),
            "{mode:?}"
        );
    }
    assert!(exam.saw(&FlowOutput::RetractRequested {
        plan_id,
        automatic: true
    }));
    // What reached the ambulance: one approval, as the autopilot's; then the flow's
    // retraction, which the robot loop ran to the entry pose.
    let approvals: Vec<String> = exam
        .linked
        .link
        .sent_by_master
        .iter()
        .filter_map(|(_, m)| match m {
            Message::Command(c) => match &c.body {
                CommandBody::Approval(a) => Some(a.operator.clone()),
                _ => None,
            },
            _ => None,
        })
        .collect();
    assert_eq!(approvals, vec!["alice (autopilot)".to_string()]);
    assert_eq!(exam.exec(), vec!["run", "retract"]);
    assert_eq!(exam.linked.rig.controller.mode(), RobotMode::Holding);
    assert!(
        exam.linked.rig.robot.true_axial_force_n().abs() < 0.05,
        "lifted off"
    );
    assert!(exam.flow.stage().is_idle());
}

#[test]
fn an_abort_while_moving_ends_at_rest_as_aborted_on_the_simulated_ambulance() {
    let mut exam = Exam::ready(FlowConfig::unattended(Duration::from_secs(1)));
    let plan_id = exam.approved("xiphoid", Approver::Autopilot("alice".into()));
    exam.run_until(5.0, |e| {
        e.saw(&FlowOutput::Following {
            plan_id,
            mode: RobotMode::Moving,
        })
    });
    exam.run_for(0.5);
    let now = exam.linked.link.now;
    exam.flow
        .abort(now, &mut exam.linked.link.master)
        .expect("an abort is always sent");
    let outcome = exam.outcome(5.0);
    assert_eq!(
        outcome.outcome,
        Outcome::Aborted("aborted by the operator".into())
    );
    assert!(!outcome.contact);
    assert_eq!(exam.exec(), vec!["run", "abort"]);
    assert_eq!(exam.linked.rig.controller.mode(), RobotMode::Holding);
    // Holding brakes along the path it was on, then stays: it never went on to the skin.
    exam.run_for(1.0);
    let before = exam.tip_m();
    exam.run_for(1.0);
    let moved_m = (exam.tip_m() - before).norm();
    assert!(moved_m < 1e-3, "the arm moved {moved_m:.4} m after braking");
    assert_eq!(exam.linked.rig.first_time_in(RobotMode::Approaching), None);
}

#[test]
fn a_link_cut_in_contact_fails_the_target_and_the_ambulance_retracts_by_itself() {
    let mut exam = Exam::ready(FlowConfig::window());
    let plan_id = exam.approved("xiphoid", Approver::Operator("alice".into()));
    exam.run_until(40.0, |e| e.saw(&FlowOutput::Contact { plan_id }));
    exam.run_for(0.3);
    exam.linked.link.cut = true;
    let outcome = exam.outcome(1.0);
    match &outcome.outcome {
        Outcome::Failed(why) => assert!(why.starts_with("the link was lost"), "{why}"),
        other => panic!("{other:?}"),
    }
    assert!(outcome.contact);
    assert!(!outcome.forces_n.is_empty());
    exam.run_until(10.0, |e| {
        e.linked.rig.controller.mode() == RobotMode::Holding
    });
    assert!(
        exam.linked.rig.robot.true_axial_force_n().abs() < 0.05,
        "lifted off"
    );
    assert!(exam.exec().contains(&"link lost"));
    assert!(
        !exam.exec().contains(&"retract"),
        "the ambulance retracted on its own, unasked"
    );
}

#[test]
fn a_plan_that_comes_back_after_an_abort_never_reaches_the_ambulance() {
    let mut exam = Exam::ready(FlowConfig::window());
    let ticket = exam
        .flow
        .choose("xiphoid", &exam.linked.link.master)
        .expect("ready");
    let now = exam.linked.link.now;
    exam.flow
        .abort(now, &mut exam.linked.link.master)
        .expect("sent");
    exam.run_for(0.1);
    let late = xiphoid_plan(&exam.linked, ticket.plan_id);
    assert_eq!(exam.planned(ticket.plan_id, Ok(late)), PlanFate::Dropped);
    exam.run_for(0.5);
    let proposals = exam
        .linked
        .link
        .sent_by_master
        .iter()
        .filter(|(_, m)| matches!(m, Message::Command(c) if matches!(c.body, CommandBody::Plan(_))))
        .count();
    assert_eq!(proposals, 0);
    assert_eq!(
        exam.linked.link.slave.supervisor().awaiting_approval(),
        None
    );
    assert_eq!(
        exam.outcome(0.0).outcome,
        Outcome::Aborted("aborted by the operator".into())
    );
}

#[test]
fn the_ambulances_refusal_of_a_plan_reaches_the_outcome_with_its_reason() {
    let mut exam = Exam::ready(FlowConfig::window());
    let ticket = exam
        .flow
        .choose("xiphoid", &exam.linked.link.master)
        .expect("ready");
    // The plan starts 15 mm away from where the probe is: the ambulance refuses it.
    let mut plan = xiphoid_plan(&exam.linked, ticket.plan_id);
    plan.waypoints[0].robot_base_from_probe_tip.translation_m[1] += 0.015;
    exam.planned(ticket.plan_id, Ok(plan));
    let outcome = exam.outcome(1.0);
    match &outcome.outcome {
        Outcome::Refused(why) => {
            assert!(why.starts_with("the ambulance refused the plan"), "{why}");
            assert!(why.contains("from the probe's pose"), "{why}");
        }
        other => panic!("{other:?}"),
    }
    assert!(exam.exec().is_empty(), "nothing moved");
}
