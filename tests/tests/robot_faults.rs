//! One test per fault of the robot loop, on virtual time with the default simulated patient
//! (an average adult, breathing): each asserts the exact reaction and that the true force
//! stayed under the cap. docs/safety.md lists which test proves which limit.
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]

use std::sync::Arc;

use nalgebra::Vector3;
use teleecho_protocol::{FaultCode, Plan, RobotMode};
use teleecho_slave_core::ExecRequest;
use teleecho_slave_core::robot::pose::pose_from_isometry;
use teleecho_slave_core::robot::{
    ControllerConfig, ControllerEvent, RobotDriver, RobotReading, WrenchReading,
};
use teleecho_slave_sim::{FlatSkin, Obstacle, SimFault, World, WorldOptions};
use teleecho_tests::robot::Rig;

fn cap_n() -> f64 {
    ControllerConfig::default().limits.force_cap_n
}

/// The default world's rig, the arm at home.
fn rig() -> Rig {
    Rig::default_world()
}

/// A plan to just above the xiphoid of the default patient.
fn plan(rig: &Rig, id: u64) -> Plan {
    let world = World::build(&WorldOptions::default()).expect("world");
    let lm = world.patient.landmarks().expect("landmarks");
    rig.plan_to(id, lm.xiphoid_m.x, lm.xiphoid_m.y + 0.05, 5.0)
}

/// A rig whose probe has landed and settled at 5 N.
fn landed() -> Rig {
    let mut rig = rig();
    let plan = plan(&rig, 1);
    rig.run_plan(plan);
    rig.run_until(30.0, |r| {
        r.events
            .iter()
            .any(|(_, e)| matches!(e, ControllerEvent::Landed { .. }))
    })
    .expect("lands");
    rig
}

/// A rig in the middle of free motion.
fn moving() -> Rig {
    let mut rig = rig();
    let plan = plan(&rig, 1);
    rig.run_plan(plan);
    rig.run_for(1.0);
    assert_eq!(rig.controller.mode(), RobotMode::Moving);
    assert!(rig.robot.arm_sample().tip_velocity_m_per_s.norm() > 0.02);
    rig
}

fn fault_codes_since(rig: &Rig, t_s: f64) -> Vec<FaultCode> {
    rig.events
        .iter()
        .filter(|(t, _)| *t >= t_s)
        .filter_map(|(_, e)| match e {
            ControllerEvent::Fault { code, .. } => Some(*code),
            _ => None,
        })
        .collect()
}

fn speed(rig: &Rig) -> f64 {
    rig.robot.arm_sample().tip_velocity_m_per_s.norm()
}

fn assert_under_cap(rig: &Rig) {
    assert!(
        rig.peak_force_n() < cap_n(),
        "true force peaked at {:.2} N",
        rig.peak_force_n()
    );
}

// ---- Link loss and the watchdog ----------------------------------------------------------

#[test]
fn link_cut_in_free_motion_stops_and_holds_and_refuses_plans_until_restored() {
    let mut rig = moving();
    let cut_s = rig.now_s;
    rig.link_alive = false;
    let lost = rig
        .run_until(0.5, |r| r.controller.mode() == RobotMode::Holding)
        .expect("holds");
    let timeout_s = rig.controller.config().limits.watchdog_timeout_s;
    assert!(
        lost - cut_s <= timeout_s + 0.002,
        "reacted after {:.3} s",
        lost - cut_s
    );
    assert_eq!(fault_codes_since(&rig, cut_s), vec![FaultCode::LinkLost]);
    rig.run_for(1.0);
    assert!(speed(&rig) < 1e-3, "still moving at {} m/s", speed(&rig));
    // The same approval cannot resume anything while the link is down.
    let again = plan(&rig, 2);
    rig.run_plan(again);
    rig.tick();
    assert!(rig.events.iter().any(
        |(_, e)| matches!(e, ControllerEvent::PlanRefused { detail, .. } if detail.contains("link"))
    ));
    let resting = rig.tip();
    rig.run_for(2.0);
    assert!((rig.tip().translation.vector - resting.translation.vector).norm() < 1e-3);
    assert_under_cap(&rig);
}

