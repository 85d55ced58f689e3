//! The planner against a simulated patient: plans for the default body's exam targets pass
//! the ambulance's own check for the simulated iiwa and clear the true surface, and goals
//! under an obstacle, beyond reach or off the patient are refused.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]

use nalgebra::{Isometry3, Point3, Vector3};
use teleecho_protocol::{Plan, PlanId};
use teleecho_robot_model::{Arm, DEFAULT_JOINT_MARGIN_RAD};
use teleecho_slave_core::robot::{ArmSample, ControllerConfig, RobotLimits, check_plan};
use teleecho_slave_sim::{World, WorldOptions};

use teleecho_master_core::plan::*;

/// The arm's real inverse kinematics as a reach model, warm-started along the path like
/// the ambulance's check.
struct IkReach {
    arm: Arm,
    home: [f64; 7],
    seed: [f64; 7],
}

impl ReachModel for IkReach {
    fn reaches(&mut self, pose: &Isometry3<f64>) -> bool {
        match self.arm.solve_probe_tip(pose, &self.seed) {
            Ok(solution) if self.arm.near_limit(&solution.q).is_none() => {
                self.seed = solution.q;
                true
            }
            _ => false,
        }
    }

    fn restart(&mut self) {
        self.seed = self.home;
    }
}

struct Scene {
    world: World,
    robot_base_from_bed: Isometry3<f64>,
    cloud: SurfaceCloud,
    obstacles: ObstacleSet,
    cloud_points: Vec<Point3<f64>>,
    model_vertices: Vec<Point3<f64>>,
    model_triangles: Vec<[u32; 3]>,
    body: BodyFrame,
    arm: Arm,
    now: ArmSample,
    limits: RobotLimits,
}

