//! The haptic cursor: the chosen 6-DoF device, mapped into the scene with a scale and a
//! clutch, snapped to the fitted surface on demand (the surface normal becomes the probe
//! axis), felt as a virtual wall by devices with force output, and turned into commands:
//! pick a goal on the surface, and hold-to-approve the plan on show.

use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
#[cfg(feature = "gamepad")]
use teleecho_haptic::Gamepad;
use teleecho_haptic::{
    Buttons, CursorMapping, DeviceSample, HapticDevice, KeyboardMouseInput, MouseKeyboard,
    SpaceMouse, SurfacePoint, TriangleSurface, VirtualWall, probe_pose_at,
};

use super::command::{Command, CommandQueue, Source};
use super::snapshot::{FitView, PlanView};

/// How long the device's approve button must be held to approve the plan on show, seconds.
pub const APPROVE_HOLD_S: f64 = 1.5;
/// The virtual wall's stiffness, N/m, and its force cap, N.
const WALL: VirtualWall = VirtualWall {
    stiffness_n_per_m: 400.0,
    max_force_n: 3.0,
};
/// What a console built without the `gamepad` feature says when a gamepad is chosen.
#[cfg(not(feature = "gamepad"))]
pub const GAMEPAD_MISSING: &str = "Gamepads need a build with `--features gamepad` (gilrs, \
    which links libudev); the current device stays in use";
/// Where the cursor starts above the patient's origin, metres.
const START_HEIGHT_M: f64 = 0.2;

/// Which device steers the cursor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DeviceKind {
    /// Keys in the viewport (A/D, W/S, Q/E), Ctrl-drag, and clicks on the surface.
    MouseKeyboard,
    /// A 3Dconnexion SpaceMouse through spacenavd.
    SpaceMouse,
    /// A gamepad through gilrs; only in a build with the `gamepad` feature (elsewhere the
    /// menu says so and selecting it explains why it is missing).
    Gamepad,
    /// A scripted device (tests, demos).
    Scripted,
}

impl DeviceKind {
    /// The name in the device menu.
    pub fn label(self) -> &'static str {
        match self {
            DeviceKind::MouseKeyboard => "Mouse and keyboard",
            DeviceKind::SpaceMouse => "SpaceMouse (spacenavd)",
            DeviceKind::Gamepad if cfg!(feature = "gamepad") => "Gamepad",
            DeviceKind::Gamepad => "Gamepad (needs a build with --features gamepad)",
            DeviceKind::Scripted => "Scripted",
        }
    }
}

/// The cursor and its device.
pub struct Input {
    /// The device in use; `None` for the mouse and keyboard.
    device: Option<Box<dyn HapticDevice>>,
    keyboard: MouseKeyboard,
    kind: DeviceKind,
    /// What the device is doing or why it could not open.
    pub status: String,
    mapping: CursorMapping,
    surface: Option<(u64, TriangleSurface)>,
    snapped: Option<SurfacePoint>,
    last_buttons: Buttons,
    /// A hold of the approve button that began, pressed, while this plan was on show
    /// awaiting approval: the plan, its hash and when the press came.
    approve_hold: Option<(teleecho_protocol::PlanId, teleecho_protocol::PlanHash, f64)>,
    approved_hold_for: Option<teleecho_protocol::PlanId>,
    aligned_to_fit: bool,
}

impl Default for Input {
    fn default() -> Self {
        Input::new()
    }
}

impl Input {
    /// The mouse and keyboard, cursor at the origin until a fit places it.
    pub fn new() -> Input {
        Input {
            device: None,
            keyboard: MouseKeyboard::new(0.1, 1.0),
            kind: DeviceKind::MouseKeyboard,
            status: "keys A/D W/S Q/E move the cursor; click the torso to pick".into(),
            mapping: CursorMapping::new(1.0, Isometry3::identity(), Isometry3::identity()),
            surface: None,
            snapped: None,
            last_buttons: Buttons::default(),
            approve_hold: None,
            approved_hold_for: None,
            aligned_to_fit: false,
        }
    }

    /// The device in use.
    pub fn kind(&self) -> DeviceKind {
        self.kind
    }

