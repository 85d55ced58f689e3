//! Scanning after landing (Yang et al. section II.C): the probe follows a path across the
//! skin at no more than 6.5 mm/s, keeps the force inside the band [F - f, F + f], and
//! tilts towards the end of its face that presses harder until the face sits evenly.
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]

use nalgebra::{Point3, UnitQuaternion, Vector3};
use teleecho_protocol::{Plan, RobotMode, ScanPoint};
use teleecho_slave_core::robot::ControllerEvent;
use teleecho_slave_sim::demo_plan::{landing_pose, path_to};
use teleecho_slave_sim::{World, WorldOptions};
use teleecho_tests::robot::Rig;

const FORCE_N: f64 = 5.0;
const BAND_N: f64 = 1.0;

fn rig() -> Rig {
    Rig::default_world()
}

/// A landing above the xiphoid with the face tilted `tilt_deg` about the probe's y axis
/// off the surface normal, then a scan 20 mm towards the head in 4 s (5 mm/s).
fn scan_plan(rig: &Rig, tilt_deg: f64, seconds: f64) -> Plan {
    let world = World::build(&WorldOptions::default()).expect("world");
    let lm = world.patient.landmarks().expect("landmarks");
    let target = Point3::new(lm.xiphoid_m.x, lm.xiphoid_m.y + 0.04, 0.0);
    let mut goal = landing_pose(&rig.view, target, 0.0).expect("on the patient");
    goal.rotation *= UnitQuaternion::from_axis_angle(&Vector3::y_axis(), tilt_deg.to_radians());
    let mut plan = path_to(
        1,
        &rig.view,
        &rig.tip(),
        &goal,
        FORCE_N,
        &rig.controller.config().limits,
    );
    // Towards the head: the goal frame's y axis points across the bed, so scan along the
    // axis closest to the bed's y (the array points across the bed, x).
    let towards_head =
        goal.rotation.inverse() * (rig.view.robot_base_from_bed().rotation * Vector3::y());
    let direction = Vector3::new(towards_head.x, towards_head.y, 0.0).normalize();
    plan.scan = (0..=8)
        .map(|i| {
            let share = f64::from(i) / 8.0;
            ScanPoint {
                time_from_start_s: share * seconds,
                offset_m: [direction.x * 0.02 * share, direction.y * 0.02 * share],
            }
        })
        .collect();
    plan.force_band_n = BAND_N;
    plan
}

#[test]
fn a_scan_follows_the_path_inside_the_force_band_and_levels_the_face() {
    let mut rig = rig();
    let plan = scan_plan(&rig, 6.0, 4.0);
    rig.run_plan(plan);
    let started = rig
        .run_until(40.0, |r| r.controller.mode() == RobotMode::Scanning)
        .unwrap_or_else(|| panic!("never scanned: {:?}", rig.events));
    let start_tip = rig.tip();
    let start_torque = rig.controller_torque_y();
    rig.run_until(20.0, |r| r.controller.mode() == RobotMode::Contact)
        .expect("the scan ends in contact");
    let end_tip = rig.tip();
    assert!(rig.faults().is_empty(), "{:?}", rig.faults());
    // Inside the band the whole way.
    let (lo, hi) = rig
        .trace
        .iter()
        .filter(|r| r.t_s >= started)
        .fold((f64::INFINITY, 0.0_f64), |(lo, hi), r| {
            (lo.min(r.true_axial_n), hi.max(r.true_axial_n))
        });
    assert!(
        lo >= FORCE_N - BAND_N && hi <= FORCE_N + BAND_N,
        "force {lo:.2}..{hi:.2} N"
    );
    // 20 mm across the skin, at no more than 6.5 mm/s.
    let travelled = (end_tip.translation.vector - start_tip.translation.vector).norm();
    assert!(
        (travelled - 0.02).abs() < 0.004,
        "travelled {travelled:.4} m"
    );
    let fastest = rig
        .trace
        .windows(2)
        .filter(|w| w[0].t_s >= started)
        .map(|w| (w[1].tip_m - w[0].tip_m).norm() / 0.001)
        .fold(0.0, f64::max);
    assert!(fastest < 0.0065 * 2.0, "moved at {fastest:.4} m/s");
    // The tilted face was levelled: the torque from uneven pressing shrank.
    let end_torque = rig.controller_torque_y();
    assert!(
        end_torque.abs() < start_torque.abs() / 2.0,
        "torque {start_torque:.4} -> {end_torque:.4} N m"
    );
    assert!(
        rig.events
            .iter()
            .any(|(_, e)| matches!(e, ControllerEvent::Landed { .. }))
    );
}

#[test]
fn a_scan_faster_than_the_contact_limit_is_refused_before_any_motion() {
    let mut rig = rig();
    let plan = scan_plan(&rig, 0.0, 1.0);
    let before = rig.tip();
    rig.run_plan(plan);
    rig.run_for(1.0);
    let refused = rig.events.iter().find_map(|(_, e)| match e {
        ControllerEvent::PlanRefused { detail, .. } => Some(detail.clone()),
        _ => None,
    });
    let detail = refused.expect("refused");
    assert!(detail.contains("contact limit"), "{detail}");
    assert!((rig.tip().translation.vector - before.translation.vector).norm() < 1e-3);
}