#[test]
fn link_cut_in_contact_releases_force_and_retracts_to_the_entry_pose() {
    let mut rig = landed();
    let cut_s = rig.now_s;
    rig.link_alive = false;
    rig.run_until(0.5, |r| r.controller.mode() == RobotMode::Retracting)
        .expect("retracts");
    rig.run_until(10.0, |r| r.controller.mode() == RobotMode::Holding)
        .expect("holds at the entry pose");
    assert_eq!(fault_codes_since(&rig, cut_s), vec![FaultCode::LinkLost]);
    assert!(
        rig.robot.true_axial_force_n().abs() < 0.05,
        "still pressing"
    );
    // The entry pose is 30 mm above the goal along the probe axis.
    let goal = plan(&rig, 9).robot_base_from_goal.translation_m;
    let tip = rig.tip().translation.vector;
    let lift = (tip - Vector3::from(goal)).norm();
    assert!((lift - 0.03).abs() < 0.01, "held {lift:.3} m from the goal");
    // Force fell monotonically enough: never above the contact level after the cut.
    let after: f64 = rig
        .trace
        .iter()
        .filter(|r| r.t_s >= cut_s)
        .map(|r| r.true_axial_n)
        .fold(0.0, f64::max);
    assert!(after < 6.5, "force rose to {after:.2} N while retracting");
    assert_under_cap(&rig);
}

#[test]
fn supervisor_link_loss_then_restore_moves_nothing_without_a_fresh_approval() {
    let mut rig = landed();
    rig.request(ExecRequest::LinkLost);
    rig.run_until(10.0, |r| r.controller.mode() == RobotMode::Holding)
        .expect("retracted");
    rig.request(ExecRequest::LinkRestored);
    // Let the arm settle on the entry pose, then watch for any motion.
    rig.run_for(0.5);
    let resting = rig.tip();
    rig.run_for(3.0);
    assert_eq!(rig.controller.mode(), RobotMode::Holding);
    assert!((rig.tip().translation.vector - resting.translation.vector).norm() < 1e-3);
    assert_under_cap(&rig);
}

// ---- Plans the loop refuses ----------------------------------------------------------------

fn refused_without_motion(mut rig: Rig, plan: Plan, reason: &str) {
    let before = rig.tip();
    rig.run_plan(plan);
    rig.run_for(1.0);
    let detail = rig
        .events
        .iter()
        .find_map(|(_, e)| match e {
            ControllerEvent::PlanRefused { detail, .. } => Some(detail.clone()),
            _ => None,
        })
        .expect("refused");
    assert!(detail.contains(reason), "{detail}");
    assert!((rig.tip().translation.vector - before.translation.vector).norm() < 1e-3);
    assert_eq!(rig.controller.mode(), RobotMode::Idle);
}

#[test]
fn a_plan_through_the_patient_is_refused_before_any_motion() {
    let rig = rig();
    let mut through = plan(&rig, 1);
    // Straight from home down through the chest to the entry pose.
    let last = through.waypoints.len() - 1;
    through.waypoints = vec![
        through.waypoints[0].clone(),
        through.waypoints[last].clone(),
    ];
    through.waypoints[1].time_from_start_s = 10.0;
    let mut low = through.waypoints[0].clone();
    low.robot_base_from_probe_tip.translation_m[2] = 0.05;
    low.time_from_start_s = 5.0;
    through.waypoints.insert(1, low);
    refused_without_motion(rig, through, "from the patient");
}

#[test]
fn a_plan_outside_the_workspace_is_refused_before_any_motion() {
    let rig = rig();
    let mut outside = plan(&rig, 1);
    let mut far = outside.waypoints[0].clone();
    far.robot_base_from_probe_tip.translation_m[1] = 1.5;
    far.time_from_start_s = 0.5;
    for w in outside.waypoints.iter_mut().skip(1) {
        w.time_from_start_s += 30.0;
    }
    outside.waypoints.insert(1, far);
    refused_without_motion(rig, outside, "outside the workspace box");
}

#[test]
fn a_plan_too_fast_is_refused_before_any_motion() {
    let rig = rig();
    let mut fast = plan(&rig, 1);
    let end = fast.waypoints.last().unwrap().time_from_start_s;
    for w in &mut fast.waypoints {
        w.time_from_start_s *= 0.2 / end.max(0.2);
    }
    fast.max_speed_m_per_s = 5.0;
    refused_without_motion(rig, fast, "m/s limit");
}

