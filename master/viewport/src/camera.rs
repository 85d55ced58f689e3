//! The orbit camera: where the viewer stands, the matrices the renderer needs, projection
//! to the screen and picking rays, and the mouse input that moves it.
//!
//! The world frame is z-up (the robot base frame). The camera orbits `target_m` on a sphere
//! of radius `distance_m`: `yaw_rad` turns about world z (0 puts the eye on world +x of the
//! target) and `pitch_rad` raises the eye above the target's horizontal plane. The view
//! frame follows OpenGL: x right, y up on screen, the camera looking along -z.

use eframe::egui;
use nalgebra::{Isometry3, Matrix4, Point3, Unit, Vector3, Vector4};

/// Closest the pitch comes to straight up or down (rad): at the poles the z-up orbit has
/// no defined screen "up", so the pitch stops 1° short of them.
pub const PITCH_LIMIT_RAD: f32 = 89.0 * std::f32::consts::PI / 180.0;
/// Nearest the eye may come to the target (m): closer than this the near plane clips the
/// probe face.
pub const MIN_DISTANCE_M: f32 = 0.05;
/// Farthest the eye may go from the target (m): beyond this the patient is a few pixels.
pub const MAX_DISTANCE_M: f32 = 20.0;
/// Elevation of the eye above the target for [`View::Left`] and [`View::Right`] (rad): a
/// little above the bed so the patient's flank is seen, not the bed edge.
pub const SIDE_VIEW_PITCH_RAD: f32 = 15.0 * std::f32::consts::PI / 180.0;
/// Elevation of the eye for [`View::Front`] (rad): from the feet, slightly above, so the
/// torso's front is seen in perspective.
pub const FRONT_VIEW_PITCH_RAD: f32 = 25.0 * std::f32::consts::PI / 180.0;
/// Orbit rate for a primary drag (rad per point dragged): a drag across a 600-point
/// viewport turns the view by about a third of a turn.
pub const ORBIT_RAD_PER_POINT: f32 = 0.006;
/// Zoom per point of scroll: `distance *= exp(-scroll * ZOOM_PER_SCROLL_POINT)`; one wheel
/// notch (about 50 points) changes the distance by about 10 %.
pub const ZOOM_PER_SCROLL_POINT: f32 = 0.002;

const DEFAULT_FOV_Y_RAD: f32 = 45.0 * std::f32::consts::PI / 180.0;
const DEFAULT_DISTANCE_M: f32 = 1.5;

/// Named views of the patient, for one-click buttons on the console.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum View {
    /// From above, looking down the patient's -z with the head towards the top of the
    /// screen (so the patient's left, +x, is on screen right for a supine patient).
    Top,
    /// From the patient's left side (+x), looking at the centre, slightly above.
    Left,
    /// From the patient's right side (-x), looking at the centre, slightly above.
    Right,
    /// From the patient's feet, looking headwards, slightly above.
    Front,
}

/// A camera that orbits a target point; the console's 3-D viewport view.
///
/// All fields are public so the app can save and restore views; the methods sanitise
/// non-finite or out-of-range values, so a bad field never panics (it gives a default
/// view instead).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrbitCamera {
    /// The point the camera looks at and orbits, in the world frame (m).
    pub target_m: Point3<f32>,
    /// Turn of the eye about world z around the target (rad); 0 = eye on world +x.
    pub yaw_rad: f32,
    /// Elevation of the eye above the target's horizontal plane (rad), within
    /// ±[`PITCH_LIMIT_RAD`].
    pub pitch_rad: f32,
    /// Eye-to-target distance (m), within [[`MIN_DISTANCE_M`], [`MAX_DISTANCE_M`]].
    pub distance_m: f32,
    /// Vertical field of view (rad).
    pub fov_y_rad: f32,
}

impl Default for OrbitCamera {
    fn default() -> Self {
        OrbitCamera::looking_at(Point3::origin(), DEFAULT_DISTANCE_M)
    }
}

