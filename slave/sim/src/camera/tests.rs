//! Whole-pipeline tests of the simulated cameras: scene, raster, Kinect model and rig.

use nalgebra::{Isometry3, Point3, Vector3};
use teleecho_slave_core::perception::{Intrinsics, RgbdFrame};

use super::*;
use crate::robot::{SimRobot, SimRobotConfig};
use teleecho_body::{BodyParams, synthesize};

/// A camera `height_m` above the bed origin looking straight down.
fn looking_down(height_m: f64) -> Isometry3<f64> {
    look_at(
        &Point3::new(0.0, 0.0, height_m),
        &Point3::origin(),
        &Vector3::y(),
    )
}

/// A scene with one square plane on the bed's `z = 0`.
fn plane(half_extent_m: f64) -> Scene {
    let mut scene = Scene::new();
    scene.add_floor(0.0, half_extent_m);
    scene
}

fn valid_depths_m(frame: &RgbdFrame) -> Vec<f64> {
    frame
        .depth_mm
        .iter()
        .filter(|&&d| d > 0)
        .map(|&d| f64::from(d) * 1e-3)
        .collect()
}

fn mean_std(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
    (mean, var.sqrt())
}

/// The model with only noise and quantisation (no dropouts, shadow or colour noise).
fn noise_only() -> KinectModel {
    KinectModel {
        grazing: None,
        edges: None,
        shadow: None,
        ..KinectModel::kinect_v1()
    }
}

fn ambulance(with_robot: bool) -> Scene {
    let body = synthesize(&BodyParams::default()).unwrap();
    let robot = SimRobot::new(SimRobotConfig::default());
    Scene::ambulance(&body, with_robot.then_some(&robot))
}

/// Which colour a pixel shows, by the dominant saturated channel.
fn marker_colour(rgb: [u8; 3]) -> Option<usize> {
    let strong = rgb.map(|c| c > 120);
    let weak = rgb.map(|c| c < 90);
    (0..3).find(|&c| strong[c] && (0..3).all(|o| o == c || weak[o]))
}

#[test]
fn a_flat_plane_renders_at_its_distance() {
    let mut camera = SimCamera::new("cam", looking_down(1.0), KinectModel::ideal(), 1);
    let frame = camera.render(&plane(2.0), 0.5);
    frame.validate().unwrap();
    assert_eq!(frame.capture_time_s, 0.5);
    let depths = valid_depths_m(&frame);
    assert_eq!(depths.len(), Intrinsics::kinect_v1().pixel_count());
    let (mean, std) = mean_std(&depths);
    assert!((mean - 1.0).abs() < 1e-3, "mean {mean}");
    assert!(std < 1e-6, "std {std}");
}

#[test]
fn axial_noise_matches_the_quadratic_model() {
    for z in [1.0, 2.0] {
        let mut camera = SimCamera::new("cam", looking_down(z), noise_only(), 7);
        let frame = camera.render(&plane(3.0), 0.0);
        let depths = valid_depths_m(&frame);
        assert_eq!(depths.len(), Intrinsics::kinect_v1().pixel_count());
        let (mean, std) = mean_std(&depths);
        let expected = 1.425e-3 * z * z;
        assert!((mean - z).abs() < 1e-3, "mean {mean} at {z} m");
        assert!(
            (std / expected - 1.0).abs() < 0.15,
            "std {std} at {z} m, expected {expected}"
        );
        // Readings are quantised: at 2 m the disparity steps are 11 mm apart.
        if z > 1.5 {
            let mut distinct: Vec<u16> = frame.depth_mm.clone();
            distinct.sort_unstable();
            distinct.dedup();
            assert!(distinct.len() < 12, "{} distinct readings", distinct.len());
        }
    }
}

#[test]
fn readings_out_of_range_are_zero() {
    for (z, valid) in [(0.7, false), (3.9, true), (4.5, false)] {
        let mut camera = SimCamera::new("cam", looking_down(z), KinectModel::ideal(), 1);
        let frame = camera.render(&plane(4.0), 0.0);
        let n = valid_depths_m(&frame).len();
        assert_eq!(n > 0, valid, "{z} m: {n} readings");
        if valid {
            assert_eq!(n, frame.depth_mm.len());
        }
    }
    // Nothing in view: no readings, background colour.
    let mut camera = SimCamera::new("cam", looking_down(1.0), KinectModel::ideal(), 1);
    let frame = camera.render(&Scene::new(), 0.0);
    assert!(frame.depth_mm.iter().all(|&d| d == 0));
    assert_eq!(
        frame.rgb_at(10, 10),
        Some(KinectModel::ideal().colour.background)
    );
}

