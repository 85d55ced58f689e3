//! The headless loopback's smoke landing: one landing above the xiphoid, planned by the
//! simulator on its own patient, run through the ambulance as any plan is.

use std::time::Duration;

use anyhow::Context;
use teleecho_console::landing::{follow_landing, propose_and_approve};
use teleecho_console::{Console, ConsoleError};
use teleecho_slave_sim::WorldOptions;

/// What the loopback exam did.
#[derive(Debug, Clone, PartialEq)]
pub struct ExamSummary {
    /// The plan proposed.
    pub plan_id: teleecho_protocol::PlanId,
    /// Its hash.
    pub hash: teleecho_protocol::PlanHash,
    /// Whether the approval was given automatically (headless loopback) rather than by a
    /// person.
    pub auto_approved: bool,
}

/// The headless loopback's smoke landing (without `--protocol`): read the arm's state,
/// plan a landing just above the xiphoid of the simulated patient with the simulator's own
/// simple planner (`teleecho_slave_sim::demo_plan`, which plans on the patient's truth and
/// so needs no fit), propose it, wait until the ambulance holds it, approve it, follow the
/// robot loop to contact and the force it settles at, then retract.
pub async fn demo_exam(
    console: &mut Console,
    world: &WorldOptions,
    operator: &str,
    out: &mut impl std::io::Write,
) -> Result<ExamSummary, ConsoleError> {
    use teleecho_master_core::MasterEvent;

    const STEP: Duration = Duration::from_secs(5);
    let state = console
        .wait_for("the arm's state", STEP, |event| match event {
            MasterEvent::RobotState(state) => Some(state),
            _ => None,
        })
        .await?;
    let plan = plan_landing(world, &state).map_err(|e| {
        ConsoleError::ProtocolViolation(format!("cannot plan the loopback landing: {e}"))
    })?;
    let plan_id = plan.plan_id;
    let hash = propose_and_approve(console, plan, operator, out)
        .await?
        .map_err(ConsoleError::ProtocolViolation)?;
    // The robot loop stopping a landing is an outcome of the exam, not a broken session:
    // report it and carry on.
    let outcome = follow_landing(console, Duration::from_secs(3), out).await?;
    if let Some(fault) = outcome.fault {
        let _ = writeln!(
            out,
            "{plan_id} stopped by the ambulance ({:?}): {}",
            fault.code, fault.detail
        );
    }
    Ok(ExamSummary {
        plan_id,
        hash,
        auto_approved: true,
    })
}

/// The landing plan the loopback exam asks for, planned on the simulated patient the loopback
/// ambulance runs (the same options, so the same body).
fn plan_landing(
    world: &WorldOptions,
    state: &teleecho_protocol::RobotState,
) -> anyhow::Result<teleecho_protocol::Plan> {
    use teleecho_slave_core::robot::pose::isometry_from_pose;
    use teleecho_slave_core::robot::{ArmSample, ControllerConfig};
    use teleecho_slave_sim::World;

    let world = World::build(world)?;
    let landmarks = world
        .patient
        .landmarks()
        .context("the loopback patient has no landmarks")?;
    let target = nalgebra::Point3::new(landmarks.xiphoid_m.x, landmarks.xiphoid_m.y + 0.05, 0.0);
    let now = ArmSample {
        robot_base_from_probe_tip: isometry_from_pose(&state.robot_base_from_probe_tip),
        tip_velocity_m_per_s: nalgebra::Vector3::zeros(),
        joint_positions_rad: state.joint_positions_rad,
        joint_velocities_rad_per_s: state.joint_velocities_rad_per_s,
    };
    let limits = ControllerConfig::default().limits;
    let arm = world.robot.arm().with_joint_margin(limits.joint_margin_rad);
    let mut plan = teleecho_slave_sim::demo_plan::landing_plan(
        1,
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
