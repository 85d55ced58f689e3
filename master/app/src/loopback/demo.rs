//! The headless loopback's smoke landing (without `--protocol`): one landing just above
//! the xiphoid of the simulated patient, planned by the simulator's own simple planner
//! (`teleecho_slave_sim::demo_plan`, which plans on the patient's truth and so needs no
//! fit), run through the exam flow as any plan is: proposed, held, approved by the
//! autopilot, followed to contact, held for 3 s, retracted.

use std::time::Duration;

use teleecho_console::Console;
use teleecho_console::unattended::{self, VisitError};
use teleecho_master_core::flow::{Approver, ExamFlow, FlowConfig, Outcome, PlanTicket};
use teleecho_slave_sim::WorldOptions;

/// How long the probe holds contact before the flow retracts it.
const HOLD: Duration = Duration::from_secs(3);

/// What the smoke landing did.
#[derive(Debug, Clone, PartialEq)]
pub struct ExamSummary {
    /// The plan proposed.
    pub plan_id: teleecho_protocol::PlanId,
    /// Its hash, if it was proposed.
    pub hash: Option<teleecho_protocol::PlanHash>,
    /// How it ended.
    pub outcome: Outcome,
}

/// Plans the landing on the patient of `world` (the simulated ambulance's), runs it
/// through the flow with the autopilot approving for `operator`, and says how it went in
/// `out`. The ambulance stopping the landing is an outcome, not a broken session.
pub async fn demo_exam(
    console: &mut Console,
    world: &WorldOptions,
    operator: &str,
    out: &mut impl std::io::Write,
) -> anyhow::Result<ExamSummary> {
    let mut flow = ExamFlow::new(FlowConfig {
        require_registration: false,
        ..FlowConfig::unattended(HOLD)
    });
    let world = world.clone();
    let plan = move |ticket: PlanTicket| {
        plan_landing(&world, &ticket)
            .map(|plan| (plan, ()))
            .map_err(|e| format!("{e:#}"))
    };
    let approver = Approver::Autopilot(operator.to_owned());
    let visit = match unattended::visit(console, &mut flow, "xiphoid", &approver, plan, out).await {
        Ok(visit) => visit,
        Err(VisitError::Console(e)) => return Err(e.into()),
        Err(other) => anyhow::bail!("the loopback landing: {other}"),
    };
    let outcome = visit.outcome;
    if outcome.outcome != Outcome::Reached {
        writeln!(out, "{} {}", outcome.plan_id, outcome.outcome)?;
    }
    Ok(ExamSummary {
        plan_id: outcome.plan_id,
        hash: outcome.hash,
        outcome: outcome.outcome,
    })
}

/// The landing plan the smoke landing asks for, planned on the simulated patient the
/// loopback ambulance runs (the same options, so the same body), from the arm's state and
/// with the id the flow gave it.
fn plan_landing(
    world: &WorldOptions,
    ticket: &PlanTicket,
) -> anyhow::Result<teleecho_protocol::Plan> {
    use anyhow::Context;
    use teleecho_slave_core::robot::pose::isometry_from_pose;
    use teleecho_slave_core::robot::{ArmSample, ControllerConfig};
    use teleecho_slave_sim::World;

    let world = World::build(world)?;
    let landmarks = world
        .patient
        .landmarks()
        .context("the loopback patient has no landmarks")?;
    let target = nalgebra::Point3::new(landmarks.xiphoid_m.x, landmarks.xiphoid_m.y + 0.05, 0.0);
    let state = &ticket.state;
    let now = ArmSample {
        robot_base_from_probe_tip: isometry_from_pose(&state.robot_base_from_probe_tip),
        tip_velocity_m_per_s: nalgebra::Vector3::zeros(),
        joint_positions_rad: state.joint_positions_rad,
        joint_velocities_rad_per_s: state.joint_velocities_rad_per_s,
    };
    let limits = ControllerConfig::default().limits;
    let arm = world.robot.arm().with_joint_margin(limits.joint_margin_rad);
    let mut plan = teleecho_slave_sim::demo_plan::landing_plan(
        ticket.plan_id.0,
        &world.view,
        &arm,
        &now,
        target,
        5.0,
        &limits,
    )?;
    plan.label = "loopback landing above the xiphoid".into();
    Ok(plan)
}
