//! A plan inside the default envelope, shared by the tests.
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]
#![allow(dead_code)]

use teleecho_protocol::{Plan, PlanId, Pose, Waypoint};

/// A 5 cm descent above the simulated arm's home pose in 1 s (0.05 m/s).
pub fn descent(id: u64) -> Plan {
    let start = Pose {
        translation_m: [0.5, 0.0, 0.45],
        rotation_xyzw: [1.0, 0.0, 0.0, 0.0],
    };
    let end = Pose {
        translation_m: [0.5, 0.0, 0.40],
        ..start
    };
    Plan {
        plan_id: PlanId(id),
        label: format!("descent {id}"),
        waypoints: vec![
            Waypoint {
                time_from_start_s: 0.0,
                robot_base_from_probe_tip: start,
            },
            Waypoint {
                time_from_start_s: 1.0,
                robot_base_from_probe_tip: end,
            },
        ],
        robot_base_from_goal: end,
        contact_force_n: 5.0,
        max_speed_m_per_s: 0.1,
        scan: Vec::new(),
        force_band_n: 1.0,
    }
}

/// A landing plan the default simulated ambulance accepts: from the arm's home pose to the
/// skin a little above the xiphoid of the default patient, checked like any console's.
pub fn landing(id: u64) -> Plan {
    use teleecho_slave_core::robot::ControllerConfig;
    use teleecho_slave_sim::{World, WorldOptions};
    let world = World::build(&WorldOptions::default()).expect("default world");
    let landmarks = world.patient.landmarks().expect("landmarks");
    let target = nalgebra::Point3::new(landmarks.xiphoid_m.x, landmarks.xiphoid_m.y + 0.05, 0.0);
    let arm = teleecho_tests::robot::controller_arm(&world.robot);
    teleecho_slave_sim::demo_plan::landing_plan(
        id,
        &world.view,
        &arm,
        &world.robot.arm_sample(),
        target,
        5.0,
        &ControllerConfig::default().limits,
    )
    .expect("a reachable landing")
}
