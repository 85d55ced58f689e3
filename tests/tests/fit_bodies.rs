//! The console's fit against human bodies (teleecho-body): a small model built from
//! MakeHuman bodies with `build_model`, clouds sampled from a body's top surface (a 10 mm
//! grid, Kinect-like noise, bed edges, stray points, NaN) in the robot base frame.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]

use std::sync::{Arc, OnceLock};

use nalgebra::{Isometry3, Point3};
use teleecho_body::{BodyMesh, BodyParams, Landmarks, PatientPose, synthesize};
use teleecho_geometry::fit_rigid_weighted;

use teleecho_master_core::fit::*;
use teleecho_master_core::plan::ObstacleSet;
use teleecho_master_core::shape::{BuildOptions, ShapeModel, build_model};
use teleecho_slave_core::robot::surface::HeightField;
use teleecho_testkit::bodies::params;
use teleecho_tests::eval::{TorsoCrop, torso_crop};

/// The simulated ambulance's `robot_base_from_bed` (docs/frames.md).
fn robot_base_from_bed() -> Isometry3<f64> {
    teleecho_slave_sim::robot::default_bed_from_robot_base().inverse()
}

struct TestModel {
    model: ShapeModel,
    /// Body vertex index of each model point.
    body_index: Vec<u32>,
}

/// Torso vertices (neck to pubis, arms off) chosen on the average body, and a model over
/// 16 bodies.
fn test_model() -> &'static TestModel {
    static MODEL: OnceLock<TestModel> = OnceLock::new();
    MODEL.get_or_init(|| {
        let TorsoCrop {
            body_index,
            triangles,
        } = torso_crop(&synthesize(&BodyParams::default()).unwrap());
        let mut shapes = Vec::new();
        for gender in [0.0, 1.0] {
            for weight in [0.3, 0.8] {
                for muscle in [0.3, 0.7] {
                    for (age, height) in [(0.4, 0.4), (0.8, 0.6)] {
                        let body =
                            synthesize(&params(gender, age, muscle, weight, height, 0.5)).unwrap();
                        shapes.push(
                            body_index
                                .iter()
                                .map(|&i| body.vertices_m[i as usize])
                                .collect(),
                        );
                    }
                }
            }
        }
        let built = build_model(
            &shapes,
            &triangles,
            &BuildOptions {
                variance_share: 0.99,
                ..BuildOptions::default()
            },
            &mut |_| {},
        )
        .unwrap();
        TestModel {
            model: built.model,
            body_index,
        }
    })
}

/// A tiny deterministic generator (no dependency): uniform and normal samples.
struct Lcg(u64);