impl OrbitCamera {
    /// A camera looking at `target_m` from `distance_m` away, from the world's +x side and
    /// 30° above, with a 45° vertical field of view.
    pub fn looking_at(target_m: Point3<f32>, distance_m: f32) -> OrbitCamera {
        let distance_m = if distance_m.is_finite() {
            distance_m.clamp(MIN_DISTANCE_M, MAX_DISTANCE_M)
        } else {
            DEFAULT_DISTANCE_M
        };
        OrbitCamera {
            target_m,
            yaw_rad: 0.0,
            pitch_rad: 30.0_f32.to_radians(),
            distance_m,
            fov_y_rad: DEFAULT_FOV_Y_RAD,
        }
    }

    /// Turns the eye around the target: yaw about world z, pitch up or down. The pitch is
    /// clamped to ±[`PITCH_LIMIT_RAD`], the yaw wrapped to (-π, π]; non-finite deltas are
    /// ignored.
    pub fn orbit(&mut self, delta_yaw_rad: f32, delta_pitch_rad: f32) {
        let s = self.sanitized();
        let mut yaw = s.yaw_rad;
        if delta_yaw_rad.is_finite() {
            yaw = wrap_angle(yaw + delta_yaw_rad);
        }
        let mut pitch = s.pitch_rad;
        if delta_pitch_rad.is_finite() {
            pitch = (pitch + delta_pitch_rad).clamp(-PITCH_LIMIT_RAD, PITCH_LIMIT_RAD);
        }
        self.yaw_rad = yaw;
        self.pitch_rad = pitch;
    }

    /// Moves the target in the view plane by a screen drag, scaled so that a point at the
    /// target's depth stays under the cursor. `delta_px` and `viewport_height_px` must be in
    /// the same unit (egui points or pixels); a drag right moves the scene right.
    pub fn pan(&mut self, delta_px: egui::Vec2, viewport_height_px: f32) {
        let finite = delta_px.x.is_finite() && delta_px.y.is_finite();
        if !finite || !viewport_height_px.is_finite() || viewport_height_px <= 0.0 {
            return;
        }
        let s = self.sanitized();
        let world_per_px = 2.0 * s.distance_m * (s.fov_y_rad * 0.5).tan() / viewport_height_px;
        let world_from_view = s.world_from_view();
        let right = world_from_view.rotation * Vector3::x();
        let up = world_from_view.rotation * Vector3::y();
        let moved = s.target_m + (-right * delta_px.x + up * delta_px.y) * world_per_px;
        if moved.coords.iter().all(|c| c.is_finite()) {
            self.target_m = moved;
        }
    }

    /// Moves the eye towards (factor < 1) or away from (factor > 1) the target:
    /// `distance *= factor`, clamped to [[`MIN_DISTANCE_M`], [`MAX_DISTANCE_M`]].
    /// A non-finite or non-positive factor is ignored.
    pub fn zoom(&mut self, factor: f32) {
        if !factor.is_finite() || factor <= 0.0 {
            return;
        }
        let d = self.sanitized().distance_m;
        self.distance_m = (d * factor).clamp(MIN_DISTANCE_M, MAX_DISTANCE_M);
    }

    /// Jumps to a named view of the patient, looking at the patient frame's origin and
    /// keeping the distance. Patient axes: x = the patient's left, y = towards the head,
    /// z = up from the bed (supine).
    ///
    /// The camera orbits about world z, so for a patient frame that is not level in the
    /// world the view is the nearest one the orbit can give (the yaw from the patient axes'
    /// horizontal parts, the pitch fixed per view).
    pub fn set_view(&mut self, view: View, world_from_patient: &Isometry3<f32>) {
        let s = self.sanitized();
        let target = world_from_patient.translation.vector;
        if !target.iter().all(|c| c.is_finite()) {
            return;
        }
        let axis = |v: Vector3<f32>| world_from_patient.rotation * v;
        // The horizontal direction from the target to the eye, and the eye's elevation.
        let (eye_dir, pitch) = match view {
            // Eye a hair towards the feet so that the head is at the screen top.
            View::Top => (-axis(Vector3::y()), PITCH_LIMIT_RAD),
            View::Left => (axis(Vector3::x()), SIDE_VIEW_PITCH_RAD),
            View::Right => (-axis(Vector3::x()), SIDE_VIEW_PITCH_RAD),
            View::Front => (-axis(Vector3::y()), FRONT_VIEW_PITCH_RAD),
        };
        let yaw = if eye_dir.x.hypot(eye_dir.y) > 1e-6 && eye_dir.iter().all(|c| c.is_finite()) {
            eye_dir.y.atan2(eye_dir.x)
        } else {
            s.yaw_rad
        };
        *self = OrbitCamera {
            target_m: Point3::from(target),
            yaw_rad: yaw,
            pitch_rad: pitch,
            ..s
        };
    }

