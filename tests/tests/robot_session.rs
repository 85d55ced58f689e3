//! The robot loop behind the whole session stack on virtual time: console session, link,
//! ambulance core and supervisor, controller, simulated arm and patient. Approvals that
//! are stale, replayed or from another session never move the arm; link cuts, e-stops
//! from either side and an agent restart get their exact reactions.
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]

mod common_plan;

use std::time::Duration;

use teleecho_master_core::{MasterConfig, MasterEvent};
use teleecho_protocol::{
    Command, CommandBody, EStop, Message, ModeRequest, NackReason, Plan, PlanId, RequestedMode,
    RobotMode, SessionNonce,
};
use teleecho_slave_core::robot::{ControllerConfig, ControllerEvent};
use teleecho_slave_sim::{World, WorldOptions};
use teleecho_tests::robot::{LinkedRig, Rig};

const LIMIT_S: f64 = 5.0;

fn rig() -> Rig {
    Rig::default_world()
}

fn landing_plan(linked: &LinkedRig, id: u64) -> Plan {
    let world = World::build(&WorldOptions::default()).expect("world");
    let lm = world.patient.landmarks().expect("landmarks");
    linked
        .rig
        .plan_to(id, lm.xiphoid_m.x, lm.xiphoid_m.y + 0.05, 5.0)
}

/// Runs until the console reports an event matching `pred`; returns it.
fn until_event(
    linked: &mut LinkedRig,
    limit_s: f64,
    mut pred: impl FnMut(&MasterEvent) -> bool,
) -> MasterEvent {
    let seen = linked.link.master_events.len();
    linked
        .run_until(limit_s, |l| {
            l.link.master_events[seen..].iter().any(|(_, e)| pred(e))
        })
        .unwrap_or_else(|| panic!("no such event in {limit_s} s"));
    linked.link.master_events[seen..]
        .iter()
        .find(|(_, e)| pred(e))
        .map(|(_, e)| e.clone())
        .expect("found")
}

fn answer_to(linked: &mut LinkedRig, seq: u64) -> Result<(), NackReason> {
    match until_event(
        linked,
        LIMIT_S,
        |e| matches!(e, MasterEvent::Acked { seq: s, .. } | MasterEvent::Nacked { seq: s, .. } if *s == seq),
    ) {
        MasterEvent::Acked { .. } => Ok(()),
        MasterEvent::Nacked { reason, .. } => Err(reason),
        _ => unreachable!(),
    }
}

fn propose(linked: &mut LinkedRig, plan: Plan) -> Result<(), NackReason> {
    linked.link.act(|s, _| s.propose(plan)).expect("propose");
    match until_event(linked, LIMIT_S, |e| {
        matches!(
            e,
            MasterEvent::AwaitingApproval { .. } | MasterEvent::Nacked { .. }
        )
    }) {
        MasterEvent::AwaitingApproval { .. } => Ok(()),
        MasterEvent::Nacked { reason, .. } => Err(reason),
        _ => unreachable!(),
    }
}

fn approve(linked: &mut LinkedRig, id: u64) -> Result<(), NackReason> {
    let seq = linked
        .link
        .act(|s, now| s.approve(now, PlanId(id), "dr-test"))
        .expect("approve");
    answer_to(linked, seq)
}

fn command(linked: &mut LinkedRig, body: CommandBody) -> Result<(), NackReason> {
    let seq = linked.link.act(|s, _| s.command(body)).expect("command");
    answer_to(linked, seq)
}

fn landed(linked: &mut LinkedRig) {
    let plan = landing_plan(linked, 1);
    propose(linked, plan).expect("held");
    approve(linked, 1).expect("approved");
    linked
        .run_until(30.0, |l| {
            l.rig
                .events
                .iter()
                .any(|(_, e)| matches!(e, ControllerEvent::Landed { .. }))
        })
        .expect("lands");
}

fn tip_m(linked: &LinkedRig) -> nalgebra::Vector3<f64> {
    linked.rig.tip().translation.vector
}

fn assert_still_for(linked: &mut LinkedRig, seconds: f64) {
    let before = tip_m(linked);
    linked.run_for(seconds);
    let moved = (tip_m(linked) - before).norm();
    assert!(moved < 1e-3, "the arm moved {moved:.4} m");
}

fn assert_under_cap(linked: &LinkedRig) {
    let cap = ControllerConfig::default().limits.force_cap_n;
    assert!(
        linked.rig.peak_force_n() < cap,
        "{}",
        linked.rig.peak_force_n()
    );
}

fn last_approval(linked: &LinkedRig) -> Command {
    linked
        .link
        .sent_by_master
        .iter()
        .rev()
        .find_map(|(_, m)| match m {
            Message::Command(
                c @ Command {
                    body: CommandBody::Approval(_),
                    ..
                },
            ) => Some(c.clone()),
            _ => None,
        })
        .expect("an approval on the wire")
}

