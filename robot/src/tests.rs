//! The arm's kinematics against the data sheet, finite differences and round trips; the
//! description's wire form.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "tests fail by panicking"
)]

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::iiwa::{
    D_BS_M, D_EW_M, D_SE_M, D_WF_M, JOINT_LIMITS_RAD, MAX_JOINT_VELOCITIES_RAD_PER_S,
};
use crate::ik::rotation_vector;
use crate::probe::PROBE_TIP_OFFSET_M;
use crate::*;

/// xorshift64*: a tiny deterministic generator (slave-core has no `rand`).
struct XorShift(u64);

impl XorShift {
    fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// Uniform in [-1, 1).
    fn symmetric(&mut self) -> f64 {
        let unit = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        2.0 * unit - 1.0
    }

    /// A configuration uniformly inside `fraction` of the soft limits.
    fn configuration(&mut self, arm: &Arm, fraction: f64) -> [f64; JOINTS] {
        let soft = arm.soft_limits_rad();
        std::array::from_fn(|joint| self.symmetric() * soft[joint] * fraction)
    }
}

fn pose_errors(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    let position = (a.translation.vector - b.translation.vector).norm();
    let rotation = a.rotation.angle_to(&b.rotation);
    (position, rotation)
}

fn assert_within_soft_limits(arm: &Arm, q: &[f64; JOINTS]) {
    let soft = arm.soft_limits_rad();
    for (joint, (angle, limit)) in q.iter().zip(soft).enumerate() {
        assert!(
            angle.abs() <= limit + 1e-12,
            "joint {joint} at {angle} beyond {limit}"
        );
    }
    assert!(arm.within_limits(q));
}

/// The probe pointing straight down (probe z along base −z) at `(x, y, z)`.
fn pointing_down(x: f64, y: f64, z: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
    )
}

/// A bent-elbow configuration with the probe roughly pointing down in front of the robot.
const BENT_RAD: [f64; JOINTS] = [0.0, 0.6, 0.0, -1.5, 0.0, 1.0, 0.0];

#[test]
fn zero_pose_points_straight_up() {
    let arm = Arm::default();
    let flange = arm.robot_base_from_flange(&[0.0; JOINTS]);
    let expected = Vector3::new(0.0, 0.0, D_BS_M + D_SE_M + D_EW_M + D_WF_M);
    assert!(
        (flange.translation.vector - expected).norm() < 1e-12,
        "{flange}"
    );
    assert!((flange.translation.vector.z - 1.266).abs() < 1e-12);
    assert!(flange.rotation.angle() < 1e-12);
    let tip = arm.robot_base_from_probe_tip(&[0.0; JOINTS]);
    assert!((tip.translation.vector.z - (1.266 + PROBE_TIP_OFFSET_M)).abs() < 1e-12);
}

#[test]
fn joint_directions_match_the_robot() {
    // A2 leans the arm toward +x; A4 about −y bends the forearm back toward −x.
    let arm = Arm::iiwa7(Isometry3::identity());
    let mut q = [0.0; JOINTS];
    q[1] = 0.1;
    assert!(arm.robot_base_from_flange(&q).translation.vector.x > 0.0);
    let mut q = [0.0; JOINTS];
    q[3] = 0.1;
    assert!(arm.robot_base_from_flange(&q).translation.vector.x < 0.0);
    // A1 turns about +z: the leaning arm swings toward +y.
    let q = [0.5, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0];
    assert!(arm.robot_base_from_flange(&q).translation.vector.y > 0.0);
}

#[test]
fn jacobian_matches_finite_differences() {
    let arm = Arm::default();
    let mut rng = XorShift(0x9E37_79B9_7F4A_7C15);
    let h = 1e-6;
    for _ in 0..10 {
        let q = rng.configuration(&arm, 1.0);
        let jacobian = arm.probe_tip_jacobian(&q);
        for joint in 0..JOINTS {
            let mut plus = q;
            let mut minus = q;
            plus[joint] += h;
            minus[joint] -= h;
            let tip_plus = arm.robot_base_from_probe_tip(&plus);
            let tip_minus = arm.robot_base_from_probe_tip(&minus);
            let linear = (tip_plus.translation.vector - tip_minus.translation.vector) / (2.0 * h);
            let delta = tip_plus.rotation * tip_minus.rotation.inverse();
            let angular = rotation_vector(&delta.to_rotation_matrix().into_inner()) / (2.0 * h);
            let column = jacobian.column(joint);
            for row in 0..3 {
                assert!(
                    (column[row] - linear[row]).abs() < 1e-6,
                    "q {q:?} joint {joint}"
                );
                assert!(
                    (column[row + 3] - angular[row]).abs() < 1e-6,
                    "q {q:?} joint {joint}"
                );
            }
        }
    }
}

