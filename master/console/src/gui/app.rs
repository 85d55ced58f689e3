//! [`ConsoleApp`]: the console's window. Each frame it reads the backend's latest
//! snapshot, draws the bar (session menu, Abort, E-stop), the side panels, the log and
//! the 3-D viewport, reads the haptic cursor, and hands the frame's commands to the
//! backend. It never changes the session itself.

use egui::{Color32, Key};
use nalgebra::{Point3, Vector3};
use teleecho_haptic::{Buttons, KeyboardMouseInput};
use teleecho_master_core::shape::Protocol;
use teleecho_viewport::{OrbitCamera, View, Viewport3d};

use super::autopilot::Autopilot;
use super::backend::Backend;
use super::command::{Command, CommandQueue, LoopbackRequest, RemoteRequest, Source};
use super::input::{DeviceKind, Input};
use super::panels::plan::PendingConfirmation;
use super::panels::{self};
use super::scene::{self, ColourCache, Colouring};
use super::snapshot::{Phase, Snapshot};

/// The key that aborts whatever runs.
pub const ABORT_KEY: Key = Key::Escape;
/// The key that triggers the emergency stop.
pub const ESTOP_KEY: Key = Key::F12;
/// The first view's turn from the feet towards the robot's side, and its raise, radians.
const INITIAL_TURN_RAD: f32 = 0.6;
const INITIAL_RAISE_RAD: f32 = 0.35;
/// How long the connect form's session waits for the ambulance to answer.
const DEFAULT_CONNECT_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(5);
/// How often the window redraws while nothing else asks for it (the stream is 30 Hz).
const REPAINT: std::time::Duration = std::time::Duration::from_millis(33);

/// What the app starts with.
#[derive(Debug, Clone, Default)]
pub struct AppOptions {
    /// Start this loopback ambulance at once (the main job).
    pub loopback: Option<LoopbackRequest>,
    /// The loopback settings the menu offers.
    pub loopback_menu: Option<LoopbackRequest>,
    /// The protocol shown first.
    pub protocol: Protocol,
    /// Drive the exam of this protocol by itself (demos and the screenshot; never in a
    /// clinical session): every command it issues is logged as the autopilot's.
    pub autopilot: bool,
    /// The remote connection form's first values.
    pub remote: Option<RemoteRequest>,
    /// Connect to `remote` at once.
    pub connect_on_start: bool,
}

/// The remote connection form.
struct ConnectForm {
    open: bool,
    address: String,
    ambulance: String,
    certs: String,
    identity: String,
    zenoh: String,
    fleet: String,
    connect_timeout: std::time::Duration,
    error: Option<String>,
}

impl ConnectForm {
    fn new(remote: Option<&RemoteRequest>) -> ConnectForm {
        ConnectForm {
            open: false,
            address: remote.map_or_else(|| "127.0.0.1:4433".into(), |r| r.address.to_string()),
            ambulance: remote.map_or_else(|| "ambulance-1".into(), |r| r.ambulance.clone()),
            certs: remote.map_or_else(|| "certs".into(), |r| r.certs.display().to_string()),
            identity: remote.map_or_else(|| "console".into(), |r| r.identity.clone()),
            zenoh: remote.map_or_else(
                || "tcp/127.0.0.1:7447".into(),
                |r| r.zenoh_connect.join(","),
            ),
            fleet: remote.map_or_else(|| "fleet".into(), |r| r.fleet.clone()),
            connect_timeout: remote.map_or(DEFAULT_CONNECT_TIMEOUT, |r| r.connect_timeout),
            error: None,
        }
    }

    fn request(&self) -> Result<RemoteRequest, String> {
        Ok(RemoteRequest {
            address: self
                .address
                .trim()
                .parse()
                .map_err(|_| format!("{:?} is not an address like 10.0.0.2:4433", self.address))?,
            ambulance: self.ambulance.trim().to_string(),
            certs: self.certs.trim().into(),
            identity: self.identity.trim().to_string(),
            zenoh_connect: self
                .zenoh
                .split(',')
                .map(str::trim)
                .filter(|s| !s.is_empty())
                .map(String::from)
                .collect(),
            fleet: self.fleet.trim().to_string(),
            connect_timeout: self.connect_timeout,
        })
    }
}

/// The console's window state.
pub struct ConsoleApp {
    backend: Backend,
    queue: CommandQueue,
    view: Snapshot,
    renderer: Option<Viewport3d>,
    camera: OrbitCamera,
    camera_placed: bool,
    colouring: Colouring,
    colours: ColourCache,
    input: Input,
    confirm: Option<PendingConfirmation>,
    connect: ConnectForm,
    loopback: LoopbackRequest,
    autopilot: Option<Autopilot>,
}