    /// Opens `kind`; on failure the mouse and keyboard stay and the status says why.
    pub fn select(&mut self, kind: DeviceKind) {
        let opened: Result<Box<dyn HapticDevice>, String> = match kind {
            DeviceKind::MouseKeyboard => {
                self.device = None;
                self.kind = kind;
                self.status = "keys A/D W/S Q/E move the cursor; click the torso to pick".into();
                return;
            }
            DeviceKind::SpaceMouse => SpaceMouse::connect()
                .map(|d| Box::new(d) as Box<dyn HapticDevice>)
                .map_err(|e| e.to_string()),
            #[cfg(feature = "gamepad")]
            DeviceKind::Gamepad => Gamepad::open()
                .map(|d| Box::new(d) as Box<dyn HapticDevice>)
                .map_err(|e| e.to_string()),
            #[cfg(not(feature = "gamepad"))]
            DeviceKind::Gamepad => {
                self.status = GAMEPAD_MISSING.into();
                return;
            }
            DeviceKind::Scripted => Err("a scripted device is given by a test or demo".into()),
        };
        match opened {
            Ok(device) => self.use_device(device, kind),
            Err(why) => self.status = format!("{} unavailable: {why}", kind.label()),
        }
    }

    /// Steers the cursor with `device` from now on (the cursor stays where it is).
    pub fn use_device(&mut self, device: Box<dyn HapticDevice>, kind: DeviceKind) {
        self.status = format!("{} in use", device.name());
        self.device = Some(device);
        self.kind = kind;
        let cursor = self.mapping.cursor();
        let scene_from_device = self.mapping.scene_from_device;
        self.mapping = CursorMapping::new(self.mapping.scale, scene_from_device, cursor);
    }

    /// Translation scale, scene metres per device metre.
    pub fn scale_mut(&mut self) -> &mut f64 {
        &mut self.mapping.scale
    }

