//! The 3-D viewport with a synthetic full scene, for looking at it and for timing it.
//!
//! The scene is what the console draws during an exam: 30,000 cloud points on a
//! torso-like half-ellipsoid, a ~3,300-triangle transparent skin mesh over them, a
//! 60-point planned arc, the haptic cursor sphere and the probe sliding along the arc.
//!
//! ```text
//! cargo run --release -p teleecho-viewport --example viewport_demo [-- --frames N] [--stream]
//! ```
//! `--frames N`: orbit the camera, wait 120 warm-up frames, time the next N frame
//! intervals, print their median and p99 and close. `--stream`: re-upload the cloud every
//! frame (as a live 30 Hz stream would, but stricter). `--view top|left|right|front`: the
//! starting view. `--screenshot FILE.ppm`: save frame 30 and close. Under Xvfb on llvmpipe:
//! `LIBGL_ALWAYS_SOFTWARE=1 xvfb-run -a -s "-screen 0 1280x800x24" cargo run ...`.

#![allow(
    clippy::print_stdout,
    reason = "the example reports its frame times on stdout"
)]
#![allow(
    clippy::disallowed_methods,
    reason = "the example times real frames with the wall clock; there is no core to hand `now` to"
)]

use std::f32::consts::{FRAC_PI_2, TAU};
use std::process::ExitCode;
use std::sync::Arc;
use std::time::Instant;

use eframe::egui;
use nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use teleecho_viewport::{
    LineLayer, MeshLayer, OrbitCamera, PointLayer, Scene, Sphere, View, Viewport3d,
    colours_by_height,
};

const WARM_UP_FRAMES: usize = 120;
const N_POINTS: usize = 30_000;
/// Torso half-ellipsoid semi-axes in the patient frame (m): x across, y along, z up.
const TORSO_M: [f32; 3] = [0.17, 0.32, 0.13];
/// Torso centre in the patient frame (m).
const TORSO_CENTRE_M: [f32; 3] = [0.0, 0.2, 0.0];

struct Args {
    frames: Option<usize>,
    stream: bool,
    screenshot: Option<String>,
    view: View,
}

fn parse_args() -> Result<Args, String> {
    let mut args = Args {
        frames: None,
        stream: false,
        screenshot: None,
        view: View::Front,
    };
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        match a.as_str() {
            "--frames" => {
                let n = it.next().ok_or("--frames needs a count")?;
                let n: usize = n.parse().map_err(|e| format!("--frames {n}: {e}"))?;
                args.frames = Some(n.max(1));
            }
            "--stream" => args.stream = true,
            "--screenshot" => {
                args.screenshot = Some(it.next().ok_or("--screenshot needs a file")?);
            }
            "--view" => {
                args.view = match it.next().as_deref() {
                    Some("top") => View::Top,
                    Some("left") => View::Left,
                    Some("right") => View::Right,
                    Some("front") => View::Front,
                    other => return Err(format!("--view {other:?}: top, left, right or front")),
                }
            }
            other => {
                return Err(format!(
                    "unknown argument {other}; use --frames N, --stream, --view V, --screenshot FILE.ppm"
                ));
            }
        }
    }
    Ok(args)
}

/// A small deterministic generator (no `rand` dependency for an example).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((self.0 >> 40) as f32) / ((1u64 << 24) as f32)
    }
}

/// A point on the torso half-ellipsoid (patient frame) at azimuth `theta` about z and
/// elevation `phi` above the bed, `offset_m` out along the scaled radius.
fn torso_point(theta: f32, phi: f32, offset_m: f32) -> Point3<f32> {
    let [a, b, c] = TORSO_M.map(|s| s + offset_m);
    let [cx, cy, cz] = TORSO_CENTRE_M;
    Point3::new(
        cx + a * phi.cos() * theta.cos(),
        cy + b * phi.cos() * theta.sin(),
        cz + c * phi.sin(),
    )
}

/// The bed in the robot base frame as the simulated ambulance has it (docs/frames.md).
fn world_from_patient() -> Isometry3<f32> {
    let bed_from_robot_base = Isometry3::from_parts(
        Translation3::new(-0.45, 0.0, 0.1),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 24.0_f32.to_radians()),
    );
    bed_from_robot_base.inverse()
}

fn cloud(world_from_patient: &Isometry3<f32>) -> Vec<[f32; 3]> {
    let mut rng = Lcg(12_345);
    (0..N_POINTS)
        .map(|_| {
            // Uniform in sin(phi) spreads the points roughly evenly over the dome.
            let theta = rng.next() * TAU;
            let phi = rng.next().asin();
            let noise = (rng.next() - 0.5) * 0.004;
            let p = world_from_patient * torso_point(theta, phi, noise);
            [p.x, p.y, p.z]
        })
        .collect()
}