#[test]
fn ik_round_trips_random_configurations() {
    let arm = Arm::default();
    let mut rng = XorShift(0x0123_4567_89AB_CDEF);
    let mut worst_iterations = 0;
    let mut total_iterations = 0;
    let count = 200;
    for _ in 0..count {
        let q = rng.configuration(&arm, 1.0);
        let target = arm.robot_base_from_probe_tip(&q);
        let seed = arm.clamp_to_soft_limits(&std::array::from_fn(|joint| {
            q[joint] + 0.1 * rng.symmetric()
        }));
        let solution = arm
            .solve_probe_tip(&target, &seed)
            .unwrap_or_else(|error| panic!("q {q:?} seed {seed:?}: {error}"));
        let (position, rotation) =
            pose_errors(&arm.robot_base_from_probe_tip(&solution.q), &target);
        assert!(position < IK_POSITION_TOLERANCE_M, "{position} m");
        assert!(rotation < IK_ROTATION_TOLERANCE_RAD, "{rotation} rad");
        assert!((position - solution.position_error_m).abs() < 1e-9);
        assert_within_soft_limits(&arm, &solution.q);
        worst_iterations = worst_iterations.max(solution.iterations);
        total_iterations += solution.iterations;
    }
    println!(
        "cold IK: mean {} worst {worst_iterations} iterations",
        f64::from(total_iterations) / f64::from(count)
    );
}

/// Follows a scanning-like path (sweeping in x, drifting in y and z, rolling and
/// yawing), `ds` of path parameter per 1 ms tick, each solve seeded with the previous
/// solution. Returns the most iterations and the largest joint change of any tick.
fn follow_path(arm: &Arm, ds: f64, ticks: u32) -> (u32, f64) {
    let path = |s: f64| {
        Isometry3::from_parts(
            Translation3::new(0.5 + 0.1 * (5.0 * s).sin(), 0.2 * s, 0.25 - 0.05 * s),
            UnitQuaternion::from_euler_angles(std::f64::consts::PI + 0.3 * s, 0.2 * s, s),
        )
    };
    let mut q = arm.solve_probe_tip(&path(0.0), &BENT_RAD).unwrap().q;
    let mut worst_iterations = 0;
    let mut largest_step_rad: f64 = 0.0;
    for tick in 1..=ticks {
        let target = path(f64::from(tick) * ds);
        let solution = arm.solve_probe_tip(&target, &q).unwrap();
        assert_within_soft_limits(arm, &solution.q);
        worst_iterations = worst_iterations.max(solution.iterations);
        for (new, old) in solution.q.iter().zip(&q) {
            largest_step_rad = largest_step_rad.max((new - old).abs());
        }
        q = solution.q;
    }
    (worst_iterations, largest_step_rad)
}

#[test]
fn warm_started_ik_converges_in_a_few_iterations() {
    // Up to 0.5 mm and 1 mrad per tick: 0.5 m/s at 1 kHz, well above scanning speeds.
    let (worst_iterations, _) = follow_path(&Arm::default(), 1e-3, 1000);
    println!("warm IK: worst {worst_iterations} iterations");
    assert!(worst_iterations <= 5, "{worst_iterations} iterations");
}

#[test]
fn warm_started_ik_moves_the_joints_smoothly() {
    // At scanning speed (up to 5 cm/s, 0.1 rad/s) no joint may jump, and the null-space
    // pull must not add a fast self-motion: every joint stays below its rated speed.
    let (_, largest_step_rad) = follow_path(&Arm::default(), 1e-4, 2000);
    let slowest_rad_per_tick = MAX_JOINT_VELOCITIES_RAD_PER_S[0] * 1e-3;
    println!("warm IK: largest joint step {largest_step_rad:e} rad per tick");
    assert!(
        largest_step_rad < slowest_rad_per_tick,
        "{largest_step_rad} rad per tick"
    );
}

#[test]
fn a_converged_seed_takes_no_iterations() {
    let arm = Arm::default();
    let target = arm.robot_base_from_probe_tip(&BENT_RAD);
    let solution = arm.solve_probe_tip(&target, &BENT_RAD).unwrap();
    assert_eq!(solution.iterations, 0);
    assert_eq!(solution.q, BENT_RAD);
}