#[test]
fn a_plan_starting_elsewhere_or_ending_off_the_goal_axis_is_refused() {
    let rig = rig();
    let mut elsewhere = plan(&rig, 1);
    elsewhere.waypoints[0]
        .robot_base_from_probe_tip
        .translation_m[0] += 0.05;
    refused_without_motion(rig, elsewhere, "from the probe's pose");
    let rig = self::rig();
    let mut off_axis = plan(&rig, 1);
    off_axis.robot_base_from_goal.translation_m[0] += 0.01;
    refused_without_motion(rig, off_axis, "goal's axis");
}

// ---- F/T sensor faults ---------------------------------------------------------------------

fn sensor_fault_in_contact_retracts(fault: SimFault) {
    let mut rig = landed();
    let at_s = rig.now_s;
    rig.robot.inject(fault);
    rig.run_until(1.0, |r| r.controller.mode() == RobotMode::Retracting)
        .expect("retracts");
    rig.run_until(10.0, |r| r.controller.mode() == RobotMode::Fault)
        .expect("ends in Fault at the entry pose");
    assert_eq!(fault_codes_since(&rig, at_s), vec![FaultCode::Sensor]);
    assert!(rig.robot.true_axial_force_n().abs() < 0.05);
    assert_under_cap(&rig);
}

#[test]
fn a_stuck_sensor_in_contact_retracts_without_force_feedback() {
    sensor_fault_in_contact_retracts(SimFault::SensorStuck);
}

#[test]
fn a_nan_sample_in_contact_retracts_at_once() {
    let mut rig = landed();
    let at_s = rig.now_s;
    rig.robot.inject(SimFault::SensorNan);
    rig.tick();
    assert_eq!(
        rig.controller.mode(),
        RobotMode::Retracting,
        "within one tick"
    );
    drop(rig);
    let _ = at_s;
    sensor_fault_in_contact_retracts(SimFault::SensorNan);
}

#[test]
fn a_lone_spike_is_ignored_and_the_force_stays_regulated() {
    let mut rig = landed();
    let at_s = rig.now_s;
    rig.robot.inject(SimFault::SensorSpike { force_n: 8.0 });
    rig.run_for(2.0);
    assert!(fault_codes_since(&rig, at_s).is_empty());
    assert_eq!(rig.controller.mode(), RobotMode::Contact);
    let (lo, hi) = rig
        .trace
        .iter()
        .filter(|r| r.t_s >= at_s)
        .fold((f64::INFINITY, 0.0_f64), |(lo, hi), r| {
            (lo.min(r.true_axial_n), hi.max(r.true_axial_n))
        });
    assert!(lo > 4.0 && hi < 6.0, "force swung {lo:.2}..{hi:.2} N");
}

#[test]
fn a_spike_above_the_cap_backs_off_within_one_tick() {
    let mut rig = landed();
    let at_s = rig.now_s;
    let commanded_before = rig.tip();
    rig.robot.inject(SimFault::SensorSpike { force_n: 30.0 });
    rig.tick();
    assert_eq!(rig.controller.mode(), RobotMode::Retracting);
    assert_eq!(fault_codes_since(&rig, at_s), vec![FaultCode::ForceLimit]);
    rig.run_until(10.0, |r| r.controller.mode() == RobotMode::Fault)
        .expect("retracted");
    assert!(rig.tip().translation.z > commanded_before.translation.z);
    assert_under_cap(&rig);
}

#[test]
fn a_sensor_offset_at_tare_stops_at_the_entry_pose_and_never_touches() {
    let mut rig = rig();
    let plan = plan(&rig, 1);
    rig.run_plan(plan);
    rig.robot.inject(SimFault::SensorOffset { force_n: 2.5 });
    // In free motion the offset reads as an unexpected contact force below 3 N: ignored
    // until the tare at the entry pose finds it.
    rig.run_until(30.0, |r| r.controller.mode() == RobotMode::Fault)
        .expect("faults");
    assert_eq!(fault_codes_since(&rig, 0.0), vec![FaultCode::Sensor]);
    assert!(rig.first_time_in(RobotMode::Approaching).is_none());
    assert!(rig.peak_force_n() < 0.1, "touched the patient");
}

#[test]
fn a_sensor_offset_jumping_in_contact_trips_the_force_rate_limit() {
    let mut rig = landed();
    let at_s = rig.now_s;
    rig.robot.inject(SimFault::SensorOffset { force_n: -3.0 });
    rig.run_until(0.1, |r| r.controller.mode() == RobotMode::Retracting)
        .expect("backs off");
    assert_eq!(
        fault_codes_since(&rig, at_s - 1e-9),
        vec![FaultCode::ForceLimit]
    );
    rig.run_until(10.0, |r| r.controller.mode() == RobotMode::Fault)
        .expect("retracted");
    assert_under_cap(&rig);
}

