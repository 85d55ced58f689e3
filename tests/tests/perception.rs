//! The ambulance's perception against the simulator's ground truth (Zhang et al. III.A):
//! marker co-registration recovers each camera's pose, and the merged, cropped cloud's
//! distance to the true surface is what the configured depth-noise model predicts.
//! Frames are rendered in virtual time: no clock, no threads.
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]

use nalgebra::{Isometry3, Vector3};
use teleecho_slave_agent::CloudSettings;
use teleecho_slave_core::perception::registration::DEFAULT_MAX_RESIDUAL_M;
use teleecho_slave_core::perception::{
    Cloud, MarkerSpec, RegistrationError, deproject_cropped, register_camera,
};
use teleecho_slave_sim::camera::scene::BODY_PART;
use teleecho_slave_sim::camera::{KinectModel, Scene, SimCamera, default_markers};
use teleecho_slave_sim::drivers::{SimCameraOptions, sim_marker_specs};
use teleecho_slave_sim::{World, WorldOptions};

struct Ambulance {
    world: World,
    robot_base_from_bed: Isometry3<f64>,
    markers: Vec<MarkerSpec>,
}

fn ambulance() -> Ambulance {
    let world = World::build(&WorldOptions::default()).expect("default world");
    let robot_base_from_bed = world.robot.bed_from_robot_base().inverse();
    let markers = sim_marker_specs(&robot_base_from_bed);
    Ambulance {
        world,
        robot_base_from_bed,
        markers,
    }
}

impl Ambulance {
    fn scene(&self, t_s: f64) -> Scene {
        let mut scene = Scene::ambulance(&self.world.patient.surface_at(t_s), None);
        scene.add_arm(
            self.world.robot.arm(),
            &self.world.robot.bed_from_robot_base(),
            &self.world.robot.arm_sample().joint_positions_rad,
        );
        scene
    }

    fn cameras(&self, seed: u64, model: KinectModel) -> Vec<SimCamera> {
        SimCameraOptions::default()
            .bed_from_cameras
            .iter()
            .enumerate()
            .map(|(i, pose)| SimCamera::new(&format!("cam{i}"), *pose, model, seed + i as u64))
            .collect()
    }
}

#[test]
fn coregistration_recovers_each_camera_pose_within_5_mm_and_half_a_degree() {
    let amb = ambulance();
    let scene = amb.scene(0.0);
    let mut worst = (0.0f64, 0.0f64);
    for seed in 0..5 {
        for mut camera in amb.cameras(100 * seed, KinectModel::default()) {
            let frame = camera.render(&scene, 0.0);
            let registration = register_camera(&frame, &amb.markers, DEFAULT_MAX_RESIDUAL_M)
                .unwrap_or_else(|e| panic!("seed {seed} {}: {e}", camera.info.id));
            let truth = amb.robot_base_from_bed * camera.bed_from_camera;
            let error = truth.inverse() * registration.robot_base_from_camera;
            let translation_mm = error.translation.vector.norm() * 1e3;
            let rotation_deg = error.rotation.angle().to_degrees();
            eprintln!(
                "seed {seed} {}: {translation_mm:.2} mm, {rotation_deg:.3} deg, marker residual rms {:.2} mm, \
                 marker points {:?}",
                camera.info.id,
                registration.residual_rms_m * 1e3,
                registration.marker_points
            );
            assert!(translation_mm < 5.0, "{translation_mm} mm");
            assert!(rotation_deg < 0.5, "{rotation_deg} deg");
            worst = (worst.0.max(translation_mm), worst.1.max(rotation_deg));
        }
    }
    eprintln!("worst: {:.2} mm, {:.3} deg", worst.0, worst.1);
}