    /// Follows the fit: the surface to snap to and feel, and the device axes aligned with
    /// the patient's (x to the left, y to the head, z up).
    pub fn follow_fit(&mut self, fit: Option<&FitView>, triangles: &[[u32; 3]]) {
        let Some(fit) = fit else {
            // No fit (a re-fit, a new session): nothing picked on the old one stays.
            self.surface = None;
            self.snapped = None;
            return;
        };
        if self
            .surface
            .as_ref()
            .is_some_and(|(v, _)| *v == fit.version)
        {
            return;
        }
        let vertices = fit
            .vertices_m
            .iter()
            .map(|p| Point3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])))
            .collect();
        match TriangleSurface::new(vertices, triangles.to_vec()) {
            Ok(surface) => self.surface = Some((fit.version, surface.with_smooth_normals(true))),
            Err(e) => {
                self.status = format!("the fitted surface cannot be used: {e}");
                self.surface = None;
            }
        }
        self.mapping.scene_from_device =
            Isometry3::from_parts(Translation3::identity(), fit.robot_base_from_model.rotation);
        if !self.aligned_to_fit {
            self.aligned_to_fit = true;
            let up = fit.robot_base_from_model.rotation * Vector3::z();
            let start = fit.robot_base_from_model.translation.vector + up * START_HEIGHT_M;
            self.mapping.set_cursor(Isometry3::from_parts(
                Translation3::from(start),
                UnitQuaternion::identity(),
            ));
        }
    }

    /// One frame: reads the device (fed `keys` when it is the mouse and keyboard), moves
    /// the cursor, pushes the wall force, and queues what the buttons ask for.
    pub fn frame(
        &mut self,
        now_s: f64,
        keys: &KeyboardMouseInput,
        plan: Option<&PlanView>,
        queue: &mut CommandQueue,
    ) {
        let device: &mut dyn HapticDevice = match &mut self.device {
            Some(device) => device.as_mut(),
            None => {
                self.keyboard.feed(keys);
                &mut self.keyboard
            }
        };
        let sample = match device.poll(now_s) {
            Ok(sample) => sample,
            Err(e) => {
                self.status = format!("{}: {e}", device.name());
                None
            }
        };
        let Some(sample) = sample.filter(DeviceSample::is_finite) else {
            // No reading: no hold goes on.
            self.approve_hold = None;
            return;
        };
        // Keys and clicks are the operator's own hands; a device is logged as one.
        let source = if self.device.is_none() {
            Source::Operator
        } else {
            Source::Device
        };
        let before = self.mapping.cursor();
        let cursor = self.mapping.update(&sample);
        if (cursor.translation.vector - before.translation.vector).norm() > 1e-6 {
            // Moved off the surface point it was snapped to.
            self.snapped = None;
        }
        if let Some(device) = self.device.as_mut().filter(|d| d.has_force_output()) {
            let force_n = match &self.surface {
                Some((_, surface)) => {
                    WALL.force_n(surface, &Point3::from(cursor.translation.vector))
                }
                None => Vector3::zeros(),
            };
            let device_force_n = self.mapping.scene_from_device.rotation.inverse() * force_n;
            if let Err(e) = device.set_force(device_force_n) {
                self.status = format!("{}: {e}", device.name());
            }
        }
        let buttons = sample.buttons;
        let pressed = |now: bool, before: bool| now && !before;
        if pressed(buttons.snap, self.last_buttons.snap) {
            self.snap();
        }
        if pressed(buttons.pick, self.last_buttons.pick) {
            if self.snapped.is_none() {
                self.snap();
            }
            if let Some(command) = self.pick_command() {
                queue.push(source, command);
            }
        }
        let pressed_now = pressed(buttons.approve_hold, self.last_buttons.approve_hold);
        self.hold_to_approve(now_s, buttons.approve_hold, pressed_now, plan, queue);
        self.last_buttons = buttons;
    }

    /// Hold-to-approve: the approve button pressed while the plan is on show awaiting
    /// approval, and held for [`APPROVE_HOLD_S`], approves that plan, once. A button
    /// already held when the plan appeared, or a hold through a change of plan, approves
    /// nothing.
    fn hold_to_approve(
        &mut self,
        now_s: f64,
        held: bool,
        pressed_now: bool,
        plan: Option<&PlanView>,
        queue: &mut CommandQueue,
    ) {
        let approvable = plan.filter(|p| p.held && !p.approved);
        let (Some(plan), true) = (approvable, held) else {
            self.approve_hold = None;
            return;
        };
        if pressed_now {
            self.approve_hold = Some((plan.plan_id, plan.hash, now_s));
        }
        let Some((plan_id, hash, since_s)) = self.approve_hold else {
            return;
        };
        if plan_id != plan.plan_id || hash != plan.hash {
            self.approve_hold = None;
            return;
        }
        if now_s - since_s >= APPROVE_HOLD_S && self.approved_hold_for != Some(plan_id) {
            self.approved_hold_for = Some(plan_id);
            queue.push(Source::Device, Command::ApprovePlan { plan_id, hash });
        }
    }

    /// How far through the hold-to-approve the device is, 0 to 1.
    pub fn approve_hold_share(&self, now_s: f64) -> Option<f64> {
        self.approve_hold
            .map(|(_, _, since)| ((now_s - since) / APPROVE_HOLD_S).clamp(0.0, 1.0))
    }

    /// Moves the cursor onto the nearest point of the fitted surface, its axis along the
    /// inward normal.
    pub fn snap(&mut self) {
        let Some((_, surface)) = &self.surface else {
            self.status = "no fitted surface to snap to yet".into();
            return;
        };
        let here = Point3::from(self.mapping.cursor().translation.vector);
        if let Some(point) = surface.closest(&here) {
            self.place(point);
        }
    }

    /// Picks the first surface point along a ray (a click in the viewport); false on a
    /// miss.
    pub fn pick_ray(&mut self, origin_m: Point3<f64>, direction: Vector3<f64>) -> bool {
        let (Some((_, surface)), Some(direction)) = (&self.surface, Unit::try_new(direction, 1e-9))
        else {
            return false;
        };
        match surface.raycast(&origin_m, &direction) {
            Some(point) => {
                self.place(point);
                true
            }
            None => false,
        }
    }

    fn place(&mut self, point: SurfacePoint) {
        let across = self.mapping.scene_from_device.rotation * Vector3::x();
        self.mapping.set_cursor(probe_pose_at(&point, &across));
        self.snapped = Some(point);
    }

    /// The command that plans to the snapped cursor, if it is on the surface.
    pub fn pick_command(&self) -> Option<Command> {
        let point = self.snapped.as_ref()?;
        Some(Command::PlanPicked {
            point_m: point.point_m.coords.into(),
            outward_normal: point.outward_normal.into_inner().into(),
        })
    }

    /// The cursor pose in the scene (robot base frame).
    pub fn cursor(&self) -> Isometry3<f64> {
        self.mapping.cursor()
    }

    /// Whether the cursor sits on the fitted surface.
    pub fn is_snapped(&self) -> bool {
        self.snapped.is_some()
    }

    /// Whether the clutch is held (device motion does not move the cursor).
    pub fn is_clutched(&self) -> bool {
        self.mapping.is_clutched()
    }
}

