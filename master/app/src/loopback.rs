//! Loopback: a simulated ambulance in this process on 127.0.0.1 with a throwaway fleet of
//! certificates, and the console options to reach it. This is what CI and the tests run.

use std::time::Duration;

use anyhow::Context;
use teleecho_link::{CertificateAuthority, IdentityRequest, LinkSettings};
use teleecho_master_core::MasterConfig;
use teleecho_protocol::Role;
use teleecho_slave::data_plane::DataPlaneOptions;
use teleecho_slave::sim::WorldOptions;
use teleecho_slave::sim_cameras::CloudOptions;
use teleecho_slave::{Agent, AgentHandle, AgentOptions};
use teleecho_slave_core::SlaveConfig;

use crate::console::ConsoleOptions;

/// Name of the loopback ambulance (and its certificate).
pub const LOOPBACK_AMBULANCE: &str = "loopback-ambulance";

/// Fleet name of the loopback ambulance on zenoh.
pub const LOOPBACK_FLEET: &str = "loopback";

/// Where the loopback ambulance's zenoh data plane listens by default.
pub const LOOPBACK_ZENOH_LISTEN: &str = "tcp/127.0.0.1:7447";

/// A running loopback ambulance and the options to connect to it.
pub struct Loopback {
    /// The in-process agent.
    pub agent: AgentHandle,
    /// How a console connects to it (as `console-loopback`).
    pub console: ConsoleOptions,
    /// The throwaway CA, to issue more identities (observers, tests).
    pub ca: CertificateAuthority,
    /// The simulated ambulance the agent runs.
    pub world: WorldOptions,
}

/// Starts a simulated ambulance on 127.0.0.1 (ephemeral port) with fresh certificates,
/// without a data plane.
pub async fn start(
    slave: SlaveConfig,
    session: MasterConfig,
    link: LinkSettings,
) -> anyhow::Result<Loopback> {
    start_with_stream(slave, session, link, None).await
}

/// [`start`], and if `zenoh_listen` is given, the ambulance's zenoh data plane listening
/// there (fleet [`LOOPBACK_FLEET`]) with its cameras' point-cloud stream.
pub async fn start_with_stream(
    slave: SlaveConfig,
    session: MasterConfig,
    link: LinkSettings,
    zenoh_listen: Option<String>,
) -> anyhow::Result<Loopback> {
    let data_plane = zenoh_listen.map(|endpoint| {
        let mut options = DataPlaneOptions::new(LOOPBACK_FLEET, LOOPBACK_AMBULANCE);
        options.listen.push(endpoint);
        options
    });
    let cloud = data_plane.as_ref().map(|_| CloudOptions::default());
    let ca = CertificateAuthority::generate("loopback", 1)?;
    let ambulance = ca.issue(&IdentityRequest::valid_for_days(
        Role::Ambulance,
        LOOPBACK_AMBULANCE,
        1,
    ))?;
    let console = ca.issue(&IdentityRequest::valid_for_days(
        session.role,
        "console-loopback",
        1,
    ))?;
    let agent = Agent::spawn(AgentOptions {
        listen: "127.0.0.1:0".parse()?,
        ca: ca.cert_der(),
        identity: ambulance.identity(),
        core: SlaveConfig {
            ambulance_id: LOOPBACK_AMBULANCE.into(),
            ..slave
        },
        link,
        controller: Default::default(),
        world: WorldOptions::default(),
        data_plane,
        cloud,
    })
    .await?;
    let console = ConsoleOptions {
        remote: agent.local_addr(),
        ambulance: LOOPBACK_AMBULANCE.into(),
        ca: ca.cert_der(),
        identity: Some(console.identity()),
        session,
        link,
        connect_timeout: Duration::from_secs(5),
    };
    Ok(Loopback {
        agent,
        console,
        ca,
        world: WorldOptions::default(),
    })
}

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

