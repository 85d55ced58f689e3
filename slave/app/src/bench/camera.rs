//! `bench camera`: what one simulated Kinect frame costs, the current path against the
//! earlier one ([`teleecho_slave_sim::camera::reference`]) in the same run, frame by frame
//! alternating, on the same patient and frame times, in virtual time on this thread.
//!
//! The current path is the agent's: the rig's [`CameraDriver`]s, whose first capture of a
//! frame time builds the scene both cameras share. The earlier path builds the scene as
//! the earlier driver did (`Scene::ambulance` over `SimPatient::surface_at`, then the arm)
//! and renders both cameras with the earlier raster and Kinect pass. A camera frame's
//! cost is half a frame pair's (scene and both cameras).

use std::io::Write;

use anyhow::{Context, bail};
use teleecho_link::clock;
use teleecho_slave_core::perception::RgbdFrame;
use teleecho_slave_sim::camera::reference::ReferenceCamera;
use teleecho_slave_sim::camera::rig::KINECT_RATE_HZ;
use teleecho_slave_sim::camera::{KinectModel, Scene, SimCamera};
use teleecho_slave_sim::drivers::{SimAmbulance, SimCameraOptions};
use teleecho_slave_sim::{World, WorldOptions};

use super::quantile_ms;

/// CPU time this thread has run, seconds (Linux's scheduler statistics; `None` elsewhere).
fn thread_cpu_s() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = text.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

/// `bench camera`: `frames` frame pairs on each path.
pub fn camera(frames: usize, world: &WorldOptions, out: &mut impl Write) -> anyhow::Result<()> {
    if !(10..=100_000).contains(&frames) {
        bail!("--frames must be in [10, 100000]");
    }
    let epoch = clock::now();
    let options = SimCameraOptions {
        real_time: false,
        ..SimCameraOptions::default()
    };
    let ambulance = SimAmbulance::build(world, Some(&options), clock::now, epoch)?;
    let mut cameras = ambulance
        .hardware
        .cameras
        .context("the simulated ambulance has no cameras")?
        .cameras;
    // The earlier path: the same cameras (poses, model), the patient and arm of the world.
    let reference_world = World::build(world)?;
    let robot = &reference_world.robot;
    let patient = &reference_world.patient;
    let mut reference: Vec<ReferenceCamera> = options
        .bed_from_cameras
        .iter()
        .enumerate()
        .map(|(i, pose)| {
            let seed = options.seed.wrapping_add(i as u64);
            let camera = SimCamera::new(&format!("cam{i}"), *pose, KinectModel::default(), seed);
            ReferenceCamera::new(&camera, seed)
        })
        .collect();
    let mut reference_frames: Vec<RgbdFrame> = reference
        .iter()
        .map(|_| RgbdFrame {
            camera_id: String::new(),
            capture_time_s: 0.0,
            intrinsics: teleecho_slave_core::perception::Intrinsics::kinect_v1(),
            depth_mm: Vec::new(),
            rgb: Vec::new(),
        })
        .collect();

    let period_s = 1.0 / KINECT_RATE_HZ;
    let (mut current_s, mut earlier_s) = (Vec::new(), Vec::new());
    let (mut current_cpu_s, mut earlier_cpu_s) = (0.0, 0.0);
    let (mut current_points, mut earlier_points) = (0usize, 0usize);
    for index in 0..frames {
        let time_s = index as f64 * period_s;
        // Current: the drivers, as the agent runs them.
        let (cpu, t) = (thread_cpu_s(), clock::now());
        for camera in &mut cameras {
            let frame = camera
                .capture()
                .map_err(|e| anyhow::anyhow!("capture: {e}"))?;
            current_points += frame.depth_mm.iter().filter(|&&d| d > 0).count();
        }
        current_s.push((clock::now() - t).as_secs_f64() / 2.0);
        current_cpu_s += thread_cpu_s().zip(cpu).map_or(0.0, |(b, a)| b - a);
        // Earlier: the scene rebuilt from the deformed body, both cameras the earlier way.
        let (cpu, t) = (thread_cpu_s(), clock::now());
        let mut scene = Scene::ambulance(&patient.surface_at(time_s), None);
        scene.add_arm(
            robot.arm(),
            &robot.bed_from_robot_base(),
            &robot.arm_sample().joint_positions_rad,
        );
        for (camera, frame) in reference.iter_mut().zip(&mut reference_frames) {
            camera.render_into(&scene, time_s, frame);
            earlier_points += frame.depth_mm.iter().filter(|&&d| d > 0).count();
        }
        earlier_s.push((clock::now() - t).as_secs_f64() / 2.0);
        earlier_cpu_s += thread_cpu_s().zip(cpu).map_or(0.0, |(b, a)| b - a);
    }
    let per_camera_frame = |total_s: f64| total_s * 1e3 / (2 * frames) as f64;
    writeln!(
        out,
        "simulated camera, {frames} frame pairs per path (2 Kinect v1, 640x480, scene with the \
         patient, bed, markers and arm), virtual time on one thread"
    )?;
    writeln!(
        out,
        "{:<10} {:>16} {:>16} {:>18} {:>16}",
        "path", "p50 ms/frame", "p99 ms/frame", "CPU ms/frame mean", "depth readings"
    )?;
    let points_per = |p: usize| p as f64 / (2 * frames) as f64;
    for (name, wall, cpu, points) in [
        ("current", &current_s, current_cpu_s, current_points),
        ("earlier", &earlier_s, earlier_cpu_s, earlier_points),
    ] {
        writeln!(
            out,
            "{name:<10} {:>16.2} {:>16.2} {:>18.2} {:>16.0}",
            quantile_ms(wall, 0.5),
            quantile_ms(wall, 0.99),
            per_camera_frame(cpu),
            points_per(points)
        )?;
    }
    writeln!(
        out,
        "earlier / current: p50 {:.2}x, CPU {:.2}x (wall times per camera frame, half a pair: \
         the scene is built once per pair)",
        quantile_ms(&earlier_s, 0.5) / quantile_ms(&current_s, 0.5).max(1e-9),
        earlier_cpu_s / current_cpu_s.max(1e-9)
    )?;
    Ok(())
}