#[test]
fn a_covered_marker_is_reported_not_guessed() {
    let amb = ambulance();
    let mut scene = amb.scene(0.0);
    // A grey sheet over the red marker.
    let red = &default_markers()[0];
    scene.add_box(
        "sheet",
        &Isometry3::translation(red.centre_in_bed.x, red.centre_in_bed.y, 0.01),
        &Vector3::new(0.1, 0.1, 0.005),
        [128, 128, 128],
    );
    let mut camera = amb.cameras(1, KinectModel::default()).remove(0);
    let frame = camera.render(&scene, 0.0);
    match register_camera(&frame, &amb.markers, DEFAULT_MAX_RESIDUAL_M) {
        Err(RegistrationError::MarkerNotFound { marker, .. }) => assert_eq!(marker, "red"),
        other => panic!("expected the red marker to be missing, got {other:?}"),
    }
}

/// Depth error statistics over body pixels of one camera's frame: the measured RMS of the
/// distance to the true surface (first order: the depth error along the ray, times the
/// incidence cosine) and what the noise model predicts for the same pixels.
#[derive(Default)]
struct SurfaceError {
    sum_sq_measured: f64,
    sum_sq_predicted: f64,
    points: usize,
}

impl SurfaceError {
    fn rms_mm(&self) -> (f64, f64) {
        let n = self.points.max(1) as f64;
        (
            (self.sum_sq_measured / n).sqrt() * 1e3,
            (self.sum_sq_predicted / n).sqrt() * 1e3,
        )
    }
}

#[test]
fn merged_cropped_cloud_matches_the_depth_noise_model() {
    let amb = ambulance();
    let t_s = 0.7;
    let scene = amb.scene(t_s);
    let crop = CloudSettings::default().crop(&amb.robot_base_from_bed);
    let model = KinectModel::default();
    let mut merged = Cloud::default();
    let mut error = SurfaceError::default();
    for mut camera in amb.cameras(42, model) {
        let frame = camera.render(&scene, t_s);
        let robot_base_from_camera = amb.robot_base_from_bed * camera.bed_from_camera;
        deproject_cropped(
            &frame,
            &robot_base_from_camera,
            &crop,
            (model.min_depth_m, model.max_depth_m),
            &mut merged,
        )
        .expect("valid frame");
        let raster = camera.raster();
        let k = frame.intrinsics;
        let body = scene.part(BODY_PART).expect("a body").triangles.clone();
        for (i, &mm) in frame.depth_mm.iter().enumerate() {
            let triangle = raster.triangle_ids()[i];
            if mm == 0 || !body.contains(&triangle) {
                continue;
            }
            let (u, v) = ((i % k.width as usize) as f64, (i / k.width as usize) as f64);
            let measured_z = f64::from(mm) * 1e-3;
            let p = robot_base_from_camera * k.deproject(u, v, measured_z);
            if !crop.contains(&p) {
                continue;
            }
            let true_z = f64::from(raster.depth_m()[i]);
            let cos_incidence = f64::from(raster.cos_incidence()[i]);
            // Depth error along the ray, projected on the surface normal.
            let along_ray = k.deproject(u, v, 1.0).coords.norm();
            let to_normal = along_ray * cos_incidence;
            error.sum_sq_measured += ((measured_z - true_z) * to_normal).powi(2);
            let sigma = model.noise.sigma_m(true_z, cos_incidence);
            let step = model.quantisation.map_or(0.0, |q| q.step_m(true_z));
            // The Kinect figure (Khoshelham & Elberink 2012) is the total axial noise, disparity
            // steps included: the simulator adds noise only beyond what the steps contribute.
            // Then the driver rounds to millimetres.
            let predicted_var = (sigma * sigma).max(step * step / 12.0) + 1e-6 / 12.0;
            error.sum_sq_predicted += predicted_var * to_normal * to_normal;
            error.points += 1;
        }
    }
    let (measured_mm, predicted_mm) = error.rms_mm();
    eprintln!(
        "merged cropped cloud: {} points, {} on the body; RMS distance to the true surface \
         {measured_mm:.3} mm, noise model {predicted_mm:.3} mm (ratio {:.3})",
        merged.len(),
        error.points,
        measured_mm / predicted_mm
    );
    assert!(error.points > 20_000, "{} body points", error.points);
    let ratio = measured_mm / predicted_mm;
    assert!((0.9..1.1).contains(&ratio), "measured/model = {ratio}");
}
