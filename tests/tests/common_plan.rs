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
    }
}