impl ConsoleApp {
    /// The app over `backend`, drawing the 3-D scene with `renderer` (none: a placeholder,
    /// as in tests without OpenGL).
    pub fn new(backend: Backend, renderer: Option<Viewport3d>, options: AppOptions) -> ConsoleApp {
        let mut queue = CommandQueue::default();
        if options.protocol != Protocol::default() {
            queue.push(Source::Operator, Command::SelectProtocol(options.protocol));
        }
        let loopback = options
            .loopback
            .clone()
            .or(options.loopback_menu.clone())
            .unwrap_or_else(|| LoopbackRequest::new(crate::local::LOOPBACK_ZENOH_LISTEN.into()));
        if let Some(request) = options.loopback {
            queue.push(Source::Operator, Command::StartLoopback(request));
        } else if let (true, Some(remote)) = (options.connect_on_start, &options.remote) {
            queue.push(Source::Operator, Command::Connect(remote.clone()));
        }
        ConsoleApp {
            view: backend.snapshot(),
            backend,
            queue,
            renderer,
            camera: OrbitCamera::looking_at(Point3::new(0.0, 0.0, 0.0), 1.5),
            camera_placed: false,
            colouring: Colouring::default(),
            colours: ColourCache::default(),
            input: Input::new(),
            confirm: None,
            connect: ConnectForm::new(options.remote.as_ref()),
            loopback,
            autopilot: options.autopilot.then(Autopilot::default),
        }
    }

    /// The backend (tests wait on its snapshots).
    pub fn backend(&self) -> &Backend {
        &self.backend
    }

    /// The haptic cursor (tests give it a scripted device).
    pub fn input_mut(&mut self) -> &mut Input {
        &mut self.input
    }

    /// Frees the 3-D view's GL objects (the window is closing).
    pub fn destroy_gl(&self, gl: &eframe::glow::Context) {
        if let Some(renderer) = &self.renderer {
            renderer.destroy(gl);
        }
    }

    /// The snapshot the last frame drew.
    pub fn view(&self) -> &Snapshot {
        &self.view
    }

    /// One frame of the whole window.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        self.view = self.backend.snapshot();
        let ctx = ui.ctx().clone();
        ctx.input(|i| {
            if i.key_pressed(ESTOP_KEY) {
                self.queue.push(Source::Operator, Command::EStop);
            }
            if i.key_pressed(ABORT_KEY) {
                self.queue.push(Source::Operator, Command::Abort);
            }
        });
        self.input
            .follow_fit(self.view.fit.as_ref(), &self.view.triangles);
        self.place_camera();