/// The skin: a UV half-ellipsoid 5 mm outside the cloud, 60 around by 28 rings with a fan
/// at the top: 3,300 triangles.
fn skin(world_from_patient: &Isometry3<f32>) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    const AROUND: u32 = 60;
    const RINGS: u32 = 28;
    let mut positions = Vec::new();
    for j in 0..RINGS {
        let phi = j as f32 / RINGS as f32 * FRAC_PI_2;
        for i in 0..AROUND {
            let theta = i as f32 / AROUND as f32 * TAU;
            let p = world_from_patient * torso_point(theta, phi, 0.005);
            positions.push([p.x, p.y, p.z]);
        }
    }
    let top = world_from_patient * torso_point(0.0, FRAC_PI_2, 0.005);
    positions.push([top.x, top.y, top.z]);
    let top_index = positions.len() as u32 - 1;
    let at = |j: u32, i: u32| j * AROUND + i % AROUND;
    let mut triangles = Vec::new();
    for j in 0..RINGS - 1 {
        for i in 0..AROUND {
            triangles.push([at(j, i), at(j, i + 1), at(j + 1, i + 1)]);
            triangles.push([at(j, i), at(j + 1, i + 1), at(j + 1, i)]);
        }
    }
    for i in 0..AROUND {
        triangles.push([at(RINGS - 1, i), at(RINGS - 1, i + 1), top_index]);
    }
    (positions, triangles)
}

/// The planned arc: 60 points across the torso at y = 0.25 m, 2 cm above the skin, from
/// the right flank over the top to the left.
fn arc(world_from_patient: &Isometry3<f32>) -> LineLayer {
    let n = 60;
    let mut layer = LineLayer::default();
    for k in 0..n {
        let t = k as f32 / (n - 1) as f32;
        let p = world_from_patient * arc_point(t, 0.02);
        layer.points_m.push([p.x, p.y, p.z]);
        let g = (255.0 * (0.6 + 0.4 * t)) as u8;
        layer
            .colours
            .push(egui::Color32::from_rgb((255.0 * t) as u8, g, 40));
    }
    layer
}

/// The arc at `t` in [0, 1], `offset_m` off the skin (patient frame), and the skin's
/// outward normal there.
fn arc_point(t: f32, offset_m: f32) -> Point3<f32> {
    let s = (t - 0.5) * 160.0_f32.to_radians();
    let [a, _, c] = TORSO_M;
    Point3::new((a + offset_m) * s.sin(), 0.25, (c + offset_m) * s.cos())
}

/// The probe on the skin under the arc at `t`, pressing along the inward normal, its array
/// along the patient's head-feet axis.
fn probe_pose(world_from_patient: &Isometry3<f32>, t: f32) -> Isometry3<f32> {
    let tip = arc_point(t, 0.0);
    let [a, _, c] = TORSO_M;
    let outward = Vector3::new(tip.x / (a * a), 0.0, tip.z / (c * c)).normalize();
    let z = -outward;
    let x = Vector3::y();
    let y = z.cross(&x);
    let rotation =
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_basis_unchecked(&[x, y, z]));
    world_from_patient * Isometry3::from_parts(tip.coords.into(), rotation)
}

struct Demo {
    viewport: Viewport3d,
    camera: OrbitCamera,
    scene: Scene,
    world_from_patient: Isometry3<f32>,
    args: Args,
    frame: usize,
    last: Option<Instant>,
    intervals_ms: Vec<f64>,
}

impl Demo {
    fn new(viewport: Viewport3d, args: Args) -> Demo {
        let wfp = world_from_patient();
        let positions = cloud(&wfp);
        let colours = colours_by_height(&positions, &wfp, (0.0, TORSO_M[2]));
        let (skin_positions, skin_triangles) = skin(&wfp);
        let mut camera = OrbitCamera::looking_at(wfp * Point3::new(0.0, 0.2, 0.05), 1.1);
        camera.set_view(args.view, &wfp);
        camera.target_m = wfp * Point3::new(0.0, 0.2, 0.05);
        Demo {
            viewport,
            camera,
            scene: Scene {
                points: Some(PointLayer {
                    positions_m: Arc::new(positions),
                    colours: Arc::new(colours),
                    version: 0,
                    size_px: 2.0,
                }),
                meshes: vec![MeshLayer {
                    positions_m: Arc::new(skin_positions),
                    triangles: Arc::new(skin_triangles),
                    colour: egui::Rgba::from_rgba_unmultiplied(0.85, 0.6, 0.5, 0.35),
                    version: 0,
                }],
                lines: vec![arc(&wfp)],
                spheres: Vec::new(),
                probe: None,
                background: egui::Color32::from_gray(24),
            },
            world_from_patient: wfp,
            args,
            frame: 0,
            last: None,
            intervals_ms: Vec::new(),
        }
    }