    /// Where the eye is, in the world frame (m).
    pub fn eye_m(&self) -> Point3<f32> {
        let s = self.sanitized();
        s.target_m + eye_offset(s.yaw_rad, s.pitch_rad) * s.distance_m
    }

    /// The camera's pose: maps the view frame (x right, y up, looking along -z) to the
    /// world frame.
    pub fn world_from_view(&self) -> Isometry3<f32> {
        self.view_from_world().inverse()
    }

    /// The inverse of [`Self::world_from_view`]: maps world points into the view frame.
    pub fn view_from_world(&self) -> Isometry3<f32> {
        let s = self.sanitized();
        let eye = s.eye_m();
        Isometry3::look_at_rh(&eye, &s.target_m, &Vector3::z())
    }

    /// The near and far clip distances (m) for the current distance: near scales with the
    /// distance so close-ups keep depth precision; far leaves 20 m behind the target.
    pub fn clip_planes_m(&self) -> (f32, f32) {
        let d = self.sanitized().distance_m;
        ((0.02 * d).clamp(0.002, 0.2), d + 20.0)
    }

    /// The OpenGL projection times the view: maps world points to clip space for a
    /// viewport of width/height `aspect` (a bad aspect is taken as 1).
    pub fn clip_from_world(&self, aspect: f32) -> Matrix4<f32> {
        self.clip_from_view(aspect) * self.view_from_world().to_homogeneous()
    }

    /// The OpenGL perspective projection (right-handed view, depth to [-1, 1]).
    pub fn clip_from_view(&self, aspect: f32) -> Matrix4<f32> {
        let s = self.sanitized();
        let aspect = sanitize_aspect(aspect);
        let (near, far) = s.clip_planes_m();
        let f = 1.0 / (s.fov_y_rad * 0.5).tan();
        let mut m = Matrix4::zeros();
        m[(0, 0)] = f / aspect;
        m[(1, 1)] = f;
        m[(2, 2)] = (far + near) / (near - far);
        m[(2, 3)] = 2.0 * far * near / (near - far);
        m[(3, 2)] = -1.0;
        m
    }

    /// Where a world point appears in `rect` (egui points), or `None` if it is behind the
    /// camera or not finite. Points outside the viewport still project (off `rect`).
    pub fn project(&self, point_m: &Point3<f32>, rect: egui::Rect) -> Option<egui::Pos2> {
        if !point_m.coords.iter().all(|c| c.is_finite()) {
            return None;
        }
        let clip = self.clip_from_world(rect_aspect(rect))
            * Vector4::new(point_m.x, point_m.y, point_m.z, 1.0);
        // Behind the eye, on its plane, or NaN.
        if clip.w.is_nan() || clip.w <= 1e-6 {
            return None;
        }
        let (nx, ny) = (clip.x / clip.w, clip.y / clip.w);
        let pos = egui::pos2(
            rect.left() + (nx + 1.0) * 0.5 * rect.width(),
            rect.top() + (1.0 - ny) * 0.5 * rect.height(),
        );
        (pos.x.is_finite() && pos.y.is_finite()).then_some(pos)
    }