#[cfg(test)]
mod tests {
    use teleecho_haptic::ScriptedDevice;

    use super::*;
    use crate::gui::snapshot::tests::held_plan;

    fn holding(approve_hold: bool) -> DeviceSample {
        DeviceSample {
            device_from_handle: Isometry3::identity(),
            buttons: Buttons {
                approve_hold,
                ..Buttons::default()
            },
        }
    }

    fn run(input: &mut Input, plan: Option<&PlanView>, times_s: &[f64]) -> Vec<Command> {
        let mut queue = CommandQueue::default();
        for &t in times_s {
            input.frame(t, &KeyboardMouseInput::default(), plan, &mut queue);
        }
        queue
            .drain()
            .into_iter()
            .inspect(|i| assert_eq!(i.source, Source::Device))
            .map(|i| i.command)
            .collect()
    }

    #[cfg(not(feature = "gamepad"))]
    #[test]
    fn without_the_feature_gamepads_say_how_to_get_them() {
        let mut input = Input::new();
        assert!(DeviceKind::Gamepad.label().contains("--features gamepad"));
        input.select(DeviceKind::Gamepad);
        assert_eq!(input.kind(), DeviceKind::MouseKeyboard);
        assert_eq!(input.status, GAMEPAD_MISSING);
    }

    #[cfg(feature = "gamepad")]
    #[test]
    fn with_the_feature_gamepads_open_or_say_why_not() {
        let mut input = Input::new();
        assert_eq!(DeviceKind::Gamepad.label(), "Gamepad");
        input.select(DeviceKind::Gamepad);
        // CI has no pads (gilrs then opens with none) and may have no udev.
        assert!(
            input.kind() == DeviceKind::Gamepad || input.status.contains("unavailable"),
            "{}",
            input.status
        );
    }

    fn device_holding_from(t_s: f64) -> Box<ScriptedDevice> {
        Box::new(ScriptedDevice::new(vec![
            (0.0, holding(false)),
            (t_s, holding(true)),
            (1e6, holding(true)),
        ]))
    }

    #[test]
    fn holding_the_approve_button_approves_the_held_plan_once_after_the_hold_time() {
        let mut input = Input::new();
        input.use_device(device_holding_from(1.0), DeviceKind::Scripted);
        let plan = held_plan(4);
        let early = run(&mut input, Some(&plan), &[0.5, 1.0, 1.5, 2.0, 2.4]);
        assert!(early.is_empty(), "held 1.4 s: {early:?}");
        let approved = run(&mut input, Some(&plan), &[2.6, 3.0, 4.0]);
        assert_eq!(
            approved,
            vec![Command::ApprovePlan {
                plan_id: plan.plan_id,
                hash: plan.hash
            }]
        );
    }

    #[test]
    fn a_button_held_since_before_the_plan_appeared_approves_nothing() {
        let mut input = Input::new();
        input.use_device(device_holding_from(0.0), DeviceKind::Scripted);
        assert!(run(&mut input, None, &[0.1, 0.5, 1.0]).is_empty());
        let plan = held_plan(6);
        assert!(run(&mut input, Some(&plan), &[1.1, 2.0, 3.0, 5.0]).is_empty());
    }

    #[test]
    fn holding_approves_nothing_the_ambulance_does_not_hold() {
        let mut input = Input::new();
        input.use_device(device_holding_from(0.0), DeviceKind::Scripted);
        let mut plan = held_plan(5);
        plan.held = false;
        assert!(run(&mut input, Some(&plan), &[0.1, 1.0, 2.0, 3.0]).is_empty());
        assert!(run(&mut input, None, &[4.0, 6.0]).is_empty());
    }

    #[test]
    fn a_pick_without_a_fitted_surface_plans_nothing() {
        let mut input = Input::new();
        let pick = |pick| DeviceSample {
            device_from_handle: Isometry3::identity(),
            buttons: Buttons {
                pick,
                ..Buttons::default()
            },
        };
        input.use_device(
            Box::new(ScriptedDevice::new(vec![
                (0.0, pick(false)),
                (1.0, pick(true)),
            ])),
            DeviceKind::Scripted,
        );
        assert!(run(&mut input, None, &[0.0, 1.0, 2.0]).is_empty());
        assert!(!input.is_snapped());
        assert!(input.pick_command().is_none());
    }
}