impl Lcg {
    fn uniform(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// The top surface of `body` (bed frame) on a 10 mm grid inside the ambulance's region of
/// interest, with 1.425e-3 z² noise at 1.25 m, bed edge rails, `stray` random points and a
/// few NaN, in the robot base frame.
fn cloud_of(body: &BodyMesh, seed: u64, stray: usize) -> Vec<[f32; 3]> {
    let heights = (!body.vertices_m.is_empty()).then(|| {
        HeightField::from_triangles(&body.vertices_m, &body.triangles, 0.01, 0.05).unwrap()
    });
    let mut rng = Lcg(seed);
    let sigma = 1.425e-3 * 1.25 * 1.25;
    let t = robot_base_from_bed();
    let mut points = Vec::new();
    let push = |p: Point3<f64>, points: &mut Vec<[f32; 3]>| {
        let inside =
            p.x.abs() <= 0.4 && (-0.25..=0.75).contains(&p.y) && (0.015..=0.415).contains(&p.z);
        if inside {
            let q = t * p;
            points.push([q.x as f32, q.y as f32, q.z as f32]);
        }
    };
    if let Some(heights) = &heights {
        for i in 0..heights.nx() {
            for j in 0..heights.ny() {
                let Some(h) = heights.cell_height_m(i, j) else {
                    continue;
                };
                let c = heights.cell_centre_m(i, j);
                push(Point3::new(c.x, c.y, h + sigma * rng.normal()), &mut points);
            }
        }
    }
    // Bed rails 30 mm high along both sides.
    for k in 0..100 {
        let y = -0.25 + f64::from(k) * 0.01;
        push(Point3::new(-0.39, y, 0.03), &mut points);
        push(Point3::new(0.39, y, 0.03), &mut points);
    }
    for _ in 0..stray {
        let p = Point3::new(
            0.8 * rng.uniform() - 0.4,
            rng.uniform() - 0.25,
            0.4 * rng.uniform() + 0.015,
        );
        push(p, &mut points);
    }
    points.extend([[f32::NAN, 0.0, 0.0], [0.0, f32::NAN, f32::NAN]]);
    points
}

/// Distance from each of `queries` to the mesh (exact, capped at 60 mm).
fn surface_distances(
    queries: &[Point3<f64>],
    mesh: &[Point3<f64>],
    triangles: &[[u32; 3]],
) -> Vec<f64> {
    let surface = ObstacleSet::from_mesh(mesh, triangles);
    queries
        .iter()
        .map(|q| surface.distance_m(q, 0.06))
        .collect()
}

/// What a fit got wrong against the true body.
struct Errors {
    /// RMS distance of the fitted front vertices to the true body surface, metres.
    anterior_rms_m: f64,
    /// RMS distance of the fitted front vertices to their own true counterparts, metres
    /// (tangential slip included).
    vertex_rms_m: f64,
    /// Rigid pose error against the mean's Procrustes fit onto the true torso.
    translation_m: f64,
    rotation_rad: f64,
}

fn errors(fit: &Fit, body_in_bed: &BodyMesh) -> Errors {
    let tm = test_model();
    let t = robot_base_from_bed();
    let truth: Vec<Point3<f64>> = tm
        .body_index
        .iter()
        .map(|&i| t * body_in_bed.vertices_m[i as usize])
        .collect();
    let normals = vertex_normals(&truth, &tm.model.triangles);
    let fitted = fit.shape_in_robot_base(&tm.model).unwrap();
    let (mut sum2, mut n) = (0.0, 0);
    let mut front = Vec::new();
    for ((f, tr), nv) in fitted.iter().zip(&truth).zip(&normals) {
        if nv.z > 0.5 {
            sum2 += (f - tr).norm_squared();
            n += 1;
            front.push(*f);
        }
    }
    let body_rb: Vec<Point3<f64>> = body_in_bed.vertices_m.iter().map(|v| t * v).collect();
    let d = surface_distances(&front, &body_rb, &body_in_bed.triangles);
    let surface_rms = (d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64).sqrt();
    let reference = fit_rigid_weighted(&tm.model.mean_m, &truth, None)
        .unwrap()
        .to_from_from;
    let diff = reference.inverse() * fit.robot_base_from_model;
    Errors {
        anterior_rms_m: surface_rms,
        vertex_rms_m: (sum2 / f64::from(n)).sqrt(),
        translation_m: diff.translation.vector.norm(),
        rotation_rad: diff.rotation.angle(),
    }
}

fn report(label: &str, fit: &Fit, e: &Errors) {
    eprintln!(
        "{label}: anterior RMS {:.2} mm (vertex {:.2} mm), pose {:.2} mm / {:.2} deg, residual {:.2} mm, inliers {:.0} %, \
         max |l|/sd {:.2}, iterations {}, trustworthy {} {:?}",
        e.anterior_rms_m * 1e3,
        e.vertex_rms_m * 1e3,
        e.translation_m * 1e3,
        e.rotation_rad.to_degrees(),
        fit.quality.rms_m * 1e3,
        fit.quality.inlier_share * 100.0,
        fit.quality.max_param_sd,
        fit.quality.iterations,
        fit.quality.trustworthy,
        fit.quality.reason
    );
}

#[test]
fn acquires_training_and_unseen_bodies_from_the_cloud_alone() {
    let tm = test_model();
    eprintln!(
        "test model: {} points, {} modes",
        tm.model.n_points(),
        tm.model.n_modes()
    );
    for (label, p) in [
        ("average", BodyParams::default()),
        ("unseen", params(0.3, 0.65, 0.45, 0.65, 0.55, 0.4)),
        ("training", params(1.0, 0.8, 0.7, 0.8, 0.6, 0.5)),
    ] {
        let body = synthesize(&p).unwrap();
        let cloud = cloud_of(&body, 3, 60);
        let fit = fit_cloud(
            &tm.model,
            &cloud,
            &InitialGuess::Auto,
            &FitOptions::default(),
        )
        .unwrap();
        let e = errors(&fit, &body);
        report(label, &fit, &e);
        assert!(e.rotation_rad.to_degrees() < 2.0, "{label}");
        assert!(e.anterior_rms_m < 0.006, "{label}");
        assert!(fit.quality.inlier_share > 0.6, "{label}");
        assert!(fit.quality.rms_m < 0.004, "{label}");
        assert_eq!(fit.quality.rejected_points, 2);
    }
}

#[test]
fn finds_a_patient_lying_the_other_way_and_shifted() {
    let tm = test_model();
    let pose = PatientPose {
        x_m: 0.04,
        y_m: 0.08,
        yaw_rad: std::f64::consts::PI + 0.1,
    };
    let body = synthesize(&params(0.7, 0.5, 0.5, 0.4, 0.5, 0.5))
        .unwrap()
        .posed(&pose);
    let cloud = cloud_of(&body, 5, 0);
    let fit = fit_cloud(
        &tm.model,
        &cloud,
        &InitialGuess::Auto,
        &FitOptions::default(),
    )
    .unwrap();
    let e = errors(&fit, &body);
    report("turned", &fit, &e);
    assert!(e.rotation_rad.to_degrees() < 2.0);
    assert!(e.anterior_rms_m < 0.008);
}

#[test]
fn point_to_point_and_a_user_point_also_converge() {
    let tm = test_model();
    let body = synthesize(&BodyParams::default()).unwrap();
    let cloud = cloud_of(&body, 9, 20);
    let mut options = FitOptions::default();
    options.icp.metric = IcpMetric::PointToPoint;
    let fit = fit_cloud(&tm.model, &cloud, &InitialGuess::Auto, &options).unwrap();
    let e = errors(&fit, &body);
    report("point-to-point", &fit, &e);
    assert!(e.rotation_rad.to_degrees() < 3.0 && e.anterior_rms_m < 0.008);

    let xiphoid = Landmarks::from_mesh(&body).unwrap().xiphoid_m;
    let guess = InitialGuess::Point(robot_base_from_bed() * Point3::new(0.0, 0.0, xiphoid.z));
    let fit = fit_cloud(&tm.model, &cloud, &guess, &FitOptions::default()).unwrap();
    let e = errors(&fit, &body);
    report("user point", &fit, &e);
    assert!(e.rotation_rad.to_degrees() < 2.0 && e.anterior_rms_m < 0.006);
}

#[test]
fn tracker_follows_motion_and_reacquires_after_losing_the_patient() {
    let tm = test_model();
    let mut tracker = Tracker::new(Arc::new(tm.model.clone()), FitOptions::default()).unwrap();
    let body = synthesize(&params(0.4, 0.5, 0.5, 0.6, 0.5, 0.5)).unwrap();
    let first = tracker.update(&cloud_of(&body, 1, 10)).unwrap().clone();
    assert_eq!(tracker.mode(), TrackMode::Acquired);
    assert!(first.quality.trustworthy, "{:?}", first.quality.reason);
    // The patient slides 4 mm a frame and turns a little: the tracker keeps up.
    let mut last = first.clone();
    for k in 1..=5 {
        let pose = PatientPose {
            x_m: 0.004 * f64::from(k),
            y_m: -0.002 * f64::from(k),
            yaw_rad: 0.005 * f64::from(k),
        };
        let moved = body.posed(&pose);
        last = tracker
            .update(&cloud_of(&moved, 10 + k as u64, 10))
            .unwrap()
            .clone();
        assert_eq!(tracker.mode(), TrackMode::Tracked);
        let e = errors(&last, &moved);
        report(&format!("frame {k}"), &last, &e);
        assert!(e.anterior_rms_m < 0.006 && e.rotation_rad.to_degrees() < 2.0);
        assert!(last.quality.trustworthy, "{:?}", last.quality.reason);
    }
    assert!(last.quality.iterations <= 4);
    // An empty bed (rails only and stray points): an untrustworthy fit, then re-acquisition.
    let empty = cloud_of(
        &BodyMesh {
            vertices_m: vec![],
            triangles: vec![],
        },
        3,
        600,
    );
    match tracker.update(&empty) {
        Ok(fit) => assert!(!fit.quality.trustworthy),
        Err(e) => eprintln!("empty bed: {e}"),
    }
    let fit = tracker.update(&cloud_of(&body, 2, 10)).unwrap();
    assert!(fit.quality.trustworthy);
    assert_eq!(tracker.mode(), TrackMode::Acquired);
}

#[test]
fn bad_clouds_are_typed_errors_not_panics() {
    let tm = test_model();
    let options = FitOptions::default();
    let fit = |c: &[[f32; 3]]| fit_cloud(&tm.model, c, &InitialGuess::Auto, &options);
    assert!(matches!(
        fit(&[]),
        Err(FitError::TooFewPoints { valid: 0, .. })
    ));
    assert!(matches!(
        fit(&vec![[f32::NAN; 3]; 5000]),
        Err(FitError::TooFewPoints { valid: 0, .. })
    ));
    assert!(matches!(
        fit(&[[0.0, 0.0, 0.0]; 10]),
        Err(FitError::TooFewPoints { valid: 10, .. })
    ));
    // All points in one place, or a flat sheet: no panic, and no trustworthy fit.
    for cloud in [
        vec![[0.1f32, 0.2, 0.3]; 1000],
        (0..2500)
            .map(|i| [(i % 50) as f32 * 0.01, (i / 50) as f32 * 0.01, 0.0])
            .collect::<Vec<_>>(),
    ] {
        if let Ok(f) = fit(&cloud) {
            assert!(!f.quality.trustworthy, "{:?}", f.quality);
        }
    }
    let mut broken = tm.model.clone();
    broken.triangles.clear();
    assert!(matches!(
        Tracker::new(Arc::new(broken), options.clone()),
        Err(FitError::InvalidModel(_))
    ));
}

#[test]
fn length_hypotheses_recover_a_tall_torso_the_mean_length_misses() {
    // Taller than any training body (heights 0.4 and 0.6): from the mean's length alone
    // the fit lies on the skin but slides its vertices along the body.
    let tm = test_model();
    let body = synthesize(&params(0.85, 0.5, 0.3, 0.55, 0.75, 0.5)).unwrap();
    let cloud = cloud_of(&body, 11, 60);
    let mean_length_only = FitOptions {
        acquire_length_sd: Vec::new(),
        ..FitOptions::default()
    };
    let mut e = Vec::new();
    for (label, options) in [
        ("mean length", mean_length_only),
        ("length hypotheses", FitOptions::default()),
    ] {
        let fit = fit_cloud(&tm.model, &cloud, &InitialGuess::Auto, &options).unwrap();
        e.push(errors(&fit, &body));
        report(label, &fit, &e[e.len() - 1]);
        assert!(e[e.len() - 1].anterior_rms_m < 0.006, "{label}");
    }
    // 36 -> 29 mm vertex RMS, 22 -> 10 mm pose error when written.
    assert!(
        e[1].vertex_rms_m < 0.9 * e[0].vertex_rms_m,
        "vertex RMS {:.1} mm with hypotheses, {:.1} mm without",
        e[1].vertex_rms_m * 1e3,
        e[0].vertex_rms_m * 1e3
    );
    assert!(
        e[1].translation_m < 0.7 * e[0].translation_m,
        "pose {:.1} mm with hypotheses, {:.1} mm without",
        e[1].translation_m * 1e3,
        e[0].translation_m * 1e3
    );
}
