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
    start_simulated(
        slave,
        session,
        link,
        zenoh_listen,
        WorldOptions::default(),
        CloudOptions::default(),
    )
    .await
}

/// [`start_with_stream`] with a chosen simulated world (patient, breathing) and camera
/// settings (noise seed, voxel size): what the headless exam runs.
pub async fn start_simulated(
    slave: SlaveConfig,
    session: MasterConfig,
    link: LinkSettings,
    zenoh_listen: Option<String>,
    world: WorldOptions,
    cloud_options: CloudOptions,
) -> anyhow::Result<Loopback> {
    let data_plane = zenoh_listen.map(|endpoint| {
        let mut options = DataPlaneOptions::new(LOOPBACK_FLEET, LOOPBACK_AMBULANCE);
        options.listen.push(endpoint);
        options
    });
    let cloud = data_plane.as_ref().map(|_| cloud_options);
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
        world: world.clone(),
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
        world,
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
    let hash = propose_and_approve(console, plan, operator, out)
        .await?
        .map_err(crate::ConsoleError::ProtocolViolation)?;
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

/// Proposes `plan`, waits until the ambulance holds it, approves it as `operator` (the
/// automatic approval of a headless loopback run, said so in `out`) and waits for the
/// ambulance to accept it for execution. Returns the plan's hash, or the ambulance's
/// reason for refusing the plan or the approval (`Ok(Err(reason))`).
pub(crate) async fn propose_and_approve(
    console: &mut crate::Console,
    plan: teleecho_protocol::Plan,
    operator: &str,
    out: &mut impl std::io::Write,
) -> Result<Result<teleecho_protocol::PlanHash, String>, crate::ConsoleError> {
    use teleecho_master_core::MasterEvent;

    const STEP: Duration = Duration::from_secs(5);
    let plan_id = plan.plan_id;
    let hash = console.act(|session, _| session.propose(plan))?;
    let _ = writeln!(out, "{plan_id} proposed, hash {hash}");
    let held = console
        .wait_for(
            "the ambulance to hold the plan",
            STEP,
            |event| match event {
                MasterEvent::AwaitingApproval { plan_id: id, .. } if id == plan_id => Some(Ok(())),
                MasterEvent::Nacked { reason, .. } => Some(Err(reason)),
                _ => None,
            },
        )
        .await?;
    if let Err(reason) = held {
        return Ok(Err(format!("plan refused: {reason}")));
    }
    let _ = writeln!(out, "{plan_id} held by the ambulance, awaiting approval");
    let seq = console.act(|session, now| session.approve(now, plan_id, operator))?;
    let _ = writeln!(
        out,
        "{plan_id} approved by {operator} (auto-approved: headless loopback)"
    );
    let accepted = console
        .wait_for("the approval's answer", STEP, |event| match event {
            MasterEvent::Acked { seq: s, .. } if s == seq => Some(Ok(())),
            MasterEvent::Nacked { seq: s, reason, .. } if s == seq => Some(Err(reason)),
            _ => None,
        })
        .await?;
    if let Err(reason) = accepted {
        return Ok(Err(format!("approval refused: {reason}")));
    }
    let _ = writeln!(out, "{plan_id} accepted for execution by the ambulance");
    Ok(Ok(hash))
}

/// The landing plan the loopback exam asks for, planned on the simulated patient the loopback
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

/// How an approved landing went.
#[derive(Debug, Clone, Default)]
pub(crate) struct LandingOutcome {
    /// The probe reached the skin (the ambulance reported contact).
    pub contact: bool,
    /// Axial force samples during the hold, newtons.
    pub forces_n: Vec<f64>,
    /// The first fault the ambulance reported from the approval on, if any: the robot
    /// loop stopped the landing (before contact, or during the hold) or the retraction.
    pub fault: Option<teleecho_protocol::Fault>,
}

/// What ends one wait while the probe holds contact.
enum Held {
    Force(f64),
    Fault(teleecho_protocol::Fault),
}

/// Modes in which the arm is at rest, moving nothing on its own.
fn at_rest(mode: teleecho_protocol::RobotMode) -> bool {
    use teleecho_protocol::RobotMode;
    matches!(
        mode,
        RobotMode::Holding | RobotMode::Fault | RobotMode::EStop | RobotMode::Idle
    )
}

/// Follows an approved landing: the modes the ambulance reports, the force over `hold`
/// of contact, then a retraction to the entry pose. Every landing ends with a retraction
/// request and the arm at rest, also one the robot loop stopped: a fault (a missed
/// deadline, a lost link, a limit) is an outcome recorded in [`LandingOutcome::fault`],
/// never a wait for a mode the ambulance will not reach.
pub(crate) async fn follow_landing(
    console: &mut crate::Console,
    hold: Duration,
    out: &mut impl std::io::Write,
) -> Result<LandingOutcome, crate::ConsoleError> {
    use teleecho_master_core::MasterEvent;
    use teleecho_protocol::RobotMode;

    const LANDING: Duration = Duration::from_secs(40);
    let mut outcome = LandingOutcome::default();
    let touched = console
        .wait_for(
            "the probe to touch the skin",
            LANDING,
            |event| match event {
                MasterEvent::Status(status) if status.mode == RobotMode::Contact => Some(Ok(())),
                MasterEvent::Fault(fault) => Some(Err(fault)),
                _ => None,
            },
        )
        .await?;
    match touched {
        Ok(()) => {
            outcome.contact = true;
            let _ = writeln!(out, "in contact; regulating the force");
            hold_contact(console, hold, &mut outcome).await?;
            let mut sorted = outcome.forces_n.clone();
            sorted.sort_by(f64::total_cmp);
            if let Some(median) = sorted.get(sorted.len() / 2) {
                let _ = writeln!(
                    out,
                    "contact force {median:.2} N (median of {} samples, setpoint 5 N)",
                    sorted.len()
                );
            }
        }
        Err(fault) => outcome.fault = Some(fault),
    }
    if let Some(fault) = &outcome.fault {
        let _ = writeln!(
            out,
            "landing stopped by the ambulance ({:?}); retracting",
            fault.code
        );
    }
    let rest = retract(console, &mut outcome).await?;
    if rest == RobotMode::Holding {
        let _ = writeln!(out, "retracted to the entry pose; holding");
    } else {
        let _ = writeln!(out, "retraction ended; the arm rests in {rest:?}");
    }
    Ok(outcome)
}

/// Collects the axial force for `hold` of contact, or until the ambulance reports a fault
/// (the loop then releases the force and retracts by itself).
async fn hold_contact(
    console: &mut crate::Console,
    hold: Duration,
    outcome: &mut LandingOutcome,
) -> Result<(), crate::ConsoleError> {
    use teleecho_master_core::MasterEvent;

    let until = teleecho_link::clock::now() + hold;
    loop {
        let remaining = until.saturating_duration_since(teleecho_link::clock::now());
        if remaining.is_zero() {
            break;
        }
        match console
            .wait_for("a wrench sample", remaining, |event| match event {
                MasterEvent::Wrench(w) => Some(Held::Force(w.force_n[2])),
                MasterEvent::Fault(fault) => Some(Held::Fault(fault)),
                _ => None,
            })
            .await
        {
            Ok(Held::Force(force_n)) => outcome.forces_n.push(force_n),
            Ok(Held::Fault(fault)) => {
                outcome.fault = Some(fault);
                break;
            }
            Err(crate::ConsoleError::Timeout { .. }) => break,
            Err(e) => return Err(e),
        }
    }
    Ok(())
}

/// Asks the ambulance to retract and waits until the arm is at rest; returns the mode it
/// rests in (`Holding` at the entry pose, `Fault` after a fault's own retraction). Only
/// statuses sent after the request's acknowledgement count, so none from before it can
/// pass for its outcome; and the ambulance's status after the acknowledgement says
/// `Retracting` until its robot loop reports its mode having handled the retraction (a
/// mode the loop reported earlier, even one that reaches the supervisor later, is left
/// out: see `teleecho_slave_core::SlaveCore`), so the first at-rest status is this
/// retraction's outcome.
async fn retract(
    console: &mut crate::Console,
    outcome: &mut LandingOutcome,
) -> Result<teleecho_protocol::RobotMode, crate::ConsoleError> {
    use teleecho_master_core::MasterEvent;
    use teleecho_protocol::{CommandBody, ModeRequest, RequestedMode};

    const ANSWER: Duration = Duration::from_secs(5);
    const RETRACTION: Duration = Duration::from_secs(40);
    let seq = console.act(|session, _| {
        session.command(CommandBody::ModeRequest(ModeRequest {
            mode: RequestedMode::Retract,
        }))
    })?;
    let answer = console
        .wait_for("the retraction's answer", ANSWER, |event| match event {
            MasterEvent::Acked { seq: s, .. } if s == seq => Some(Ok(())),
            MasterEvent::Nacked { seq: s, reason, .. } if s == seq => Some(Err(reason)),
            MasterEvent::Fault(fault) => {
                outcome.fault.get_or_insert(fault);
                None
            }
            _ => None,
        })
        .await?;
    match answer {
        Ok(()) => {}
        // An e-stop latched meanwhile (its fault was heard): the arm stands still, the
        // most a retraction could end in.
        Err(teleecho_protocol::NackReason::EStopLatched) => {
            return Ok(teleecho_protocol::RobotMode::EStop);
        }
        Err(reason) => {
            return Err(crate::ConsoleError::ProtocolViolation(format!(
                "the ambulance refused to retract the probe: {reason}"
            )));
        }
    }
    console
        .wait_for("the probe to retract", RETRACTION, |event| match event {
            MasterEvent::Status(status) if at_rest(status.mode) => Some(status.mode),
            MasterEvent::Fault(fault) => {
                outcome.fault.get_or_insert(fault);
                None
            }
            _ => None,
        })
        .await
}