#[test]
fn grazing_incidence_drops_readings() {
    let model = KinectModel {
        noise: AxialNoise::Off,
        quantisation: None,
        edges: None,
        shadow: None,
        ..KinectModel::kinect_v1()
    };
    // The bed-top plane seen from 1.5 m at an angle of incidence `theta` at the image
    // centre (the camera tilted about its x axis).
    let valid_share_at = |theta_deg: f64| {
        let theta = theta_deg.to_radians();
        let eye = Point3::new(0.0, -1.5 * theta.sin(), 1.5 * theta.cos());
        let mut camera = SimCamera::new(
            "cam",
            look_at(&eye, &Point3::origin(), &Vector3::y()),
            model,
            3,
        );
        let frame = camera.render(&plane(20.0), 0.0);
        let (mut valid, mut total) = (0, 0);
        for v in 230..250 {
            for u in 300..340 {
                total += 1;
                valid += usize::from(frame.depth_m(u, v).is_some());
            }
        }
        // Colour is unaffected by depth dropouts.
        assert_eq!(frame.rgb_at(320, 240).map(|c| c[0] > 0), Some(true));
        valid as f64 / f64::from(total)
    };
    assert_eq!(valid_share_at(50.0), 1.0);
    let mid = valid_share_at(74.0);
    assert!((0.3..0.7).contains(&mid), "{mid} valid at 74 degrees");
    assert_eq!(valid_share_at(80.0), 0.0);
}

#[test]
fn depth_edges_and_the_projector_shadow_drop_readings() {
    let k = Intrinsics::kinect_v1();
    // A 0.2 m square at 1 m in front of a wall at 2 m, seen head-on.
    let mut scene = Scene::new();
    scene.add_floor(0.0, 3.0);
    scene.add_box(
        "square",
        &Isometry3::translation(0.0, 0.0, 1.0),
        &Vector3::new(0.1, 0.1, 0.005),
        scene::ARM_RGB,
    );
    let model = KinectModel {
        noise: AxialNoise::Off,
        quantisation: None,
        ..KinectModel::kinect_v1()
    };
    let mut camera = SimCamera::new("cam", looking_down(2.0), model, 5);
    let frame = camera.render(&scene, 0.0);
    // The square spans about u = 267..372 (0.1 m at 0.995 m is 52.8 px either side).
    let row = 240;
    let valid = |u: u32| frame.depth_m(u, row).is_some();
    // Projector shadow: the wall just left of the square (in the image) is dark for
    // f b (1/z_near - 1/z_far) ~ 20 px, the wall on the right is not.
    let left_edge = (k.cx - 0.1 * k.fx / 0.995).ceil() as u32;
    let right_edge = (k.cx + 0.1 * k.fx / 0.995).floor() as u32;
    assert!((left_edge - 16..left_edge - 4).all(|u| !valid(u)));
    assert!((right_edge + 4..right_edge + 16).all(valid));
    assert!((left_edge - 40..left_edge - 26).all(valid));
    // Edge dropouts: about half of the pixels within 2 px of the square's right edge.
    let mut dropped = 0;
    let mut total = 0;
    for v in 200..280 {
        for u in right_edge - 1..=right_edge + 2 {
            total += 1;
            dropped += usize::from(frame.depth_m(u, v).is_none());
        }
        // Inside, away from the edges, every reading is there.
        assert!((300..340).all(|u| frame.depth_m(u, v).is_some()));
    }
    let share = dropped as f64 / f64::from(total);
    assert!((0.35..0.65).contains(&share), "{share} dropped at the edge");
}

#[test]
fn markers_are_seen_by_both_default_cameras_where_they_are() {
    let scene = ambulance(true);
    let markers = default_markers();
    for mut camera in default_rig(11) {
        camera.model = KinectModel::ideal();
        let frame = camera.render(&scene, 0.0);
        frame.validate().unwrap();
        let k = frame.intrinsics;
        let mut sums = [(Vector3::zeros(), 0usize, 0usize); 3];
        for v in 0..k.height {
            for u in 0..k.width {
                let Some(c) = frame.rgb_at(u, v).and_then(marker_colour) else {
                    continue;
                };
                sums[c].1 += 1;
                if let Some(z) = frame.depth_m(u, v) {
                    let in_camera = k.deproject(f64::from(u), f64::from(v), z);
                    sums[c].0 += (camera.bed_from_camera * in_camera).coords;
                    sums[c].2 += 1;
                }
            }
        }
        for (marker, (sum, pixels, with_depth)) in markers.iter().zip(sums) {
            assert!(
                pixels > 30 && with_depth > 30,
                "{}: {} sees {pixels} pixels of {}",
                camera.info.id,
                pixels,
                marker.name
            );
            let centre = sum / with_depth as f64;
            let error = (centre - marker.centre_in_bed.coords).norm();
            assert!(
                error < 5e-3,
                "{} puts {} {error} m off",
                camera.info.id,
                marker.name
            );
        }
    }
}