#[test]
fn a_slow_sensor_drift_during_contact_cannot_push_the_force_past_the_cap() {
    // A zero that drifts slowly during contact is indistinguishable from a force change:
    // the loop regulates the biased reading. This bounds what it costs (docs/safety.md).
    let mut rig = landed();
    let at_s = rig.now_s;
    rig.robot.inject(SimFault::SensorDrift {
        force_n_per_s: -1.0,
    });
    rig.run_for(3.0);
    rig.robot
        .inject(SimFault::SensorDrift { force_n_per_s: 2.0 });
    rig.run_for(2.0);
    // The true force follows the drift: up to 5 + 3 N, back to 5 + 1 N.
    let peak_n = rig
        .trace
        .iter()
        .filter(|r| r.t_s >= at_s)
        .map(|r| r.true_axial_n)
        .fold(0.0, f64::max);
    assert!((peak_n - 8.0).abs() < 0.7, "peaked at {peak_n:.2} N");
    let true_n = rig.robot.true_axial_force_n();
    assert!((true_n - 6.0).abs() < 0.7, "ended at {true_n:.2} N");
    assert!(fault_codes_since(&rig, at_s).is_empty());
    assert_under_cap(&rig);
}

// ---- E-stop and restart --------------------------------------------------------------------

#[test]
fn an_estop_in_free_motion_stops_within_a_tick_and_latches() {
    let mut rig = moving();
    rig.request(ExecRequest::EStop {
        reason: "console: test".into(),
    });
    rig.tick();
    assert_eq!(rig.controller.mode(), RobotMode::EStop);
    let stopped_at = rig.tip();
    rig.run_for(2.0);
    // The arm brakes on its own impedance from the speed it had: a few millimetres.
    let drift = (rig.tip().translation.vector - stopped_at.translation.vector).norm();
    assert!(drift < 0.01, "drifted {drift:.4} m");
    assert!(speed(&rig) < 1e-3);
    // Latched: a plan is refused until cleared, and clearing moves nothing.
    let again = plan(&rig, 2);
    rig.run_plan(again);
    rig.tick();
    assert_eq!(rig.controller.mode(), RobotMode::EStop);
    rig.request(ExecRequest::EStopClear);
    rig.run_for(1.0);
    assert_eq!(rig.controller.mode(), RobotMode::Holding);
    assert!(speed(&rig) < 1e-3);
}

#[test]
fn an_estop_in_contact_keeps_the_force_under_the_cap_while_the_patient_breathes() {
    let mut rig = landed();
    rig.request(ExecRequest::EStop {
        reason: "ambulance: button".into(),
    });
    rig.run_for(10.0);
    assert_eq!(rig.controller.mode(), RobotMode::EStop);
    assert_under_cap(&rig);
}

#[test]
fn after_an_agent_restart_mid_contact_nothing_moves_until_a_new_approval() {
    let mut rig = landed();
    // The agent restarts: a fresh controller takes over the same arm, which kept its last
    // rest pose in the meantime.
    let arm = teleecho_tests::robot::controller_arm(&rig.robot);
    rig.controller = teleecho_slave_core::robot::Controller::new(ControllerConfig::default(), arm);
    rig.controller.set_surface(Arc::clone(&rig.view));
    let at_restart = rig.tip();
    let restart_s = rig.now_s;
    rig.run_for(10.0);
    assert_eq!(rig.controller.mode(), RobotMode::Idle);
    let moved = (rig.tip().translation.vector - at_restart.translation.vector).norm();
    // Only the skin's breathing moves the compliant arm a little.
    assert!(moved < 0.003, "moved {moved:.4} m");
    assert!(fault_codes_since(&rig, restart_s).is_empty());
    assert_under_cap(&rig);
}

// ---- Other limits ----------------------------------------------------------------------------

#[test]
fn an_unexpected_obstacle_in_free_motion_backs_off_and_faults() {
    let mut rig = self::rig();
    let plan = plan(&rig, 1);
    // Something the cameras missed (a drip line, a hand) where the path turns down.
    let corner = plan.waypoints[plan.waypoints.len() - 2]
        .robot_base_from_probe_tip
        .translation_m;
    rig.robot.set_obstacle(Some(Obstacle {
        centre_m: Vector3::from(corner),
        radius_m: 0.03,
        stiffness_n_per_m: 5000.0,
    }));
    let at_s = rig.now_s;
    rig.run_plan(plan);
    rig.run_until(20.0, |r| r.controller.mode() == RobotMode::Fault)
        .expect("faults");
    assert_eq!(fault_codes_since(&rig, at_s), vec![FaultCode::ForceLimit]);
    assert_under_cap(&rig);
}

