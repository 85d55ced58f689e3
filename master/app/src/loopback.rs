//! Loopback: a simulated ambulance in this process on 127.0.0.1 with a throwaway fleet of
//! certificates, and the console options to reach it. This is what CI and the tests run.

use std::time::Duration;

use teleecho_link::{CertificateAuthority, IdentityRequest, LinkSettings};
use teleecho_master_core::MasterConfig;
use teleecho_protocol::Role;
use teleecho_slave::{Agent, AgentHandle, AgentOptions};
use teleecho_slave_core::SlaveConfig;

use crate::console::ConsoleOptions;

/// Name of the loopback ambulance (and its certificate).
pub const LOOPBACK_AMBULANCE: &str = "loopback-ambulance";

/// A running loopback ambulance and the options to connect to it.
pub struct Loopback {
    /// The in-process agent.
    pub agent: AgentHandle,
    /// How a console connects to it (as `console-loopback`).
    pub console: ConsoleOptions,
    /// The throwaway CA, to issue more identities (observers, tests).
    pub ca: CertificateAuthority,
}

/// Starts a simulated ambulance on 127.0.0.1 (ephemeral port) with fresh certificates.
pub fn start(
    slave: SlaveConfig,
    session: MasterConfig,
    link: LinkSettings,
) -> anyhow::Result<Loopback> {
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
    })?;
    let console = ConsoleOptions {
        remote: agent.local_addr(),
        ambulance: LOOPBACK_AMBULANCE.into(),
        ca: ca.cert_der(),
        identity: Some(console.identity()),
        session,
        link,
        connect_timeout: Duration::from_secs(5),
    };
    Ok(Loopback { agent, console, ca })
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

/// The loopback exam as far as the foundation goes: read the arm's pose, propose a short
/// descent above it, wait until the ambulance holds it, approve it, and see it accepted for
/// execution. Target localisation and arc planning replace the fixed descent in the
/// master-core issue; the robot loop that executes it comes in the robot-loop issue.
pub async fn demo_exam(
    console: &mut crate::Console,
    operator: &str,
    out: &mut impl std::io::Write,
) -> Result<ExamSummary, crate::ConsoleError> {
    use teleecho_master_core::MasterEvent;
    use teleecho_protocol::{Plan, PlanId, Pose, Waypoint};

    const STEP: Duration = Duration::from_secs(5);
    let start = console
        .wait_for("the arm's state", STEP, |event| match event {
            MasterEvent::RobotState(state) => Some(state.robot_base_from_probe_tip),
            _ => None,
        })
        .await?;
    let [x, y, z] = start.translation_m;
    let above = Pose {
        translation_m: [x, y, z - 0.05],
        ..start
    };
    let plan = Plan {
        plan_id: PlanId(1),
        label: "loopback descent".into(),
        waypoints: vec![
            Waypoint {
                time_from_start_s: 0.0,
                robot_base_from_probe_tip: start,
            },
            Waypoint {
                time_from_start_s: 1.0,
                robot_base_from_probe_tip: above,
            },
        ],
        robot_base_from_goal: above,
        contact_force_n: 5.0,
        max_speed_m_per_s: 0.1,
    };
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
    Ok(ExamSummary {
        plan_id,
        hash,
        auto_approved: true,
    })
}