    /// The picking ray through screen position `pos` in `rect`: its origin at the eye and
    /// its unit direction, both in the world frame.
    pub fn ray(&self, pos: egui::Pos2, rect: egui::Rect) -> (Point3<f32>, Unit<Vector3<f32>>) {
        let s = self.sanitized();
        let world_from_view = s.world_from_view();
        let origin = Point3::from(world_from_view.translation.vector);
        let (w, h) = (rect.width().max(1e-3), rect.height().max(1e-3));
        let nx = (pos.x - rect.left()) / w * 2.0 - 1.0;
        let ny = 1.0 - (pos.y - rect.top()) / h * 2.0;
        let tan_half = (s.fov_y_rad * 0.5).tan();
        let aspect = sanitize_aspect(w / h);
        let dir_view = Vector3::new(nx * tan_half * aspect, ny * tan_half, -1.0);
        let dir_view = if dir_view.iter().all(|c| c.is_finite()) {
            dir_view
        } else {
            -Vector3::z()
        };
        (
            origin,
            Unit::new_normalize(world_from_view.rotation * dir_view),
        )
    }

    /// A copy with every field finite and in range (defaults replace bad values), so the
    /// matrices never hold NaN and never divide by zero.
    fn sanitized(&self) -> OrbitCamera {
        let target_m = if self.target_m.coords.iter().all(|c| c.is_finite()) {
            self.target_m
        } else {
            Point3::origin()
        };
        let finite_or = |v: f32, d: f32| if v.is_finite() { v } else { d };
        OrbitCamera {
            target_m,
            yaw_rad: wrap_angle(finite_or(self.yaw_rad, 0.0)),
            pitch_rad: finite_or(self.pitch_rad, 0.0).clamp(-PITCH_LIMIT_RAD, PITCH_LIMIT_RAD),
            distance_m: finite_or(self.distance_m, DEFAULT_DISTANCE_M)
                .clamp(MIN_DISTANCE_M, MAX_DISTANCE_M),
            fov_y_rad: finite_or(self.fov_y_rad, DEFAULT_FOV_Y_RAD).clamp(0.05, 3.0),
        }
    }
}

/// Unit vector from the target to the eye for a yaw and pitch.
fn eye_offset(yaw_rad: f32, pitch_rad: f32) -> Vector3<f32> {
    let (sy, cy) = yaw_rad.sin_cos();
    let (sp, cp) = pitch_rad.sin_cos();
    Vector3::new(cp * cy, cp * sy, sp)
}

/// Wraps an angle to (-π, π].
fn wrap_angle(a: f32) -> f32 {
    use std::f32::consts::{PI, TAU};
    let w = (a + PI).rem_euclid(TAU) - PI;
    if w <= -PI { w + TAU } else { w }
}

fn sanitize_aspect(aspect: f32) -> f32 {
    if aspect.is_finite() && aspect > 1e-6 {
        aspect.min(1e6)
    } else {
        1.0
    }
}

fn rect_aspect(rect: egui::Rect) -> f32 {
    rect.width() / rect.height()
}