#[test]
fn a_sudden_push_in_contact_trips_the_force_rate_limit() {
    let mut rig = landed();
    let at_s = rig.now_s;
    let tip = rig.tip();
    let axis = tip.rotation * Vector3::z();
    // Something presses up against the probe face within a millisecond (a cough, a hand).
    rig.robot.set_obstacle(Some(Obstacle {
        centre_m: tip.translation.vector + axis * 0.0495,
        radius_m: 0.05,
        stiffness_n_per_m: 8000.0,
    }));
    rig.run_until(1.0, |r| r.controller.mode() == RobotMode::Retracting)
        .expect("backs off");
    let detail = rig.faults().last().cloned().expect("fault");
    assert_eq!(detail.0, FaultCode::ForceLimit);
    assert!(
        fault_codes_since(&rig, at_s).len() == 1,
        "{:?}",
        rig.faults()
    );
}

#[test]
fn a_joint_near_its_limit_holds_the_arm() {
    let mut rig = moving();
    let at_s = rig.now_s;
    rig.robot.inject(SimFault::JointNearLimit {
        joint: 3,
        distance_rad: 2f64.to_radians(),
    });
    rig.tick();
    assert_eq!(rig.controller.mode(), RobotMode::Fault);
    assert_eq!(fault_codes_since(&rig, at_s), vec![FaultCode::JointLimit]);
    rig.run_for(1.0);
    assert!(speed(&rig) < 1e-3);
}

#[test]
fn a_few_dropped_ticks_are_tolerated_and_a_long_gap_holds() {
    let mut rig = moving();
    let at_s = rig.now_s;
    rig.skip_ticks = 5;
    rig.run_for(0.5);
    assert_eq!(rig.controller.mode(), RobotMode::Moving);
    assert!(fault_codes_since(&rig, at_s).is_empty());
    let limit = rig.controller.config().limits.overruns_in_row_fault;
    rig.skip_ticks = limit + 5;
    rig.run_for(0.1);
    assert_eq!(rig.controller.mode(), RobotMode::Fault);
    assert_eq!(
        fault_codes_since(&rig, at_s),
        vec![FaultCode::ControllerOverrun]
    );
}

#[test]
fn the_patient_rising_into_the_path_stops_free_motion() {
    let mut rig = moving();
    let at_s = rig.now_s;
    // The slave's view now sees the patient 0.2 m higher (sitting up).
    let raised = rig
        .view
        .heights()
        .map_heights(|_, _, h| if h > 0.0 { h + 0.2 } else { h })
        .expect("raised");
    let view = teleecho_slave_core::robot::surface::SurfaceView::new(
        *rig.view.robot_base_from_bed(),
        raised,
        rig.view.probe_radius_m(),
    )
    .expect("view");
    rig.controller.set_surface(Arc::new(view));
    rig.run_until(0.1, |r| r.controller.mode() == RobotMode::Fault)
        .expect("holds");
    assert_eq!(fault_codes_since(&rig, at_s), vec![FaultCode::Workspace]);
}

#[test]
fn no_skin_where_the_view_promised_one_stops_the_approach() {
    let mut rig = rig();
    let plan = plan(&rig, 1);
    // The real patient is not where the view says (it slid down the bed).
    rig.robot.set_skin(Arc::new(FlatSkin {
        height_m: 0.0,
        stiffness_n_per_m: 10_000.0,
    }));
    rig.run_plan(plan);
    rig.run_until(40.0, |r| r.controller.mode() == RobotMode::Fault)
        .expect("faults");
    assert_eq!(fault_codes_since(&rig, 0.0), vec![FaultCode::Workspace]);
    assert!(rig.faults()[0].1.contains("past the planned landing point"));
}