#[test]
fn both_default_cameras_see_the_torso_and_cam0_sees_the_arm() {
    let body = synthesize(&BodyParams::default()).unwrap();
    let scene_without_arm = Scene::ambulance(&body, None);
    let robot = SimRobot::new(SimRobotConfig::default());
    let scene_with_arm = Scene::ambulance(&body, Some(&robot));
    let torso: Vec<Point3<f64>> = body
        .vertices_m
        .iter()
        .filter(|p| p.z > 0.1 && p.x.abs() < 0.15 && p.y.abs() < 0.15)
        .copied()
        .collect();
    assert!(torso.len() > 100);
    // Each camera sees its own side and the top of the torso (the far flank is behind
    // the chest), and together they see all of it. The arm at home over the bed centre
    // hides a patch of the middle from the camera on its side (0.77 -> 0.60 of this
    // patch, the same for the robot at either side of the bed); the other still sees it.
    for (scene, least_share, least_together) in [
        (&scene_without_arm, 0.7, 0.97),
        (&scene_with_arm, 0.55, 0.9),
    ] {
        let mut seen_by_any = vec![false; torso.len()];
        for mut camera in default_rig(2) {
            camera.model = KinectModel::ideal();
            let frame = camera.render(scene, 0.0);
            let k = frame.intrinsics;
            let camera_from_bed = camera.bed_from_camera.inverse();
            let mut seen = 0;
            for (p, any) in torso.iter().zip(seen_by_any.iter_mut()) {
                let in_camera = camera_from_bed * p;
                let Some((u, v)) = k.project(&in_camera) else {
                    continue;
                };
                let (u, v) = (u.round(), v.round());
                let visible = u >= 0.0
                    && v >= 0.0
                    && frame
                        .depth_m(u as u32, v as u32)
                        .is_some_and(|z| (z - in_camera.z).abs() < 0.01);
                seen += usize::from(visible);
                *any |= visible;
            }
            let share = seen as f64 / torso.len() as f64;
            assert!(
                share > least_share,
                "{} sees {share} of the torso",
                camera.info.id
            );
        }
        let share = seen_by_any.iter().filter(|&&s| s).count() as f64 / torso.len() as f64;
        assert!(share > least_together, "the rig sees {share} of the torso");
    }
    // The camera on the robot's side (the patient's right) sees the arm.
    let [mut cam0, _] = default_rig(2);
    cam0.render(&scene_with_arm, 0.0);
    let arm_ids = scene_with_arm
        .part(scene::ARM_PART)
        .unwrap()
        .triangles
        .clone();
    let arm_pixels = cam0
        .raster()
        .triangle_ids()
        .iter()
        .filter(|t| arm_ids.contains(t))
        .count();
    assert!(arm_pixels > 1000, "cam0 sees {arm_pixels} arm pixels");
}

#[test]
fn culling_back_faces_of_the_body_changes_nothing_visible() {
    let body = synthesize(&BodyParams::default()).unwrap();
    let mut culled = Scene::new();
    culled.add_body(&body);
    let mut both = Scene::new();
    both.add_mesh("body", &body.vertices_m, &body.triangles, scene::SKIN_RGB);
    for camera in default_bed_from_cameras() {
        let k = Intrinsics::kinect_v1();
        let (mut a, mut b) = (Raster::new(), Raster::new());
        a.render(&culled, &camera, &k, rig::NEAR_PLANE_M);
        b.render(&both, &camera, &k, rig::NEAR_PLANE_M);
        let seen = b.depth_m().iter().filter(|&&d| d > 0.0).count();
        let differ = a
            .depth_m()
            .iter()
            .zip(b.depth_m())
            .filter(|(x, y)| (*x - *y).abs() > 1e-3)
            .count();
        assert!(seen > 20_000);
        assert!(
            (differ as f64) < 0.002 * seen as f64,
            "{differ} of {seen} pixels differ"
        );
    }
}