/// Moves `camera` from the pointer input on `response` (the viewport's response; it must
/// sense drags): primary drag orbits (not with Ctrl/Cmd held: that drag is the caller's),
/// secondary or middle drag pans, scroll and pinch
/// (or ctrl+scroll) zoom while the pointer is over the viewport. Double clicks and plain
/// clicks are left to the caller. Shared by the GL viewport and [`crate::show_without_gl`].
pub fn handle_camera_input(ui: &egui::Ui, response: &egui::Response, camera: &mut OrbitCamera) {
    let rect = response.rect;
    // A primary drag with Ctrl (Cmd) held belongs to the caller: the console moves its
    // haptic cursor with it.
    let cursor_drag = ui.input(|i| i.modifiers.command);
    if response.dragged_by(egui::PointerButton::Primary) && !cursor_drag {
        let d = response.drag_delta();
        camera.orbit(-d.x * ORBIT_RAD_PER_POINT, d.y * ORBIT_RAD_PER_POINT);
    }
    if response.dragged_by(egui::PointerButton::Secondary)
        || response.dragged_by(egui::PointerButton::Middle)
    {
        camera.pan(response.drag_delta(), rect.height());
    }
    if response.contains_pointer() {
        let (scroll, zoom) = ui.input(|i| (i.smooth_scroll_delta().y, i.zoom_delta()));
        if scroll != 0.0 {
            camera.zoom((-scroll * ZOOM_PER_SCROLL_POINT).exp());
        }
        if zoom != 1.0 && zoom > 0.0 {
            camera.zoom(1.0 / zoom);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect() -> egui::Rect {
        egui::Rect::from_min_size(egui::pos2(10.0, 20.0), egui::vec2(800.0, 500.0))
    }

    fn world_from_patient() -> Isometry3<f32> {
        // The patient's bed somewhere off the robot base, turned 24° about z.
        Isometry3::new(
            Vector3::new(0.45, -0.2, -0.1),
            Vector3::z() * 24.0_f32.to_radians(),
        )
    }

    #[test]
    fn project_and_ray_round_trip() {
        let mut cam = OrbitCamera::looking_at(Point3::new(0.1, 0.2, 0.3), 1.2);
        cam.orbit(0.7, -0.2);
        let p = Point3::new(0.25, 0.05, 0.4);
        let pos = cam.project(&p, rect()).unwrap();
        assert!(rect().contains(pos));
        let (origin, dir) = cam.ray(pos, rect());
        let to_p = p - origin;
        let off_ray = (to_p - dir.into_inner() * to_p.dot(&dir)).norm();
        assert!(off_ray < 1e-4, "{off_ray}");
        assert!(to_p.dot(&dir) > 0.0);
        // The target projects to the centre of the rect.
        let c = cam.project(&cam.target_m, rect()).unwrap();
        assert!((c - rect().center()).length() < 1e-3);
    }

    #[test]
    fn project_behind_camera_or_nan_is_none() {
        let cam = OrbitCamera::looking_at(Point3::origin(), 1.0);
        let eye = cam.eye_m();
        let behind = eye + (eye - cam.target_m);
        assert_eq!(cam.project(&behind, rect()), None);
        assert_eq!(cam.project(&Point3::new(f32::NAN, 0.0, 0.0), rect()), None);
        let mut bad = cam;
        bad.distance_m = f32::NAN;
        bad.fov_y_rad = f32::INFINITY;
        assert!(bad.project(&Point3::origin(), rect()).is_some());
        assert!(
            cam.project(&Point3::origin(), egui::Rect::NOTHING)
                .is_none()
        );
    }

    #[test]
    fn top_view_head_up_left_on_screen_right() {
        let wfp = world_from_patient();
        let mut cam = OrbitCamera::looking_at(Point3::origin(), 1.0);
        cam.set_view(View::Top, &wfp);
        assert!((cam.target_m.coords - wfp.translation.vector).norm() < 1e-6);
        let c = cam.project(&(wfp * Point3::origin()), rect()).unwrap();
        let head = cam
            .project(&(wfp * Point3::new(0.0, 0.3, 0.0)), rect())
            .unwrap();
        let left = cam
            .project(&(wfp * Point3::new(0.2, 0.0, 0.0)), rect())
            .unwrap();
        assert!(head.y < c.y - 50.0, "head towards the top of the screen");
        assert!((head.x - c.x).abs() < 3.0);
        assert!(left.x > c.x + 50.0, "the patient's left on screen right");
        assert!((left.y - c.y).abs() < 3.0);
        // Looking down: the eye is above the patient.
        let eye_in_patient = wfp.inverse() * cam.eye_m();
        assert!(eye_in_patient.z > 0.99 * cam.distance_m);
    }

    #[test]
    fn side_and_front_views_see_the_right_side() {
        let wfp = world_from_patient();
        let mut cam = OrbitCamera::default();
        let depth = |cam: &OrbitCamera, p: Point3<f32>| -(cam.view_from_world() * (wfp * p)).z;
        cam.set_view(View::Left, &wfp);
        let eye = wfp.inverse() * cam.eye_m();
        assert!(eye.x > 0.9 * cam.distance_m && eye.z > 0.0);
        assert!(
            depth(&cam, Point3::new(0.15, 0.0, 0.0)) < depth(&cam, Point3::new(-0.15, 0.0, 0.0))
        );
        // The head is on screen right when the patient's left faces the camera.
        let c = cam.project(&wfp.translation.vector.into(), rect()).unwrap();
        let head = cam
            .project(&(wfp * Point3::new(0.0, 0.3, 0.0)), rect())
            .unwrap();
        assert!(head.x > c.x);

        cam.set_view(View::Right, &wfp);
        let eye = wfp.inverse() * cam.eye_m();
        assert!(eye.x < -0.9 * cam.distance_m);

        cam.set_view(View::Front, &wfp);
        let eye = wfp.inverse() * cam.eye_m();
        assert!(eye.y < -0.8 * cam.distance_m && eye.z > 0.1 * cam.distance_m);
        let left = cam
            .project(&(wfp * Point3::new(0.2, 0.0, 0.0)), rect())
            .unwrap();
        assert!(
            left.x > c.x,
            "from the feet, the patient's left is on screen right"
        );
    }

    #[test]
    fn zoom_clamps_and_ignores_bad_factors() {
        let mut cam = OrbitCamera::looking_at(Point3::origin(), 1.0);
        cam.zoom(0.5);
        assert!((cam.distance_m - 0.5).abs() < 1e-6);
        for bad in [f32::NAN, f32::INFINITY, 0.0, -2.0] {
            cam.zoom(bad);
            assert!((cam.distance_m - 0.5).abs() < 1e-6);
        }
        cam.zoom(1e-6);
        assert_eq!(cam.distance_m, MIN_DISTANCE_M);
        cam.zoom(1e9);
        assert_eq!(cam.distance_m, MAX_DISTANCE_M);
        cam.distance_m = f32::NAN;
        cam.zoom(2.0);
        assert!(cam.distance_m.is_finite());
    }

    #[test]
    fn orbit_clamps_pitch_and_wraps_yaw() {
        let mut cam = OrbitCamera::default();
        cam.orbit(0.0, 10.0);
        assert_eq!(cam.pitch_rad, PITCH_LIMIT_RAD);
        cam.orbit(0.0, -100.0);
        assert_eq!(cam.pitch_rad, -PITCH_LIMIT_RAD);
        cam.orbit(7.0, f32::NAN);
        assert_eq!(cam.pitch_rad, -PITCH_LIMIT_RAD);
        assert!((cam.yaw_rad - (7.0 - std::f32::consts::TAU)).abs() < 1e-5);
        cam.orbit(f32::NAN, 0.1);
        assert!((cam.yaw_rad - (7.0 - std::f32::consts::TAU)).abs() < 1e-5);
        // At the clamp the view matrix is still well defined.
        assert!(
            cam.clip_from_world(1.5).iter().all(|v| v.is_finite()),
            "finite at the pitch limit"
        );
    }

    #[test]
    fn pan_moves_the_target_in_the_view_plane_under_the_cursor() {
        let mut cam = OrbitCamera::looking_at(Point3::new(0.0, 0.0, 0.2), 1.0);
        cam.orbit(0.4, 0.3);
        let before = cam;
        let r = rect();
        // A point at the target's depth, somewhere on screen.
        let p = before.target_m + before.world_from_view().rotation * Vector3::new(0.05, 0.03, 0.0);
        let p_before = before.project(&p, r).unwrap();
        let delta = egui::vec2(40.0, -25.0);
        cam.pan(delta, r.height());
        let moved = cam.target_m - before.target_m;
        let forward = before.world_from_view().rotation * -Vector3::z();
        assert!(moved.dot(&forward).abs() < 1e-6, "in the view plane");
        assert!(moved.norm() > 1e-3);
        assert_eq!(cam.yaw_rad, before.yaw_rad);
        let p_after = cam.project(&p, r).unwrap();
        assert!(
            ((p_after - p_before) - delta).length() < 0.05,
            "follows the cursor"
        );
        // Bad input leaves it alone.
        let kept = cam;
        cam.pan(egui::vec2(f32::NAN, 1.0), r.height());
        cam.pan(delta, 0.0);
        assert_eq!(cam, kept);
    }

    #[test]
    fn clip_from_world_is_finite_for_bad_aspect() {
        let cam = OrbitCamera::default();
        for aspect in [0.0, -1.0, f32::NAN, f32::INFINITY] {
            assert!(cam.clip_from_world(aspect).iter().all(|v| v.is_finite()));
        }
    }
}