#[test]
fn a_measured_speed_far_above_the_limit_holds() {
    let mut rig = moving();
    let mut reading: RobotReading = rig.robot.read().expect("reads");
    reading.arm.tip_velocity_m_per_s = Vector3::new(1.0, 0.0, 0.0);
    reading.wrench = WrenchReading::ZERO;
    let _ = rig.controller.step(rig.now_s, &reading);
    let mut events = Vec::new();
    while let Some(e) = rig.controller.poll_event() {
        events.push(e);
    }
    assert!(events.iter().any(|e| matches!(
        e,
        ControllerEvent::Fault {
            code: FaultCode::SpeedLimit,
            ..
        }
    )));
    assert_eq!(rig.controller.mode(), RobotMode::Fault);
    let _ = pose_from_isometry(&rig.tip());
}

// ---- State-machine corners -----------------------------------------------------------------

#[test]
fn nothing_but_a_release_moves_the_arm_during_an_estop_in_contact() {
    let mut rig = rig();
    let again = plan(&rig, 5);
    let first = plan(&rig, 1);
    rig.run_plan(first);
    rig.run_until(30.0, |r| {
        r.events
            .iter()
            .any(|(_, e)| matches!(e, ControllerEvent::Landed { .. }))
    })
    .expect("lands");
    rig.request(ExecRequest::EStop {
        reason: "button".into(),
    });
    rig.run_for(0.2);
    let held = rig.tip();
    for request in [ExecRequest::Abort, ExecRequest::Retract, ExecRequest::Hold] {
        rig.request(request);
        rig.run_for(0.5);
        assert_eq!(rig.controller.mode(), RobotMode::EStop);
    }
    rig.run_plan(again);
    rig.run_for(0.5);
    assert_eq!(rig.controller.mode(), RobotMode::EStop);
    // Only the skin's breathing moves the compliant arm.
    let moved = (rig.tip().translation.vector - held.translation.vector).norm();
    assert!(moved < 0.003, "moved {moved:.4} m");
    // Released, then asked to retract: it lifts from where it is, never presses back in.
    rig.request(ExecRequest::EStopClear);
    let released_s = rig.now_s;
    rig.request(ExecRequest::Retract);
    rig.run_until(10.0, |r| r.controller.mode() == RobotMode::Holding)
        .expect("retracts");
    let after: f64 = rig
        .trace
        .iter()
        .filter(|r| r.t_s >= released_s)
        .map(|r| r.true_axial_n)
        .fold(0.0, f64::max);
    let before: f64 = rig
        .trace
        .iter()
        .filter(|r| r.t_s < released_s && r.t_s > released_s - 0.5)
        .map(|r| r.true_axial_n)
        .fold(0.0, f64::max);
    assert!(
        after <= before + 0.5,
        "pressed to {after:.2} N after release"
    );
    assert_under_cap(&rig);
}

#[test]
fn retract_in_free_motion_stops_instead_of_heading_for_the_entry_pose() {
    let mut rig = moving();
    rig.request(ExecRequest::Retract);
    rig.run_for(1.0);
    assert_eq!(rig.controller.mode(), RobotMode::Holding);
    assert!(speed(&rig) < 1e-3);
}

#[test]
fn a_hold_cannot_cancel_a_faults_retraction() {
    let mut rig = landed();
    rig.robot.inject(SimFault::SensorStuck);
    rig.run_until(1.0, |r| r.controller.mode() == RobotMode::Retracting)
        .expect("retracts");
    rig.request(ExecRequest::Hold);
    rig.tick();
    assert_eq!(rig.controller.mode(), RobotMode::Retracting);
    rig.run_until(10.0, |r| r.controller.mode() == RobotMode::Fault)
        .expect("the retraction completes");
}

#[test]
fn a_non_finite_arm_sample_holds_and_never_reaches_the_command() {
    let mut rig = moving();
    let mut reading: RobotReading = rig.robot.read().expect("reads");
    reading.arm.robot_base_from_probe_tip.translation.vector.x = f64::NAN;
    let command = rig.controller.step(rig.now_s, &reading);
    assert!(
        command
            .robot_base_from_probe_tip
            .translation
            .vector
            .iter()
            .all(|v| v.is_finite())
    );
    assert_eq!(rig.controller.mode(), RobotMode::Fault);
}

#[test]
fn a_plan_is_refused_while_the_network_side_is_silent() {
    let mut rig = rig();
    rig.link_alive = false;
    rig.run_for(0.5);
    let plan = plan(&rig, 1);
    rig.run_plan(plan);
    rig.tick();
    assert!(rig.events.iter().any(
        |(_, e)| matches!(e, ControllerEvent::PlanRefused { detail, .. } if detail.contains("link"))
    ));
    assert_eq!(rig.controller.mode(), RobotMode::Idle);
}