#[test]
fn an_approved_plan_lands_through_the_whole_stack_and_the_console_sees_contact() {
    let mut linked = LinkedRig::new(rig());
    landed(&mut linked);
    until_event(
        &mut linked,
        LIMIT_S,
        |e| matches!(e, MasterEvent::Status(s) if s.mode == RobotMode::Contact),
    );
    assert_under_cap(&linked);
}

#[test]
fn plans_the_loop_would_refuse_are_nacked_at_proposal_with_the_reason() {
    let mut linked = LinkedRig::new(rig());
    let mut through = landing_plan(&linked, 1);
    let last = through.waypoints.len() - 1;
    let mut low = through.waypoints[0].clone();
    low.robot_base_from_probe_tip.translation_m[2] = 0.05;
    low.time_from_start_s = 5.0;
    through.waypoints = vec![
        through.waypoints[0].clone(),
        low,
        through.waypoints[last].clone(),
    ];
    through.waypoints[2].time_from_start_s = 10.0;
    match propose(&mut linked, through) {
        Err(NackReason::OutsideEnvelope { detail }) => {
            assert!(detail.contains("from the patient"), "{detail}")
        }
        other => panic!("{other:?}"),
    }
    let mut elsewhere = landing_plan(&linked, 2);
    elsewhere.waypoints[0]
        .robot_base_from_probe_tip
        .translation_m[1] += 0.015;
    match propose(&mut linked, elsewhere) {
        Err(NackReason::OutsideEnvelope { detail }) => {
            assert!(detail.contains("from the probe's pose"), "{detail}")
        }
        other => panic!("{other:?}"),
    }
    assert_still_for(&mut linked, 1.0);
}

#[test]
fn a_stale_approval_never_moves_the_arm() {
    // Approvals valid for 10 ms over a link with 20 ms of latency are void on arrival.
    let mut link = teleecho_tests::sim::SimLink::new(
        teleecho_slave_core::SlaveConfig::default(),
        MasterConfig {
            approval_validity: Duration::from_millis(10),
            ..MasterConfig::default()
        },
        teleecho_protocol::Role::Console,
        Duration::from_millis(20),
    );
    link.run_for(Duration::from_millis(200));
    let mut linked = LinkedRig::with_link(rig(), link);
    let plan = landing_plan(&linked, 1);
    propose(&mut linked, plan).expect("held");
    assert!(matches!(
        approve(&mut linked, 1),
        Err(NackReason::ApprovalExpired { .. })
    ));
    assert_still_for(&mut linked, 2.0);
    assert_eq!(linked.rig.controller.mode(), RobotMode::Idle);
}

#[test]
fn a_replayed_approval_after_a_landing_moves_nothing() {
    let mut linked = LinkedRig::new(rig());
    landed(&mut linked);
    command(
        &mut linked,
        CommandBody::ModeRequest(ModeRequest {
            mode: RequestedMode::Retract,
        }),
    )
    .expect("retract");
    linked
        .run_until(10.0, |l| l.rig.controller.mode() == RobotMode::Holding)
        .expect("retracted");
    linked.run_for(0.5);
    let mut replay = last_approval(&linked);
    replay.seq += 100;
    linked
        .link
        .inject_to_slave(&Message::Command(replay.clone()));
    assert_eq!(
        answer_to(&mut linked, replay.seq),
        Err(NackReason::ApprovalReplayed)
    );
    assert_still_for(&mut linked, 2.0);
    assert_under_cap(&linked);
}

#[test]
fn an_approval_from_another_session_is_refused() {
    let mut linked = LinkedRig::new(rig());
    let plan = landing_plan(&linked, 1);
    let plan_hash = teleecho_protocol::PlanHash::of(&plan).expect("hash");
    propose(&mut linked, plan).expect("held");
    let now_us = linked.link.slave.link_time_us(linked.link.now);
    let forged = Command {
        nonce: SessionNonce([0xee; 16]),
        seq: 77,
        body: CommandBody::Approval(teleecho_protocol::Approval {
            plan_id: PlanId(1),
            plan_hash,
            operator: "dr-forger".into(),
            expires_at_us: now_us + 5_000_000,
        }),
    };
    linked.link.inject_to_slave(&Message::Command(forged));
    assert_eq!(answer_to(&mut linked, 77), Err(NackReason::ForeignNonce));
    assert_still_for(&mut linked, 2.0);
    assert_eq!(linked.rig.controller.mode(), RobotMode::Idle);
}