/// A deterministic pseudo-random number in [-1, 1].
fn jitter(k: u64) -> f64 {
    let mut x = k.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xD1B5_4A32_D192_ED03;
    x ^= x >> 31;
    x = x.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x ^= x >> 27;
    (x >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

fn scene() -> Scene {
    let world = World::build(&WorldOptions::default()).expect("default world");
    let robot_base_from_bed = world.robot.bed_from_robot_base().inverse();
    // The live cloud: the skin seen from above on a 10 mm grid (the voxel size), 2 mm
    // noise, cropped 15 mm above the bed top like the ambulance's region of interest.
    let heights = world.patient.heights();
    let mut cloud_points = Vec::new();
    let (lo, hi) = (heights.origin_m(), heights.far_corner_m());
    let mut k = 0u64;
    let mut y = lo.y;
    while y < hi.y {
        let mut x = lo.x;
        while x < hi.x {
            let h = heights.height_m(x, y);
            if h > 0.015 {
                k += 1;
                let noisy = Point3::new(x, y, h + 0.002 * jitter(k));
                cloud_points.push(robot_base_from_bed * noisy);
            }
            x += 0.01;
        }
        y += 0.01;
    }
    // The "fitted model": the true body sunk by 4 mm (a fit that sits a little inside).
    let mesh = world.patient.mesh();
    let model_vertices: Vec<Point3<f64>> = mesh
        .vertices_m
        .iter()
        .map(|v| robot_base_from_bed * Point3::new(v.x, v.y, v.z - 0.004))
        .collect();
    let model_triangles = mesh.triangles.clone();
    let obstacles = ObstacleSet::new(
        &model_vertices,
        &model_triangles,
        &cloud_points,
        0.005,
        0.02,
    );
    let cloud = SurfaceCloud::new(&cloud_points, 0.02);
    let mut arm = *world.robot.arm();
    arm.joint_margin_rad = DEFAULT_JOINT_MARGIN_RAD;
    let now = world.robot.arm_sample();
    let limits = ControllerConfig::default().limits;
    Scene {
        body: BodyFrame::from_bed(&robot_base_from_bed),
        robot_base_from_bed,
        world,
        cloud,
        obstacles,
        cloud_points,
        model_vertices,
        model_triangles,
        arm,
        now,
        limits,
    }
}

impl Scene {
    fn reach(&self) -> IkReach {
        IkReach {
            arm: self.arm,
            home: self.now.joint_positions_rad,
            seed: self.now.joint_positions_rad,
        }
    }

    fn target(&self, in_bed: Point3<f64>) -> Point3<f64> {
        self.robot_base_from_bed * in_bed
    }

    /// Plans a landing at `target_m`, trying in-plane rotations nearest the default first
    /// (as the loopback's simple planner does), with the real IK as reach model.
    fn plan(
        &self,
        name: &str,
        target_m: &Point3<f64>,
        config: &PlannerConfig,
    ) -> Result<PlannedLanding, PlanRefusal> {
        let mut last = PlanRefusal::InvalidInput("no rotation tried");
        for degrees in [
            0.0f64, 15.0, -15.0, 30.0, -30.0, 45.0, -45.0, 60.0, -60.0, 90.0, -90.0,
        ] {
            let orientation = ProbeOrientation::Across {
                in_plane_rad: degrees.to_radians(),
            };
            let landing = landing_pose(
                &self.cloud,
                target_m,
                &Vector3::z(),
                &self.body,
                &orientation,
                &LandingConfig::default(),
            )?;
            let mut reach = self.reach();
            match plan_landing(
                PlanId(1),
                name,
                &self.now.robot_base_from_probe_tip,
                &landing,
                &self.obstacles,
                &mut reach,
                config,
            ) {
                Ok(planned) => return Ok(planned),
                Err(refusal @ PlanRefusal::Unreachable { .. }) => last = refusal,
                Err(other) => return Err(other),
            }
        }
        Err(last)
    }

    /// The exam targets of the default body, bed frame (on or near the skin).
    fn targets(&self) -> Vec<(&'static str, Point3<f64>)> {
        let l = self.world.patient.landmarks().expect("landmarks");
        let mix = |a: &Point3<f64>, b: &Point3<f64>, s: f64| a + (b - a) * s;
        let ruq = mix(&l.xiphoid_m, &l.chest_right_m, 0.35);
        let luq = mix(&l.xiphoid_m, &l.chest_left_m, 0.35);
        let upper_blue_right = mix(
            &mix(&l.sternal_notch_m, &l.xiphoid_m, 0.35),
            &l.chest_right_m,
            0.45,
        );
        let upper_blue_left = mix(
            &mix(&l.sternal_notch_m, &l.xiphoid_m, 0.35),
            &l.chest_left_m,
            0.45,
        );
        vec![
            (
                "above xiphoid",
                Point3::new(l.xiphoid_m.x, l.xiphoid_m.y + 0.05, l.xiphoid_m.z),
            ),
            ("FAST RUQ", ruq),
            ("FAST LUQ", luq),
            (
                "FAST suprapubic",
                mix(&l.pubic_symphysis_m, &l.navel_m, 0.3),
            ),
            ("navel", l.navel_m),
            ("BLUE upper right", upper_blue_right),
            ("BLUE upper left", upper_blue_left),
        ]
    }
}

/// Checks the waypoints numerically: speed, finite-difference acceleration and angular
/// speed within the given limits.
fn assert_timing(plan: &Plan, config: &PlannerConfig) {
    let poses: Vec<(f64, Isometry3<f64>)> = plan
        .waypoints
        .iter()
        .map(|w| {
            (
                w.time_from_start_s,
                isometry_from_pose(&w.robot_base_from_probe_tip),
            )
        })
        .collect();
    let v = config.arc_limits.speed_m_per_s;
    let a = config.arc_limits.accel_m_per_s2;
    let w = config.arc_limits.angular_speed_rad_per_s;
    let velocity = |p: &(f64, Isometry3<f64>), q: &(f64, Isometry3<f64>)| {
        (q.1.translation.vector - p.1.translation.vector) / (q.0 - p.0)
    };
    for pair in poses.windows(2) {
        let [p, q] = pair else { continue };
        assert!(q.0 > p.0, "times increase");
        let speed = velocity(p, q).norm();
        assert!(speed <= v * 1.001, "speed {speed} above {v}");
        let rate = p.1.rotation.angle_to(&q.1.rotation) / (q.0 - p.0);
        assert!(rate <= w * 1.001, "angular speed {rate} above {w}");
    }
    for triple in poses.windows(3) {
        let [p, q, r] = triple else { continue };
        let accel = (velocity(q, r) - velocity(p, q)).norm() / ((r.0 - p.0) / 2.0);
        assert!(accel <= a * 1.05, "acceleration {accel} above {a}");
    }
}

#[test]
fn plans_for_every_target_pass_the_ambulance_check_and_clear_the_true_surface() {
    let scene = scene();
    let config = PlannerConfig::default();
    let mesh = scene.world.patient.mesh();
    let period_s = scene.world.patient.breathing().period_s();
    // The true surface at four phases of the breath, robot base frame.
    let truths: Vec<ObstacleSet> = (0..4)
        .map(|i| {
            let surface = scene
                .world
                .patient
                .surface_at(period_s * f64::from(i) / 4.0);
            let vertices: Vec<Point3<f64>> = surface
                .vertices_m
                .iter()
                .map(|v| scene.robot_base_from_bed * v)
                .collect();
            ObstacleSet::from_mesh(&vertices, &mesh.triangles)
        })
        .collect();
    let mut planned = 0;
    for (name, in_bed) in scene.targets() {
        let target = scene.target(in_bed);
        let result = scene.plan(name, &target, &config);
        let landing = match result {
            Ok(landing) => landing,
            Err(refusal) => panic!("{name}: refused: {refusal}"),
        };
        let summary = landing.summary;
        assert!(
            summary.min_clearance_m >= config.margin_m + config.surface_motion_m,
            "{name}: {summary:?}"
        );
        for truth in &truths {
            let clearance = min_plan_clearance_m(&landing.plan, truth, &config.probe, 0.005, 0.1);
            assert!(
                clearance >= config.margin_m,
                "{name}: {:.1} mm from the true surface",
                clearance * 1e3
            );
        }
        assert_timing(&landing.plan, &config);
        if let Err(refusal) = check_plan(
            &landing.plan,
            &scene.limits,
            &scene.arm,
            Some(&scene.world.view),
            &scene.now,
        ) {
            panic!("{name}: the ambulance refuses: {refusal}");
        }
        // Landing within the tolerances the report will use: axis along the true normal.
        let goal = landing.landing.robot_base_from_goal;
        let tip_in_bed =
            scene.robot_base_from_bed.inverse() * Point3::from(goal.translation.vector);
        let true_h = scene
            .world
            .patient
            .heights()
            .height_m(tip_in_bed.x, tip_in_bed.y);
        assert!(
            (tip_in_bed.z - true_h).abs() < 0.005,
            "{name}: {:.1} mm off the skin",
            (tip_in_bed.z - true_h) * 1e3
        );
        let true_normal = scene.robot_base_from_bed
            * scene
                .world
                .patient
                .heights()
                .normal(tip_in_bed.x, tip_in_bed.y);
        let axis_error_deg = (goal.rotation * Vector3::z())
            .angle(&-true_normal)
            .to_degrees();
        assert!(
            axis_error_deg < 10.0,
            "{name}: axis {axis_error_deg:.1} deg off the normal"
        );
        assert_eq!(
            summary.hash,
            teleecho_protocol::PlanHash::of(&landing.plan).expect("hash")
        );
        eprintln!(
            "{name}: {} waypoints, {:.2} m, {:.1} s, middle z {:.3} m, clearance {:.1} mm, axis error {:.1} deg",
            summary.waypoints,
            summary.length_m,
            summary.duration_s,
            summary.middle_m.z,
            summary.min_clearance_m * 1e3,
            axis_error_deg
        );
        planned += 1;
    }
    assert_eq!(planned, 7);
}

#[test]
fn a_goal_under_an_obstacle_is_refused() {
    let scene = scene();
    let l = *scene.world.patient.landmarks().expect("landmarks");
    let target = scene.target(l.navel_m);
    // A forearm held 70 mm over the navel: a slab of points 0.2 m x 0.1 m.
    let mut points = scene.cloud_points.clone();
    for j in -5..=5 {
        for i in -10..=10 {
            let p = Point3::new(
                l.navel_m.x + f64::from(i) * 0.01,
                l.navel_m.y + f64::from(j) * 0.01,
                l.navel_m.z + 0.07,
            );
            points.push(scene.robot_base_from_bed * p);
        }
    }
    let obstacles = ObstacleSet::new(
        &scene.model_vertices,
        &scene.model_triangles,
        &points,
        0.005,
        0.02,
    );
    // The landing still finds the skin (the surface layer nearest the target), not the slab.
    let cloud = SurfaceCloud::new(&points, 0.02);
    let landing = landing_pose(
        &cloud,
        &target,
        &Vector3::z(),
        &scene.body,
        &ProbeOrientation::default(),
        &LandingConfig::default(),
    )
    .expect("landing");
    let skin = scene.world.patient.heights();
    let in_bed = scene.robot_base_from_bed.inverse() * landing.surface_point_m;
    assert!(
        (in_bed.z - skin.height_m(in_bed.x, in_bed.y)).abs() < 0.005,
        "{in_bed:?}"
    );
    let mut reach = scene.reach();
    let result = plan_landing(
        PlanId(2),
        "under",
        &scene.now.robot_base_from_probe_tip,
        &landing,
        &obstacles,
        &mut reach,
        &PlannerConfig::default(),
    );
    assert!(
        matches!(result, Err(PlanRefusal::EntryBlocked { .. })),
        "{result:?}"
    );
}

#[test]
fn a_wall_too_high_to_pass_leaves_no_clear_arc() {
    let scene = scene();
    let l = *scene.world.patient.landmarks().expect("landmarks");
    let target = scene.target(l.navel_m);
    let landing = landing_pose(
        &scene.cloud,
        &target,
        &Vector3::z(),
        &scene.body,
        &ProbeOrientation::default(),
        &LandingConfig::default(),
    )
    .expect("landing");
    // A ring wall of points around the navel, 0.12 m out, from the skin up to 0.5 m above it.
    let mut points = scene.cloud_points.clone();
    for k in 0..200 {
        let angle = f64::from(k) * std::f64::consts::TAU / 200.0;
        for z in 0..50 {
            let p = Point3::new(
                l.navel_m.x + 0.12 * angle.cos(),
                l.navel_m.y + 0.12 * angle.sin(),
                l.navel_m.z + f64::from(z) * 0.01,
            );
            points.push(scene.robot_base_from_bed * p);
        }
    }
    let obstacles = ObstacleSet::new(
        &scene.model_vertices,
        &scene.model_triangles,
        &points,
        0.005,
        0.02,
    );
    let config = PlannerConfig {
        middle_max_z_m: 0.7,
        ..PlannerConfig::default()
    };
    let mut reach = ReachShell::default();
    let result = plan_landing(
        PlanId(3),
        "walled",
        &scene.now.robot_base_from_probe_tip,
        &landing,
        &obstacles,
        &mut reach,
        &config,
    );
    match result {
        Err(PlanRefusal::NoClearArc {
            min_clearance_mm,
            required_mm,
        }) => {
            assert!(min_clearance_mm < required_mm);
        }
        other => panic!("expected NoClearArc, got {other:?}"),
    }
}

#[test]
fn goals_beyond_reach_or_off_the_patient_are_refused() {
    let scene = scene();
    // On top of the knee, far down the bed: on the patient, out of the arm's reach (the
    // base stands beside the lower chest, 1 m away).
    let heights = scene.world.patient.heights();
    let y = -0.85;
    let x = (-30..=30)
        .map(|i| f64::from(i) * 0.01)
        .max_by(|a, b| heights.height_m(*a, y).total_cmp(&heights.height_m(*b, y)))
        .expect("samples");
    let shin = scene.target(Point3::new(x, y, heights.height_m(x, y)));
    let landing = landing_pose(
        &scene.cloud,
        &shin,
        &Vector3::z(),
        &scene.body,
        &ProbeOrientation::default(),
        &LandingConfig::default(),
    );
    if let Ok(landing) = landing {
        let mut reach = ReachShell::default();
        let result = plan_landing(
            PlanId(4),
            "shin",
            &scene.now.robot_base_from_probe_tip,
            &landing,
            &scene.obstacles,
            &mut reach,
            &PlannerConfig::default(),
        );
        assert!(
            matches!(result, Err(PlanRefusal::Unreachable { what: "goal", .. })),
            "{result:?}"
        );
    } else {
        panic!("expected a landing on the shin, got {landing:?}");
    }
    // Beside the bed: no surface.
    let beside = scene.target(Point3::new(-0.6, 0.0, 0.1));
    let result = landing_pose(
        &scene.cloud,
        &beside,
        &Vector3::z(),
        &scene.body,
        &ProbeOrientation::default(),
        &LandingConfig::default(),
    );
    assert!(
        matches!(result, Err(PlanRefusal::OffSurface { .. })),
        "{result:?}"
    );
}

#[test]
fn degenerate_inputs_are_refused_without_panicking() {
    let scene = scene();
    let l = *scene.world.patient.landmarks().expect("landmarks");
    let landing = landing_pose(
        &scene.cloud,
        &scene.target(l.navel_m),
        &Vector3::z(),
        &scene.body,
        &ProbeOrientation::default(),
        &LandingConfig::default(),
    )
    .expect("landing");
    let config = PlannerConfig::default();
    let start = scene.now.robot_base_from_probe_tip;
    let mut reach = ReachShell::default();
    let mut nan_start = start;
    nan_start.translation.x = f64::NAN;
    assert!(matches!(
        plan_landing(
            PlanId(5),
            "nan",
            &nan_start,
            &landing,
            &scene.obstacles,
            &mut reach,
            &config
        ),
        Err(PlanRefusal::InvalidInput(_))
    ));
    let mut nan_landing = landing;
    nan_landing.robot_base_from_goal.translation.z = f64::NAN;
    assert!(
        plan_landing(
            PlanId(5),
            "nan",
            &start,
            &nan_landing,
            &scene.obstacles,
            &mut reach,
            &config
        )
        .is_err()
    );
    let bad = PlannerConfig {
        waypoint_period_s: 0.0,
        ..PlannerConfig::default()
    };
    assert!(
        plan_landing(
            PlanId(5),
            "bad",
            &start,
            &landing,
            &scene.obstacles,
            &mut reach,
            &bad
        )
        .is_err()
    );
    // Already at the arc's end: a plan of the straight approach alone, still valid.
    let mut at_lead = landing.robot_base_from_entry;
    at_lead.translation.vector += landing.outward_normal * config.approach_lead_m;
    let planned = plan_landing(
        PlanId(6),
        "here",
        &at_lead,
        &landing,
        &scene.obstacles,
        &mut reach,
        &config,
    )
    .expect("a plan from the arc's end");
    assert!(planned.plan.waypoints.len() >= 2);
    // Nothing to avoid at all.
    let empty = ObstacleSet::new(&[], &[], &[], 0.0, 0.02);
    let planned = plan_landing(
        PlanId(7),
        "empty",
        &start,
        &landing,
        &empty,
        &mut reach,
        &config,
    )
    .expect("a plan");
    assert!((planned.summary.min_clearance_m - 0.1).abs() < 1e-12);
    assert_timing(&planned.plan, &config);
}

#[test]
fn cardiac_priors_tilt_the_probe_and_still_pass_the_ambulance_check() {
    let scene = scene();
    let l = *scene.world.patient.landmarks().expect("landmarks");
    let mix = |a: &Point3<f64>, b: &Point3<f64>, s: f64| a + (b - a) * s;
    // Left parasternal, about the 3rd-4th intercostal space.
    let parasternal = mix(
        &mix(&l.sternal_notch_m, &l.xiphoid_m, 0.6),
        &l.chest_left_m,
        0.2,
    );
    let config = PlannerConfig::default();
    let mut planned = 0;
    for view in [
        CardiacView::ParasternalLongAxis,
        CardiacView::ParasternalShortAxis,
    ] {
        let prior = view.prior_mean();
        let orientation = ProbeOrientation::Prior { prior, tilt: true };
        let landing = landing_pose(
            &scene.cloud,
            &scene.target(parasternal),
            &Vector3::z(),
            &scene.body,
            &orientation,
            &LandingConfig::default(),
        )
        .expect("landing");
        let axis = landing.robot_base_from_goal.rotation * Vector3::z();
        let tilt = axis.angle(&-landing.outward_normal);
        let expected = (prior.roll_rad.cos() * prior.pitch_rad.cos()).acos();
        assert!((tilt - expected).abs() < 1e-9, "{view:?}: tilt {tilt}");
        let mut reach = scene.reach();
        let result = plan_landing(
            PlanId(8),
            "cardiac",
            &scene.now.robot_base_from_probe_tip,
            &landing,
            &scene.obstacles,
            &mut reach,
            &config,
        );
        match result {
            Ok(landing) => {
                if let Err(refusal) = check_plan(
                    &landing.plan,
                    &scene.limits,
                    &scene.arm,
                    Some(&scene.world.view),
                    &scene.now,
                ) {
                    panic!("{view:?}: the ambulance refuses: {refusal}");
                }
                planned += 1;
            }
            Err(refusal) => panic!("{view:?}: {refusal}"),
        }
    }
    assert_eq!(planned, 2, "parasternal views planned");
}