        egui::Panel::top("bar").show(ui, |ui| self.bar(ui));
        egui::Panel::bottom("log")
            .resizable(true)
            .default_size(150.0)
            .show(ui, |ui| panels::log::show(ui, &self.view));
        egui::Panel::left("session")
            .resizable(true)
            .default_size(300.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| self.session_panels(ui));
            });
        egui::Panel::right("robot")
            .resizable(true)
            .default_size(300.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| self.robot_panels(ui));
            });
        egui::CentralPanel::default().show(ui, |ui| self.viewport(ui));
        panels::plan::confirmation(&ctx, &self.view, &mut self.confirm, &mut self.queue);
        self.connect_window(&ctx);

        if let Some(autopilot) = &mut self.autopilot {
            autopilot.step(&self.view, &mut self.queue);
        }
        for issued in self.queue.drain() {
            self.backend.send(issued);
        }
        ctx.request_repaint_after(REPAINT);
    }

    /// Frames the patient once the first fit places it.
    fn place_camera(&mut self) {
        if self.camera_placed {
            return;
        }
        if let Some(fit) = &self.view.fit {
            self.camera_placed = true;
            let patient = fit.robot_base_from_model.cast::<f32>();
            self.camera.distance_m = 1.6;
            self.camera.set_view(View::Front, &patient);
            // Three quarters from the feet on the robot's side, a little higher, looking
            // at the torso's middle.
            self.camera.orbit(INITIAL_TURN_RAD, INITIAL_RAISE_RAD);
            if let Some(centre) = centroid(&fit.vertices_m) {
                self.camera.target_m = centre;
            }
        }
    }

    fn bar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.menu_button("Session", |ui| {
                ui.checkbox(&mut self.loopback.breathing, "Simulated patient breathes");
                if ui.button("Start loopback ambulance").clicked() {
                    self.queue.push(
                        Source::Operator,
                        Command::StartLoopback(self.loopback.clone()),
                    );
                    ui.close();
                }
                if ui.button("Connect to an ambulance…").clicked() {
                    self.connect.open = true;
                    ui.close();
                }
                if ui.button("Disconnect").clicked() {
                    self.queue.push(Source::Operator, Command::Disconnect);
                    ui.close();
                }
            });
            let status = match &self.view.connection.phase {
                Phase::Connected => format!(
                    "{} · {}",
                    self.view.connection.ambulance.clone().unwrap_or_default(),
                    self.view
                        .robot
                        .mode
                        .map_or_else(|| "–".to_string(), |m| format!("{m:?}"))
                ),
                Phase::Connecting(what) => format!("{what}…"),
                Phase::Disconnected => "not connected".into(),
                Phase::Failed(_) => "connection failed (see the log)".into(),
            };
            ui.label(status);
            ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                let estop = egui::Button::new(
                    egui::RichText::new("E-STOP (F12)")
                        .strong()
                        .color(Color32::WHITE),
                )
                .fill(Color32::from_rgb(200, 20, 20));
                if ui.add(estop).clicked() {
                    self.queue.push(Source::Operator, Command::EStop);
                }
                if ui.button("Abort (Esc)").clicked() {
                    self.queue.push(Source::Operator, Command::Abort);
                }
                if self.view.robot.estop_latched && ui.button("Clear e-stop").clicked() {
                    self.queue.push(Source::Operator, Command::ClearEStop);
                }
            });
        });
    }

    fn session_panels(&mut self, ui: &mut egui::Ui) {
        egui::CollapsingHeader::new("Connection")
            .default_open(true)
            .show(ui, |ui| {
                let zenoh = if self.view.connection.loopback {
                    self.loopback.zenoh_listen.iter().cloned().collect()
                } else {
                    self.connect
                        .request()
                        .map(|r| r.zenoh_connect)
                        .unwrap_or_default()
                };
                let fleet = if self.view.connection.loopback {
                    crate::local::LOOPBACK_FLEET.to_string()
                } else {
                    self.connect.fleet.clone()
                };
                panels::connection::show(ui, &self.view, &zenoh, &fleet, &mut self.queue);
            });
        egui::CollapsingHeader::new("Fit")
            .default_open(true)
            .show(ui, |ui| panels::fit::show(ui, &self.view, &mut self.queue));
        egui::CollapsingHeader::new("Exam")
            .default_open(true)
            .show(ui, |ui| {
                panels::exam::show(ui, &self.view, self.input.pick_command(), &mut self.queue);
            });
        egui::CollapsingHeader::new("Input device")
            .default_open(false)
            .show(ui, |ui| self.input_panel(ui));
    }

    fn robot_panels(&mut self, ui: &mut egui::Ui) {
        egui::CollapsingHeader::new("Plan")
            .default_open(true)
            .show(ui, |ui| {
                let hold = self.input.approve_hold_share(self.view.now_s);
                panels::plan::show(ui, &self.view, &mut self.confirm, hold, &mut self.queue);
            });
        egui::CollapsingHeader::new("Robot")
            .default_open(true)
            .show(ui, |ui| panels::robot::show(ui, &self.view));
    }

    fn input_panel(&mut self, ui: &mut egui::Ui) {
        let current = self.input.kind();
        egui::ComboBox::from_label("Device")
            .selected_text(current.label())
            .show_ui(ui, |ui| {
                for kind in [
                    DeviceKind::MouseKeyboard,
                    DeviceKind::SpaceMouse,
                    DeviceKind::Gamepad,
                ] {
                    if ui.selectable_label(current == kind, kind.label()).clicked() {
                        self.input.select(kind);
                    }
                }
            });
        ui.label(&self.input.status);
        ui.add(egui::Slider::new(self.input.scale_mut(), 0.25..=4.0).text("Scale"));
        let c = self.input.cursor().translation.vector * 1e3;
        ui.label(format!(
            "Cursor ({:.0}, {:.0}, {:.0}) mm{}{}",
            c.x,
            c.y,
            c.z,
            if self.input.is_snapped() {
                ", on the surface"
            } else {
                ""
            },
            if self.input.is_clutched() {
                ", clutched"
            } else {
                ""
            }
        ));
        if ui.button("Snap cursor to surface").clicked() {
            self.input.snap();
        }
    }

    fn viewport(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            let patient = scene::world_from_patient(&self.view);
            for (view, name) in [
                (View::Top, "Top"),
                (View::Left, "Left"),
                (View::Right, "Right"),
                (View::Front, "Front"),
            ] {
                if ui.button(name).clicked() {
                    self.camera.set_view(view, &patient);
                }
            }
            ui.separator();
            ui.selectable_value(&mut self.colouring, Colouring::Height, "Colour by height");
            ui.selectable_value(&mut self.colouring, Colouring::Camera, "Camera colour");
        });
        let cursor = self.input.cursor();
        let scene = scene::build(
            &self.view,
            self.colouring,
            &mut self.colours,
            Some((&cursor, self.input.is_snapped())),
        );
        let response = match &self.renderer {
            Some(renderer) => renderer.show(ui, &mut self.camera, &scene),
            None => teleecho_viewport::show_without_gl(ui, &mut self.camera),
        };
        let rect = response.rect;
        let painter = ui.painter_at(rect);
        for target in &self.view.targets {
            let Some(p) = target.position_m else { continue };
            if let Some(at) = self.camera.project(&Point3::from(p), rect) {
                painter.text(
                    at + egui::vec2(8.0, -8.0),
                    egui::Align2::LEFT_BOTTOM,
                    &target.name,
                    egui::FontId::proportional(13.0),
                    scene::status_colour(&target.status),
                );
            }
        }
        if response.clicked()
            && let Some(pos) = response.interact_pointer_pos()
        {
            let (origin, direction) = self.camera.ray(pos, rect);
            let hit = self
                .input
                .pick_ray(origin.cast::<f64>(), direction.into_inner().cast::<f64>());
            if !hit {
                self.input.status = "no fitted surface under the pointer".into();
            }
        }
        let keys = if response.hovered() {
            keyboard_input(ui)
        } else {
            KeyboardMouseInput::default()
        };
        let plan = self.view.plan.clone();
        self.input
            .frame(self.view.now_s, &keys, plan.as_ref(), &mut self.queue);
    }

    fn connect_window(&mut self, ctx: &egui::Context) {
        if !self.connect.open {
            return;
        }
        let mut open = true;
        egui::Window::new("Connect to an ambulance")
            .open(&mut open)
            .show(ctx, |ui| {
                let form = &mut self.connect;
                egui::Grid::new("connect").num_columns(2).show(ui, |ui| {
                    for (name, value) in [
                        ("Address", &mut form.address),
                        ("Ambulance name", &mut form.ambulance),
                        ("Certificate directory", &mut form.certs),
                        ("Identity", &mut form.identity),
                        ("Zenoh endpoints", &mut form.zenoh),
                        ("Fleet", &mut form.fleet),
                    ] {
                        let label = ui.label(name);
                        ui.text_edit_singleline(value).labelled_by(label.id);
                        ui.end_row();
                    }
                });
                if let Some(error) = &form.error {
                    ui.colored_label(Color32::RED, error);
                }
                ui.horizontal(|ui| {
                    if ui.button("Connect").clicked() {
                        match form.request() {
                            Ok(request) => {
                                form.error = None;
                                form.open = false;
                                self.queue.push(Source::Operator, Command::Connect(request));
                            }
                            Err(why) => form.error = Some(why),
                        }
                    }
                    if ui.button("Find ambulances").clicked()
                        && let Ok(request) = form.request()
                    {
                        self.queue.push(
                            Source::Operator,
                            Command::ListAmbulances {
                                zenoh_connect: request.zenoh_connect,
                                fleet: request.fleet,
                            },
                        );
                    }
                });
                if !self.view.connection.ambulances_seen.is_empty() {
                    ui.label(format!(
                        "Online: {}",
                        self.view.connection.ambulances_seen.join(", ")
                    ));
                }
            });
        if !open {
            self.connect.open = false;
        }
    }
}