#[test]
fn a_link_cut_in_free_motion_holds_and_the_old_approval_cannot_resume() {
    let mut linked = LinkedRig::new(rig());
    let plan = landing_plan(&linked, 1);
    propose(&mut linked, plan).expect("held");
    approve(&mut linked, 1).expect("approved");
    linked.run_for(1.0);
    assert_eq!(linked.rig.controller.mode(), RobotMode::Moving);
    linked.link.cut = true;
    linked
        .run_until(0.5, |l| l.rig.controller.mode() == RobotMode::Holding)
        .expect("holds within the peer timeout");
    linked.run_for(0.5);
    linked.link.cut = false;
    until_event(&mut linked, LIMIT_S, |e| {
        matches!(e, MasterEvent::PeerRecovered)
    });
    assert_still_for(&mut linked, 2.0);
    let mut replay = last_approval(&linked);
    replay.seq += 100;
    linked
        .link
        .inject_to_slave(&Message::Command(replay.clone()));
    assert!(answer_to(&mut linked, replay.seq).is_err());
    assert_still_for(&mut linked, 1.0);
}

#[test]
fn a_link_cut_in_contact_retracts_to_the_entry_pose() {
    let mut linked = LinkedRig::new(rig());
    landed(&mut linked);
    linked.link.cut = true;
    linked
        .run_until(0.5, |l| l.rig.controller.mode() == RobotMode::Retracting)
        .expect("retracts");
    linked
        .run_until(10.0, |l| l.rig.controller.mode() == RobotMode::Holding)
        .expect("holds at the entry pose");
    assert!(linked.rig.robot.true_axial_force_n().abs() < 0.05);
    assert_under_cap(&linked);
}

#[test]
fn a_retract_after_the_loop_has_already_retracted_reports_the_arm_holding() {
    let mut linked = LinkedRig::new(rig());
    landed(&mut linked);
    // The link drops in contact: the loop retracts to the entry pose by itself and holds.
    linked.link.cut = true;
    linked
        .run_until(10.0, |l| l.rig.controller.mode() == RobotMode::Holding)
        .expect("holds at the entry pose");
    linked.link.cut = false;
    until_event(&mut linked, LIMIT_S, |e| {
        matches!(e, MasterEvent::PeerRecovered)
    });
    // The console, which heard nothing meanwhile, asks for the retraction it meant to.
    command(
        &mut linked,
        CommandBody::ModeRequest(ModeRequest {
            mode: RequestedMode::Retract,
        }),
    )
    .expect("accepted");
    // Nothing is left to lift: the arm holds, and the status says so. (It used to keep
    // saying `Retracting`, the mode the request asked for, and the exam waited for a
    // retraction that had ended.)
    until_event(
        &mut linked,
        LIMIT_S,
        |e| matches!(e, MasterEvent::Status(s) if s.mode == RobotMode::Holding),
    );
    assert_eq!(linked.rig.controller.mode(), RobotMode::Holding);
    assert_eq!(
        linked.link.slave.status(linked.link.now).mode,
        RobotMode::Holding
    );
}

#[test]
fn a_hold_in_contact_keeps_the_force_and_the_status_says_contact() {
    let mut linked = LinkedRig::new(rig());
    landed(&mut linked);
    command(
        &mut linked,
        CommandBody::ModeRequest(ModeRequest {
            mode: RequestedMode::Hold,
        }),
    )
    .expect("accepted");
    // In contact a hold keeps regulating the force: the probe stays on the skin, and the
    // ambulance must not report it as holding in free space.
    until_event(
        &mut linked,
        LIMIT_S,
        |e| matches!(e, MasterEvent::Status(s) if s.mode == RobotMode::Contact),
    );
    assert_eq!(linked.rig.controller.mode(), RobotMode::Contact);
    assert_eq!(
        linked.link.slave.status(linked.link.now).mode,
        RobotMode::Contact
    );
}

/// Modes in which the arm is at rest (what the console's retraction wait looks for).
fn at_rest(mode: RobotMode) -> bool {
    matches!(
        mode,
        RobotMode::Holding | RobotMode::Fault | RobotMode::EStop | RobotMode::Idle
    )
}