#[test]
fn unreachable_target_is_reported() {
    let arm = Arm::default();
    let target = pointing_down(2.0, 0.0, 0.3);
    match arm.solve_probe_tip(&target, &BENT_RAD) {
        Err(IkError::Unreachable {
            position_error_m, ..
        }) => {
            assert!(position_error_m > 0.5, "{position_error_m}");
        }
        other => panic!("expected Unreachable, got {other:?}"),
    }
}

#[test]
fn non_finite_inputs_are_rejected() {
    let arm = Arm::default();
    let nan_target = pointing_down(f64::NAN, 0.0, 0.3);
    assert_eq!(
        arm.solve_probe_tip(&nan_target, &BENT_RAD),
        Err(IkError::NonFinite)
    );
    let infinite_target = pointing_down(0.5, f64::INFINITY, 0.3);
    assert_eq!(
        arm.solve_probe_tip(&infinite_target, &BENT_RAD),
        Err(IkError::NonFinite)
    );
    let mut nan_seed = BENT_RAD;
    nan_seed[4] = f64::NAN;
    let target = pointing_down(0.5, 0.0, 0.3);
    assert_eq!(
        arm.solve_probe_tip(&target, &nan_seed),
        Err(IkError::NonFinite)
    );
    let broken_tool = Arm::iiwa7(Isometry3::translation(0.0, 0.0, f64::NAN));
    assert_eq!(
        broken_tool.solve_probe_tip(&target, &BENT_RAD),
        Err(IkError::NonFinite)
    );
}

#[test]
fn ultrasound_poses_are_reachable() {
    let arm = Arm::default();
    for target in [
        pointing_down(0.5, 0.0, 0.25),
        pointing_down(0.65, 0.2, 0.15),
    ] {
        for seed in [BENT_RAD, [0.0; JOINTS]] {
            let solution = arm
                .solve_probe_tip(&target, &seed)
                .unwrap_or_else(|error| panic!("{target} from {seed:?}: {error}"));
            let (position, rotation) =
                pose_errors(&arm.robot_base_from_probe_tip(&solution.q), &target);
            assert!(position < IK_POSITION_TOLERANCE_M, "{position} m");
            assert!(rotation < IK_ROTATION_TOLERANCE_RAD, "{rotation} rad");
            assert_within_soft_limits(&arm, &solution.q);
            println!(
                "tip at {:?} from {seed:?}: {:?} in {} iterations",
                target.translation.vector.as_slice(),
                solution.q,
                solution.iterations
            );
        }
    }
}

#[test]
fn limits_and_margin() {
    let arm = Arm::default();
    assert!(arm.within_limits(&[0.0; JOINTS]));
    assert_eq!(arm.near_limit(&[0.0; JOINTS]), None);
    let mut q = [0.0; JOINTS];
    q[3] = -(JOINT_LIMITS_RAD[3] - 0.01);
    q[5] = JOINT_LIMITS_RAD[5] - 0.02;
    let (joint, distance) = arm.near_limit(&q).unwrap();
    assert_eq!(joint, 3);
    assert!((distance - 0.01).abs() < 1e-12);
    assert!(arm.within_limits(&q));
    q[6] = JOINT_LIMITS_RAD[6] + 0.01;
    assert!(!arm.within_limits(&q));
    let mut q = [0.0; JOINTS];
    q[2] = f64::NAN;
    assert!(!arm.within_limits(&q));
    assert_eq!(arm.near_limit(&q).map(|(joint, _)| joint), Some(2));
    // A joint clamped onto its soft limit counts as near.
    let clamped = arm.clamp_to_soft_limits(&[10.0; JOINTS]);
    assert_eq!(arm.near_limit(&clamped).map(|(joint, _)| joint), Some(0));
    assert!(arm.within_limits(&clamped));
    assert!((JOINT_LIMITS_RAD[6] - 175f64.to_radians()).abs() < 1e-15);
    assert!((MAX_JOINT_VELOCITIES_RAD_PER_S[3] - 130f64.to_radians()).abs() < 1e-15);
}

#[test]
fn targets_beyond_the_limits_are_solved_with_the_other_joints() {
    // The probe pointing down with its x along the base's +x needs A7 at 180° in the
    // planar elbow-up pose; the solver has to use the redundancy instead.
    let arm = Arm::default();
    let target = pointing_down(0.55, -0.1, 0.2);
    let seed = [0.0, 0.6, 0.0, -1.5, 0.0, 1.0, JOINT_LIMITS_RAD[6]];
    let solution = arm.solve_probe_tip(&target, &seed).unwrap();
    assert_within_soft_limits(&arm, &solution.q);
}