impl eframe::App for ConsoleApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        ConsoleApp::ui(self, ui);
    }
}

/// The mean of the finite points.
fn centroid(points_m: &[[f32; 3]]) -> Option<Point3<f32>> {
    let finite: Vec<_> = points_m
        .iter()
        .filter(|p| p.iter().all(|c| c.is_finite()))
        .collect();
    let n = finite.len() as f32;
    let sum = finite.iter().fold(nalgebra::Vector3::zeros(), |s, p| {
        s + nalgebra::Vector3::from(**p)
    });
    (n > 0.0).then(|| Point3::from(sum / n))
}

/// The mouse-and-keyboard device's input while the pointer is over the viewport: A/D,
/// W/S, Q/E move the cursor across, along and up the patient; F snaps it to the surface;
/// Enter plans to it; Ctrl-drag moves it with the mouse.
fn keyboard_input(ui: &egui::Ui) -> KeyboardMouseInput {
    ui.input(|i| {
        let axis = |plus: Key, minus: Key| {
            f64::from(u8::from(i.key_down(plus))) - f64::from(u8::from(i.key_down(minus)))
        };
        // The viewport leaves Ctrl-drags to the cursor (it orbits on plain drags).
        let dragging = i.modifiers.command && i.pointer.primary_down();
        let delta = i.pointer.delta();
        KeyboardMouseInput {
            translate: Vector3::new(
                axis(Key::D, Key::A),
                axis(Key::W, Key::S),
                axis(Key::E, Key::Q),
            ),
            rotate: Vector3::zeros(),
            pointer_delta_px: [f64::from(delta.x), f64::from(delta.y)],
            dragging_with_modifier: dragging,
            buttons: Buttons {
                pick: i.key_down(Key::Enter),
                snap: i.key_down(Key::F),
                clutch: i.modifiers.shift,
                approve_hold: false,
            },
        }
    })
}