#[test]
fn a_mode_reported_before_the_loop_saw_the_retract_never_passes_for_its_outcome() {
    let mut linked = LinkedRig::new(rig());
    landed(&mut linked);
    // The loop's reports reach the core 50 ms late (a busy core task), its requests at
    // once: the order the agent's two queues allow.
    linked.report_lag_s = 0.05;
    // The machine stalls in contact: the loop faults, retracts by itself and ends in Fault.
    let limit = linked.rig.controller.config().limits.overruns_in_row_fault;
    linked.rig.skip_ticks = limit + 5;
    linked
        .run_until(10.0, |l| l.rig.controller.mode() == RobotMode::Fault)
        .expect("the fault's retraction ends");
    // The console's retraction crosses the loop's `Fault` report on its way to the core.
    let seq = linked
        .link
        .act(|s, _| {
            s.command(CommandBody::ModeRequest(ModeRequest {
                mode: RequestedMode::Retract,
            }))
        })
        .expect("command");
    answer_to(&mut linked, seq).expect("accepted");
    let acked = linked
        .link
        .master_events
        .iter()
        .position(|(_, e)| matches!(e, MasterEvent::Acked { seq: s, .. } if *s == seq))
        .expect("acked");
    let first_at_rest = |l: &LinkedRig| {
        l.link.master_events[acked..]
            .iter()
            .find_map(|(_, e)| match e {
                MasterEvent::Status(status) if at_rest(status.mode) => Some(status.mode),
                _ => None,
            })
    };
    linked
        .run_until(LIMIT_S, |l| first_at_rest(l).is_some())
        .expect("an at-rest status");
    linked.run_for(1.0);
    // The loop took the request from Fault to a plain hold. The first status the console
    // can take for the retraction's outcome says so; the loop's earlier `Fault`, reported
    // before it saw the request, used to arrive after the Ack and pass for it.
    assert_eq!(linked.rig.controller.mode(), RobotMode::Holding);
    assert_eq!(first_at_rest(&linked), Some(RobotMode::Holding));
}

#[test]
fn an_estop_from_the_console_latches_until_the_console_clears_it() {
    let mut linked = LinkedRig::new(rig());
    let later = landing_plan(&linked, 2);
    landed(&mut linked);
    command(
        &mut linked,
        CommandBody::EStop(EStop {
            reason: "operator".into(),
        }),
    )
    .expect("e-stop");
    assert_eq!(linked.rig.controller.mode(), RobotMode::EStop);
    assert_eq!(propose(&mut linked, later), Err(NackReason::EStopLatched));
    linked.run_for(5.0);
    assert_eq!(linked.rig.controller.mode(), RobotMode::EStop);
    command(&mut linked, CommandBody::EStopClear).expect("clear");
    linked.run_for(0.1);
    assert_eq!(linked.rig.controller.mode(), RobotMode::Holding);
    assert_under_cap(&linked);
}

#[test]
fn an_estop_at_the_ambulance_is_released_only_at_the_ambulance() {
    let mut linked = LinkedRig::new(rig());
    let plan = landing_plan(&linked, 1);
    propose(&mut linked, plan).expect("held");
    approve(&mut linked, 1).expect("approved");
    linked.run_for(1.0);
    let now = linked.link.now;
    linked.link.slave.local_estop(now, "button beside the bed");
    linked.tick();
    linked.tick();
    assert_eq!(linked.rig.controller.mode(), RobotMode::EStop);
    until_event(
        &mut linked,
        LIMIT_S,
        |e| matches!(e, MasterEvent::Fault(f) if f.code == teleecho_protocol::FaultCode::EStop),
    );
    assert!(matches!(
        command(&mut linked, CommandBody::EStopClear),
        Err(NackReason::InvalidState { .. })
    ));
    linked.run_for(1.0);
    assert!(linked.rig.robot.arm_sample().tip_velocity_m_per_s.norm() < 1e-3);
    let now = linked.link.now;
    linked.link.slave.local_estop_clear(now);
    linked.run_for(0.1);
    assert_eq!(linked.rig.controller.mode(), RobotMode::Holding);
    assert_still_for(&mut linked, 1.0);
}

#[test]
fn after_an_agent_restart_mid_contact_the_old_approval_is_unknown_and_nothing_moves() {
    let mut linked = LinkedRig::new(rig());
    landed(&mut linked);
    let old_approval = last_approval(&linked);
    // The agent restarts: new core, new supervisor, new controller; the arm (on its own
    // impedance controller) and the patient carry on. The console reconnects.
    let LinkedRig { mut rig, .. } = linked;
    let arm = teleecho_tests::robot::controller_arm(&rig.robot);
    rig.controller = teleecho_slave_core::robot::Controller::new(ControllerConfig::default(), arm);
    rig.controller.set_surface(std::sync::Arc::clone(&rig.view));
    let mut linked = LinkedRig::new(rig);
    let mut replay = old_approval;
    replay.nonce = teleecho_tests::sim::NONCE;
    replay.seq = 900;
    linked.link.inject_to_slave(&Message::Command(replay));
    assert!(matches!(
        answer_to(&mut linked, 900),
        Err(NackReason::UnknownPlan { .. })
    ));
    linked.run_for(5.0);
    assert_eq!(linked.rig.controller.mode(), RobotMode::Idle);
    assert_under_cap(&linked);
    let _ = MasterConfig::default();
}