    /// Moves the probe and the cursor along the arc.
    fn animate(&mut self) {
        let t = 0.5 + 0.45 * (self.frame as f32 * 0.01).sin();
        let wfp = self.world_from_patient;
        self.scene.probe = Some(probe_pose(&wfp, t));
        let cursor = wfp * arc_point((t + 0.15).min(1.0), 0.02);
        self.scene.spheres = vec![Sphere {
            centre_m: [cursor.x, cursor.y, cursor.z],
            radius_m: 0.008,
            colour: egui::Rgba::from_rgb(0.1, 0.6, 1.0),
        }];
        if self.args.stream
            && let Some(points) = &mut self.scene.points
        {
            points.version += 1;
        }
        if self.args.frames.is_some() {
            // Keep the view matrix changing, as when the sonographer turns the view.
            self.camera.orbit(0.01, 0.0);
        }
    }

    /// Saves the window as a binary PPM once the scene has settled, then closes.
    fn screenshot(&mut self, ctx: &egui::Context) {
        const AT_FRAME: usize = 30;
        let Some(path) = self.args.screenshot.clone() else {
            return;
        };
        if self.frame == AT_FRAME {
            ctx.request_screenshot(move |image| {
                let [w, h] = image.size;
                let mut out = format!("P6\n{w} {h}\n255\n").into_bytes();
                out.extend(image.pixels.iter().flat_map(|c| [c.r(), c.g(), c.b()]));
                if let Err(e) = std::fs::write(&path, out) {
                    eprintln!("viewport_demo: writing {path}: {e}");
                }
            });
        } else if self.frame == AT_FRAME + 10 {
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
    }

    /// Records one frame interval; prints and closes when enough are in.
    fn time(&mut self, ctx: &egui::Context) {
        let now = Instant::now();
        if let Some(last) = self.last
            && self.frame > WARM_UP_FRAMES
        {
            self.intervals_ms.push((now - last).as_secs_f64() * 1e3);
        }
        self.last = Some(now);
        if let Some(n) = self.args.frames
            && self.intervals_ms.len() >= n
        {
            let sorted = &self.intervals_ms;
            let q = |p: f64| teleecho_geometry::stats::quantile(sorted, p).unwrap_or(f64::NAN);
            println!(
                "viewport_demo frames={} stream={} median_ms={:.2} p99_ms={:.2} max_ms={:.2} fps_at_median={:.1}",
                sorted.len(),
                self.args.stream,
                q(0.5),
                q(0.99),
                q(1.0),
                1000.0 / q(0.5)
            );
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            self.args.frames = None;
        }
    }
}

impl eframe::App for Demo {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.frame += 1;
        self.time(ui.ctx());
        self.screenshot(ui.ctx());
        self.animate();
        egui::Panel::top("views").show(ui, |ui| {
            ui.horizontal(|ui| {
                for (label, view) in [
                    ("Top", View::Top),
                    ("Left", View::Left),
                    ("Right", View::Right),
                    ("Front", View::Front),
                ] {
                    if ui.button(label).clicked() {
                        self.camera.set_view(view, &self.world_from_patient);
                    }
                }
                let dt = self.intervals_ms.last().copied().unwrap_or(0.0);
                ui.label(format!("frame {}  {dt:.1} ms", self.frame));
            });
        });
        egui::CentralPanel::default().show(ui, |ui| {
            let response = self.viewport.show(ui, &mut self.camera, &self.scene);
            if response.double_clicked() {
                self.camera.set_view(View::Front, &self.world_from_patient);
            }
        });
        ui.ctx().request_repaint();
    }

    fn on_exit(&mut self, gl: Option<&glow::Context>) {
        if let Some(gl) = gl {
            self.viewport.destroy(gl);
        }
    }
}

fn main() -> ExitCode {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("viewport_demo: {e}");
            return ExitCode::from(2);
        }
    };
    let options = teleecho_viewport::native_options([1280.0, 800.0]);
    let result = eframe::run_native(
        "TeleEcho viewport demo",
        options,
        Box::new(move |cc| {
            let gl = cc
                .gl
                .as_ref()
                .ok_or("the glow renderer gave no GL context")?;
            let viewport = Viewport3d::new(gl)?;
            Ok(Box::new(Demo::new(viewport, args)))
        }),
    );
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("viewport_demo: {e}");
            ExitCode::FAILURE
        }
    }
}