#[test]
fn frames_are_valid_and_deterministic_per_seed() {
    let scene = ambulance(true);
    let render = |seed| default_rig(seed).map(|mut c| c.render(&scene, 1.25));
    let [a0, a1] = render(4);
    for (frame, id) in [(&a0, "cam0"), (&a1, "cam1")] {
        frame.validate().unwrap();
        assert_eq!(frame.camera_id, id);
        assert_eq!(frame.intrinsics, Intrinsics::kinect_v1());
        assert!(frame.depth_mm.iter().filter(|&&d| d > 0).count() > 100_000);
    }
    let [b0, _] = render(4);
    let [c0, _] = render(5);
    assert_eq!(a0, b0);
    assert_ne!(a0.depth_mm, c0.depth_mm);
    // Colour noise is a few units: the same pixel differs little between seeds.
    let diff = a0
        .rgb
        .iter()
        .zip(&c0.rgb)
        .map(|(&x, &y)| (i32::from(x) - i32::from(y)).abs())
        .max()
        .unwrap_or(0);
    assert!(diff > 0 && diff < 30, "colour noise up to {diff}");
}

/// Render time of the default rig on the full ambulance (body, bed, markers, arm): run
/// with `cargo test --release --workspace --lib -- --ignored --nocapture render_time`.
#[test]
#[ignore = "timing, run by hand in release"]
#[allow(clippy::disallowed_methods)]
fn render_time() {
    let scene = ambulance(true);
    let mut rig = default_rig(1);
    let mut frames = rig.each_mut().map(|c| c.render(&scene, 0.0));
    let rounds = 50;
    // CPU time of this thread, ns (the machine may be shared: wall time overstates).
    let cpu_ns = || -> f64 {
        std::fs::read_to_string("/proc/thread-self/schedstat")
            .ok()
            .and_then(|s| s.split_whitespace().next()?.parse().ok())
            .unwrap_or(f64::NAN)
    };
    let cpu_start = cpu_ns();
    let start = std::time::Instant::now();
    for round in 0..rounds {
        for (camera, frame) in rig.iter_mut().zip(frames.iter_mut()) {
            camera.render_into(&scene, f64::from(round), frame);
        }
    }
    let total = start.elapsed().as_secs_f64() / f64::from(rounds);
    let total_cpu = (cpu_ns() - cpu_start) * 1e-9 / f64::from(rounds);
    let mut raster = Raster::new();
    let cpu_start = cpu_ns();
    for _ in 0..rounds {
        for camera in &rig {
            let k = camera.info.intrinsics;
            raster.render(&scene, &camera.bed_from_camera, &k, rig::NEAR_PLANE_M);
        }
    }
    let raster_only = (cpu_ns() - cpu_start) * 1e-9 / f64::from(rounds);
    let body = synthesize(&BodyParams::default()).unwrap();
    let mut parts: Vec<(&str, Scene)> = vec![("empty", Scene::new())];
    let mut s = Scene::new();
    s.add_floor(AMBULANCE_FLOOR_Z_M, 3.0);
    s.add_bed(&Bed::default());
    parts.push(("floor+bed", s));
    let mut s = Scene::new();
    s.add_body(&body);
    parts.push(("body", s));
    let mut s = Scene::new();
    let robot = SimRobot::new(SimRobotConfig::default());
    s.add_arm(
        robot.arm(),
        &robot.bed_from_robot_base(),
        &crate::robot::HOME_RAD,
    );
    parts.push(("arm", s));
    let mut sink = (KinectScratch::new(), Vec::new(), Vec::new());
    let k = rig[0].info.intrinsics;
    raster.render(&scene, &rig[0].bed_from_camera, &k, rig::NEAR_PLANE_M);
    for (name, model) in [
        ("ideal", KinectModel::ideal()),
        ("noise only", noise_only()),
        ("kinect v1", KinectModel::kinect_v1()),
    ] {
        let cpu_start = cpu_ns();
        for _ in 0..rounds {
            model.apply(
                &raster,
                scene.triangle_rgb(),
                1,
                &mut sink.0,
                &mut sink.1,
                &mut sink.2,
            );
        }
        let t = (cpu_ns() - cpu_start) * 1e-9 / f64::from(rounds);
        eprintln!("kinect model {name}: {:.2} ms CPU per frame", t * 1e3);
    }
    for (name, part) in &parts {
        let cpu_start = cpu_ns();
        for _ in 0..rounds {
            for camera in &rig {
                let k = camera.info.intrinsics;
                raster.render(part, &camera.bed_from_camera, &k, rig::NEAR_PLANE_M);
            }
        }
        let t = (cpu_ns() - cpu_start) * 1e-9 / f64::from(rounds);
        eprintln!("raster {name}: {:.2} ms CPU for two", t * 1e3);
    }
    eprintln!(
        "{} triangles; two frames: {:.2} ms wall, {:.2} ms CPU in all; raster alone {:.2} ms CPU",
        scene.triangles().len(),
        total * 1e3,
        total_cpu * 1e3,
        raster_only * 1e3
    );
}
