//! Holding the force while the skin moves. The force loop's commanded depth once ran ahead
//! of what the setpoint shaper (contact speed and acceleration limits) let through; a
//! disturbance large enough to hit those limits (a landing's transient on some bodies, a
//! cough) then left the loop ringing in a self-sustained cycle of about ±1.3 N at 3 Hz for
//! as long as the probe stayed (force.rs module docs). These replay the cases found.
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use nalgebra::{Isometry3, Point2, Translation3, UnitQuaternion, Vector3};
use teleecho_body::Breathing;
use teleecho_protocol::RobotMode;
use teleecho_slave_core::robot::ControllerConfig;
use teleecho_slave_core::robot::surface::{HeightField, SurfaceView};
use teleecho_slave_sim::robot::probe_tool_for;
use teleecho_slave_sim::tissue::CHEST_STIFFNESS_N_PER_M;
use teleecho_slave_sim::{SimRobotConfig, Skin, SkinPoint};
use teleecho_tests::approach::{HOLD_BAND_N, SETPOINT_N, land};
use teleecho_tests::robot::Rig;

/// A plane of chest tissue tilted `tilt_rad` about the bed's x axis (falling towards the
/// head, like the upper chest), breathing along bed z, with one cough: a smooth bump of
/// `cough_m` lasting `cough_s` from `cough_at_s` (f64 bits; set once the probe is on).
struct TiltedChest {
    height_m: f64,
    centre_y_m: f64,
    tilt_rad: f64,
    breathing: Breathing,
    cough_at_s: AtomicU64,
    cough_s: f64,
    cough_m: f64,
}

impl TiltedChest {
    fn rest_height_m(&self, y_m: f64) -> f64 {
        self.height_m - self.tilt_rad.tan() * (y_m - self.centre_y_m)
    }

    fn cough_m(&self, t_s: f64) -> f64 {
        let u = (t_s - f64::from_bits(self.cough_at_s.load(Ordering::Relaxed))) / self.cough_s;
        if (0.0..1.0).contains(&u) {
            self.cough_m * (std::f64::consts::PI * u).sin().powi(2)
        } else {
            0.0
        }
    }
}

impl Skin for TiltedChest {
    fn skin_at(&self, x_m: f64, y_m: f64, t_s: f64) -> Option<SkinPoint> {
        if x_m.abs() > 0.2 || (y_m - self.centre_y_m).abs() > 0.1 {
            return None;
        }
        let breathing_m = self.breathing.chest_amplitude_m * self.breathing.phase(t_s);
        Some(SkinPoint {
            height_m: self.rest_height_m(y_m) + breathing_m + self.cough_m(t_s),
            normal: Vector3::new(0.0, self.tilt_rad.sin(), self.tilt_rad.cos()),
            stiffness_n_per_m: CHEST_STIFFNESS_N_PER_M,
        })
    }
}

#[test]
fn a_cough_on_a_breathing_chest_tilted_40_degrees_leaves_no_ringing() {
    const CELL_M: f64 = 0.003;
    let chest = Arc::new(TiltedChest {
        height_m: 0.2,
        centre_y_m: 0.1,
        tilt_rad: 40f64.to_radians(),
        breathing: Breathing::default(),
        cough_at_s: AtomicU64::new(f64::INFINITY.to_bits()),
        cough_s: 0.3,
        cough_m: 0.002,
    });
    // The slave sees the skin at full inhalation, as the simulated ambulance does.
    let (nx, ny) = (150, 80);
    let origin = Point2::new(-0.225, chest.centre_y_m - 0.12);
    let heights = (0..nx * ny)
        .map(|k| {
            let y_m = origin.y + ((k / nx) as f64 + 0.5) * CELL_M;
            (chest.rest_height_m(y_m) + chest.breathing.chest_amplitude_m) as f32
        })
        .collect();
    let field = HeightField::new(origin, CELL_M, nx, ny, heights).unwrap();
    let robot = SimRobotConfig::default();
    let view = SurfaceView::new(robot.bed_from_robot_base.inverse(), field, 0.02).unwrap();
    let mut rig = Rig::new(
        Arc::clone(&chest) as Arc<dyn Skin>,
        view,
        ControllerConfig::default(),
    );
    let plan = rig.plan_to(1, 0.0, chest.centre_y_m, SETPOINT_N);
    rig.run_plan(plan);
    let touched_s = rig
        .run_until(30.0, |r| r.controller.mode() == RobotMode::Contact)
        .expect("touches");
    // Settle, hold 3 s of breathing, cough, hold 8 s more.
    let cough_at_s = touched_s + 4.0;
    chest
        .cough_at_s
        .store(cough_at_s.to_bits(), Ordering::Relaxed);
    let cough_end_s = cough_at_s + chest.cough_s;
    let axis = rig.tip().rotation * Vector3::z();
    let inward = -(rig.robot.bed_from_robot_base().rotation.inverse()
        * Vector3::new(0.0, 40f64.to_radians().sin(), 40f64.to_radians().cos()));
    assert!(
        axis.angle(&inward) < 0.02,
        "lands along the normal, 40 degrees off vertical"
    );
    rig.run_until(20.0, |r| r.now_s > cough_end_s + 8.0);
    assert!(rig.faults().is_empty(), "faults {:?}", rig.faults());
    let range = |from_s: f64, to_s: f64| {
        rig.trace
            .iter()
            .filter(|r| (from_s..to_s).contains(&r.t_s))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), r| {
                (lo.min(r.true_axial_n), hi.max(r.true_axial_n))
            })
    };
    let in_band =
        |(lo, hi): (f64, f64)| lo >= SETPOINT_N - HOLD_BAND_N && hi <= SETPOINT_N + HOLD_BAND_N;
    let breathing = range(touched_s + 1.0, cough_at_s);
    assert!(in_band(breathing), "while breathing: {breathing:?} N");
    // The cough itself may push the force out of the band; a second later it is back and
    // stays (before, it kept ringing between about 3.6 and 6.4 N).
    let after = range(cough_end_s + 1.0, rig.now_s);
    assert!(in_band(after), "after the cough: {after:?} N");
    let settled = range(rig.now_s - 3.0, rig.now_s);
    assert!(settled.1 - settled.0 < 0.3, "still ringing: {settled:?} N");
}

/// The robot placement before the cart moved to the patient's right: 0.55 m to the
/// patient's left, 0.1 m below the bed top, facing across the bed, the probe mounted
/// straight; home 0.35 m above the bed centre. `raise_m` lifts it (with the same home
/// joints).
fn former_placement(raise_m: f64) -> SimRobotConfig {
    let bed_from_robot_base = Isometry3::from_parts(
        Translation3::new(0.55, 0.0, -0.1 + raise_m),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI),
    );
    SimRobotConfig {
        bed_from_robot_base,
        flange_from_probe_tip: probe_tool_for(&bed_from_robot_base),
        home_rad: [0.0, 0.386, 0.0, -1.121, 0.0, 1.635, 0.0],
        ..SimRobotConfig::default()
    }
}

#[test]
fn landings_that_rang_while_breathing_now_hold() {
    // robot_approach's scenario 46 at the former placement, and 57 with the robot base
    // raised 0.2 m: their landing transients started the cycle (3.7-6.7 N while holding).
    for (seed, robot) in [(46, former_placement(0.0)), (57, former_placement(0.2))] {
        let landing = land(seed, robot);
        eprintln!("seed {seed}: {landing:?}");
        landing.assert_accepted(seed);
    }
}