/// The default ambulance: the iiwa 7 with the linear probe, mounted at a bed pose.
fn default_model() -> RobotModel {
    let bed_from_robot_base = Isometry3::from_parts(
        Translation3::new(-0.45, 0.0, 0.1),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.4),
    );
    RobotModel::new(
        iiwa::MODEL_NAME,
        Arm::default(),
        ProbeModel::default(),
        bed_from_robot_base,
        15.0,
    )
}

#[test]
fn a_description_round_trips_to_the_same_kinematics() {
    let model = default_model();
    let back = RobotModel::from_description(&model.describe()).unwrap();
    assert_eq!(
        back.arm.kinematics, model.arm.kinematics,
        "exact, sines included"
    );
    assert_eq!(back.arm.joint_margin_rad, model.arm.joint_margin_rad);
    assert_eq!(back.probe.model, model.probe.model);
    let q = BENT_RAD;
    let (a, b) = (
        model.arm.robot_base_from_probe_tip(&q),
        back.arm.robot_base_from_probe_tip(&q),
    );
    assert!((a.translation.vector - b.translation.vector).norm() < 1e-12);
    assert!(a.rotation.angle_to(&b.rotation) < 1e-12);
    assert!(
        (back.bed_from_robot_base.translation.vector
            - model.bed_from_robot_base.translation.vector)
            .norm()
            < 1e-12
    );
}

#[test]
fn a_shortened_link_moves_the_flange_and_the_solver_follows_it() {
    let model = default_model();
    let mut description = model.describe();
    description.arm.joints[2].d_m -= 0.05;
    let short = RobotModel::from_description(&description).unwrap();
    let top = short.arm.robot_base_from_flange(&[0.0; JOINTS]);
    assert!((top.translation.vector.z - (1.266 - 0.05)).abs() < 1e-12);
    // A pose the default arm reaches in its bent posture: the short arm reaches it too,
    // with other joint angles, and its own forward kinematics confirms the solution.
    let target = model.arm.robot_base_from_probe_tip(&BENT_RAD);
    let solution = short.arm.solve_probe_tip(&target, &BENT_RAD).unwrap();
    let reached = short.arm.robot_base_from_probe_tip(&solution.q);
    assert!((reached.translation.vector - target.translation.vector).norm() < 1e-3);
    assert!(
        solution
            .q
            .iter()
            .zip(BENT_RAD)
            .any(|(a, b)| (a - b).abs() > 1e-3)
    );
}

#[test]
fn a_non_zero_link_length_bends_the_chain() {
    // One joint with a = 0.1 m: at q = 0 the flange moves 0.1 m along that frame's x.
    let mut arm = Arm::iiwa7(Isometry3::identity());
    arm.kinematics.joints[6].a_m = 0.1;
    let flange = arm.robot_base_from_flange(&[0.0; JOINTS]);
    assert!((flange.translation.vector - Vector3::new(0.1, 0.0, 1.266)).norm() < 1e-12);
    // The Jacobian still matches finite differences with the offset.
    let q = BENT_RAD;
    let jacobian = arm.probe_tip_jacobian(&q);
    let h = 1e-6;
    for joint in 0..JOINTS {
        let (mut plus, mut minus) = (q, q);
        plus[joint] += h;
        minus[joint] -= h;
        let linear = (arm.robot_base_from_probe_tip(&plus).translation.vector
            - arm.robot_base_from_probe_tip(&minus).translation.vector)
            / (2.0 * h);
        for row in 0..3 {
            assert!((jacobian[(row, joint)] - linear[row]).abs() < 1e-6);
        }
    }
}

#[test]
fn hostile_descriptions_are_refused() {
    let good = default_model().describe();
    let mut cases = Vec::new();
    let mut d = good.clone();
    d.arm.joints[0].d_m = f64::NAN;
    cases.push(d);
    let mut d = good.clone();
    d.arm.joints[3].limit_rad = -1.0;
    cases.push(d);
    let mut d = good.clone();
    d.arm.joints[1].a_m = 50.0;
    cases.push(d);
    let mut d = good.clone();
    d.probe.flange_from_probe_tip.rotation_xyzw = [0.0; 4];
    cases.push(d);
    let mut d = good.clone();
    d.probe.face_length_m = 0.0;
    cases.push(d);
    let mut d = good.clone();
    d.joint_margin_rad = 4.0;
    cases.push(d);
    let mut d = good.clone();
    d.force_cap_n = f64::INFINITY;
    cases.push(d);
    let mut d = good;
    d.arm.model = "x".repeat(1000);
    cases.push(d);
    for (i, case) in cases.iter().enumerate() {
        assert!(
            matches!(
                RobotModel::from_description(case),
                Err(DescriptionError::Invalid(_))
            ),
            "case {i}"
        );
    }
}