/// The loopback exam until the master-core issue brings target localisation and arc
/// planning: read the arm's state, plan a landing just above the xiphoid of the simulated
/// patient with the ambulance's own simple planner (`teleecho_slave::sim::demo_plan`),
/// propose it, wait until the ambulance holds it, approve it, follow the robot loop to
/// contact and the force it settles at, then retract.
pub async fn demo_exam(
    console: &mut crate::Console,
    world: &WorldOptions,
    operator: &str,
    out: &mut impl std::io::Write,
) -> Result<ExamSummary, crate::ConsoleError> {
    use teleecho_master_core::MasterEvent;

    const STEP: Duration = Duration::from_secs(5);
    let state = console
        .wait_for("the arm's state", STEP, |event| match event {
            MasterEvent::RobotState(state) => Some(state),
            _ => None,
        })
        .await?;
    let plan = plan_landing(world, &state).map_err(|e| {
        crate::ConsoleError::ProtocolViolation(format!("cannot plan the loopback landing: {e}"))
    })?;
    let plan_id = plan.plan_id;
    let hash = console.act(|session, _| session.propose(plan))?;
    let _ = writeln!(out, "{plan_id} proposed, hash {hash}");
    console
        .wait_for(
            "the ambulance to hold the plan",
            STEP,
            |event| match event {
                MasterEvent::AwaitingApproval { plan_id: id, .. } if id == plan_id => Some(Ok(())),
                MasterEvent::Nacked { reason, .. } => Some(Err(reason)),
                _ => None,
            },
        )
        .await?
        .map_err(|reason| {
            crate::ConsoleError::ProtocolViolation(format!("plan refused: {reason}"))
        })?;
    let _ = writeln!(out, "{plan_id} held by the ambulance, awaiting approval");
    let seq = console.act(|session, now| session.approve(now, plan_id, operator))?;
    let _ = writeln!(
        out,
        "{plan_id} approved by {operator} (auto-approved: headless loopback)"
    );
    console
        .wait_for("the approval's answer", STEP, |event| match event {
            MasterEvent::Acked { seq: s, .. } if s == seq => Some(Ok(())),
            MasterEvent::Nacked { seq: s, reason, .. } if s == seq => Some(Err(reason)),
            _ => None,
        })
        .await?
        .map_err(|reason| {
            crate::ConsoleError::ProtocolViolation(format!("approval refused: {reason}"))
        })?;
    let _ = writeln!(out, "{plan_id} accepted for execution by the ambulance");
    // The robot loop stopping a landing is an outcome of the exam, not a broken session:
    // report it and carry on.
    if let Some(fault) = follow_landing(console, out).await? {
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

/// The landing the loopback exam asks for, planned on the simulated patient the loopback
/// ambulance runs (the same options, so the same body).
fn plan_landing(
    world: &WorldOptions,
    state: &teleecho_protocol::RobotState,
) -> anyhow::Result<teleecho_protocol::Plan> {
    use teleecho_slave::sim::World;
    use teleecho_slave_core::robot::pose::isometry_from_pose;
    use teleecho_slave_core::robot::{ArmSample, ControllerConfig};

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
    let arm = teleecho_slave_core::robot::kinematics::Arm {
        joint_margin_rad: limits.joint_margin_rad,
        ..*world.robot.arm()
    };
    let mut plan = teleecho_slave::sim::demo_plan::landing_plan(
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

/// Follows the approved landing: the modes the ambulance reports, the force it settles at,
/// then a retraction. Returns the fault if the robot loop stopped it.
async fn follow_landing(
    console: &mut crate::Console,
    out: &mut impl std::io::Write,
) -> Result<Option<teleecho_protocol::Fault>, crate::ConsoleError> {
    use teleecho_master_core::MasterEvent;
    use teleecho_protocol::{CommandBody, ModeRequest, RequestedMode, RobotMode};

    const LANDING: Duration = Duration::from_secs(40);
    const HOLD: Duration = Duration::from_secs(3);
    let mode_is = |wanted: RobotMode| {
        move |event: MasterEvent| match event {
            MasterEvent::Status(status) if status.mode == wanted => Some(Ok(())),
            MasterEvent::Fault(fault) => Some(Err(fault)),
            _ => None,
        }
    };
    if let Err(fault) = console
        .wait_for(
            "the probe to touch the skin",
            LANDING,
            mode_is(RobotMode::Contact),
        )
        .await?
    {
        return Ok(Some(fault));
    }
    let _ = writeln!(out, "in contact; regulating the force");
    // Median of the axial force the ambulance reports over a few seconds of contact.
    let mut forces = Vec::new();
    let until = teleecho_link::clock::now() + HOLD;
    while teleecho_link::clock::now() < until {
        let remaining = until.saturating_duration_since(teleecho_link::clock::now());
        match console
            .wait_for("a wrench sample", remaining, |event| match event {
                MasterEvent::Wrench(w) => Some(w.force_n[2]),
                _ => None,
            })
            .await
        {
            Ok(force_n) => forces.push(force_n),
            Err(crate::ConsoleError::Timeout { .. }) => break,
            Err(e) => return Err(e),
        }
    }
    forces.sort_by(f64::total_cmp);
    if let Some(median) = forces.get(forces.len() / 2) {
        let _ = writeln!(
            out,
            "contact force {median:.2} N (median of {} samples, setpoint 5 N)",
            forces.len()
        );
    }
    console.act(|session, _| {
        session.command(CommandBody::ModeRequest(ModeRequest {
            mode: RequestedMode::Retract,
        }))
    })?;
    if let Err(fault) = console
        .wait_for("the probe to retract", LANDING, mode_is(RobotMode::Holding))
        .await?
    {
        return Ok(Some(fault));
    }
    let _ = writeln!(out, "retracted to the entry pose; holding");
    Ok(None)
}
