//! [`Raster`]: a z-buffer triangle rasteriser for the simulated depth cameras.
//!
//! Each frame transforms the scene's vertices into the camera frame (OpenCV axes: x
//! right, y down, z forward), clips every triangle against the near plane, projects it
//! with the pinhole [`Intrinsics`] and fills it with edge functions over its bounding box
//! on a fixed-point grid of 1/256 px, with the top-left fill rule (a pixel centre on an
//! edge shared by two triangles belongs to exactly one of them). Inverse depth is affine
//! in screen space, so interpolating it and inverting gives the perspective-correct
//! camera-frame z. Triangles the scene marks single-sided (closed meshes wound outwards)
//! are skipped when they face away from the camera; the rest are drawn from both sides.
//!
//! Per pixel it keeps the nearest surface's depth along the optical axis (metres), its
//! triangle id and `|n · ray|`, the cosine of the angle of incidence between the pixel's
//! ray and the triangle's (flat) normal, which the Kinect model uses for dropouts. The
//! buffers are kept across frames: rendering allocates only when the scene or the image
//! grows.

use nalgebra::{Isometry3, Point3, Vector3};
use teleecho_slave_core::perception::Intrinsics;

use super::scene::Scene;

/// Triangle id of a pixel that sees no surface.
pub const NO_SURFACE: u32 = u32::MAX;

/// Sub-pixel resolution of the fixed-point screen coordinates, bits.
const SUBPIXEL_BITS: u32 = 8;
/// One pixel in fixed point.
const ONE: i64 = 1 << SUBPIXEL_BITS;
/// Projected coordinates beyond this many pixels from the image are dropped (a triangle
/// that close to the near plane and that far off axis is not worth drawing, and the
/// fixed-point edge functions stay far from overflow).
const GUARD_PX: f64 = 4.0e6;
/// Bounding boxes narrower than this many pixels are filled by testing every pixel;
/// wider ones by solving each row's span (three divisions a row).
const NARROW_PX: i64 = 12;

/// A projected vertex: pixel coordinates and inverse depth (1/m).
#[derive(Debug, Clone, Copy)]
struct ScreenVertex {
    u: f64,
    v: f64,
    inv_z: f64,
}

/// The z-buffer rasteriser and its per-pixel outputs. See the module docs.
#[derive(Debug, Clone, Default)]
pub struct Raster {
    width: usize,
    height: usize,
    inv_depth: Vec<f32>,
    depth_m: Vec<f32>,
    triangle: Vec<u32>,
    cos_incidence: Vec<f32>,
    vertices_in_camera: Vec<Point3<f64>>,
    normals_in_camera: Vec<Vector3<f32>>,
    /// Unit ray of every pixel, for `rays_for`'s intrinsics.
    rays: Vec<Vector3<f32>>,
    rays_for: Option<Intrinsics>,
}

impl Raster {
    /// An empty rasteriser; buffers are sized by the first [`Raster::render`].
    pub fn new() -> Raster {
        Raster::default()
    }

    /// Image width of the last render, pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Image height of the last render, pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Intrinsics of the last render.
    pub fn intrinsics(&self) -> Option<Intrinsics> {
        self.rays_for
    }

    /// Depth along the optical axis of the nearest surface per pixel (row-major),
    /// metres; 0 where no surface is seen.
    pub fn depth_m(&self) -> &[f32] {
        &self.depth_m
    }

    /// Inverse of [`Raster::depth_m`] per pixel, 1/m; 0 where no surface is seen.
    pub fn inv_depth(&self) -> &[f32] {
        &self.inv_depth
    }

    /// Scene triangle id seen at each pixel, or [`NO_SURFACE`].
    pub fn triangle_ids(&self) -> &[u32] {
        &self.triangle
    }

    /// `|n · ray|` per pixel: the cosine of the angle between the pixel's ray and the seen
    /// triangle's normal (1 head-on, 0 grazing); 0 where no surface is seen.
    pub fn cos_incidence(&self) -> &[f32] {
        &self.cos_incidence
    }

    /// Renders `scene` seen from a camera at `bed_from_camera` with `intrinsics`, keeping
    /// only surfaces at least `near_m` in front of it.
    pub fn render(
        &mut self,
        scene: &Scene,
        bed_from_camera: &Isometry3<f64>,
        intrinsics: &Intrinsics,
        near_m: f64,
    ) {
        self.clear(intrinsics);
        // One rotation matrix for all vertices (a quaternion per point costs twice as much).
        let camera_from_bed = bed_from_camera.inverse();
        let rotation = camera_from_bed.rotation.to_rotation_matrix();
        let (r, t) = (rotation.matrix(), camera_from_bed.translation.vector);
        self.vertices_in_camera.clear();
        self.vertices_in_camera.extend(
            scene
                .vertices_in_bed()
                .iter()
                .map(|p| Point3::from(r * p.coords + t)),
        );
        self.normals_in_camera.clear();
        let near_m = if near_m.is_finite() {
            near_m.max(1e-6)
        } else {
            1e-6
        };
        let single_sided = scene.single_sided();
        // Normals are indexed by triangle id; drawing runs last to first, as the scenes
        // add what is nearest the cameras (patient, arm) after what lies behind it (floor,
        // bed), so most farther pixels fail the depth test instead of being overwritten.
        self.normals_in_camera
            .resize(scene.triangles().len(), Vector3::zeros());
        for (id, t) in scene.triangles().iter().enumerate().rev() {
            let corners = t.map(|i| {
                self.vertices_in_camera
                    .get(i as usize)
                    .copied()
                    .unwrap_or_else(Point3::origin)
            });
            let cross = (corners[1] - corners[0]).cross(&(corners[2] - corners[0]));
            // Culled before normalising: half the body faces away from each camera.
            let facing_away = cross.dot(&corners[0].coords) > 0.0;
            if facing_away && single_sided.get(id).copied().unwrap_or(false) {
                continue;
            }
            let normal = cross.try_normalize(1e-18).unwrap_or_else(Vector3::zeros);
            if let Some(n) = self.normals_in_camera.get_mut(id) {
                *n = normal.cast::<f32>();
            }
            if normal == Vector3::zeros() {
                continue;
            }
            self.draw_clipped(&corners, id as u32, intrinsics, near_m);
        }
        self.resolve(intrinsics);
    }

    /// Sizes the buffers for `intrinsics` and empties them.
    fn clear(&mut self, intrinsics: &Intrinsics) {
        self.width = intrinsics.width as usize;
        self.height = intrinsics.height as usize;
        let n = self.width * self.height;
        // Depth and incidence are written for every pixel by `resolve`.
        self.inv_depth.clear();
        self.inv_depth.resize(n, 0.0);
        self.depth_m.resize(n, 0.0);
        self.cos_incidence.resize(n, 0.0);
        self.triangle.clear();
        self.triangle.resize(n, NO_SURFACE);
    }

    /// Clips a camera-frame triangle against `z = near_m` (Sutherland–Hodgman: three or
    /// four vertices remain) and draws what is left as a fan.
    fn draw_clipped(
        &mut self,
        corners: &[Point3<f64>; 3],
        id: u32,
        intrinsics: &Intrinsics,
        near_m: f64,
    ) {
        let behind = corners.iter().filter(|p| p.z < near_m).count();
        if behind == 3 {
            return;
        }
        let mut polygon = [Point3::origin(); 4];
        let mut n = 0;
        if behind == 0 {
            polygon[..3].copy_from_slice(corners);
            n = 3;
        } else {
            for k in 0..3 {
                let (a, b) = (corners[k], corners[(k + 1) % 3]);
                if a.z >= near_m {
                    polygon[n] = a;
                    n += 1;
                }
                if (a.z >= near_m) != (b.z >= near_m) && n < 4 {
                    let s = (near_m - a.z) / (b.z - a.z);
                    polygon[n] = a + (b - a) * s;
                    n += 1;
                }
            }
        }
        let mut screen = [ScreenVertex {
            u: 0.0,
            v: 0.0,
            inv_z: 0.0,
        }; 4];
        for (s, p) in screen.iter_mut().zip(&polygon[..n]) {
            let inv_z = 1.0 / p.z;
            *s = ScreenVertex {
                u: intrinsics.fx * p.x * inv_z + intrinsics.cx,
                v: intrinsics.fy * p.y * inv_z + intrinsics.cy,
                inv_z,
            };
        }
        for k in 1..n.saturating_sub(1) {
            self.fill(&[screen[0], screen[k], screen[k + 1]], id);
        }
    }

    /// Fills one projected triangle into the z-buffer.
    fn fill(&mut self, triangle: &[ScreenVertex; 3], id: u32) {
        if triangle
            .iter()
            .any(|s| !(s.u.abs() < GUARD_PX && s.v.abs() < GUARD_PX && s.inv_z > 0.0))
        {
            return;
        }
        // Round half away from zero (`as` truncates; `f64::round` is a libm call).
        let fixed = |x: f64| {
            let f = x * ONE as f64;
            (f + 0.5f64.copysign(f)) as i64
        };
        let mut x = triangle.map(|s| fixed(s.u));
        let mut y = triangle.map(|s| fixed(s.v));
        let mut inv_z = triangle.map(|s| s.inv_z);
        let area = (x[1] - x[0]) * (y[2] - y[0]) - (y[1] - y[0]) * (x[2] - x[0]);
        if area == 0 {
            return;
        }
        // Both windings are drawn: make every triangle positive so its edges are too.
        if area < 0 {
            x.swap(1, 2);
            y.swap(1, 2);
            inv_z.swap(1, 2);
        }
        // Pixel range of the bounding box (pixel centres at integer coordinates).
        let ceil_px = |f: i64| -((-f).div_euclid(ONE));
        let floor_px = |f: i64| f.div_euclid(ONE);
        let (w, h) = (self.width as i64, self.height as i64);
        let u0 = ceil_px(x[0].min(x[1]).min(x[2])).max(0);
        let u1 = floor_px(x[0].max(x[1]).max(x[2])).min(w - 1);
        let v0 = ceil_px(y[0].min(y[1]).min(y[2])).max(0);
        let v1 = floor_px(y[0].max(y[1]).max(y[2])).min(h - 1);
        if u0 > u1 || v0 > v1 {
            return;
        }
        // Edge k runs from vertex k+1 to k+2, opposite vertex k; it is positive inside.
        // Top-left rule: a centre exactly on a top or left edge is inside, on any other
        // edge outside (the bias turns `>= 0` into `> 0` for those).
        let mut row = [0i64; 3];
        let mut step_u = [0i64; 3];
        let mut step_v = [0i64; 3];
        let (pu, pv) = (u0 * ONE, v0 * ONE);
        for k in 0..3 {
            let (a, b) = ((k + 1) % 3, (k + 2) % 3);
            let (dx, dy) = (x[b] - x[a], y[b] - y[a]);
            let top_left = dy < 0 || (dy == 0 && dx > 0);
            let bias = if top_left { 0 } else { -1 };
            row[k] = dx * (pv - y[a]) - dy * (pu - x[a]) + bias;
            step_u[k] = -dy * ONE;
            step_v[k] = dx * ONE;
        }
        // Inverse depth as a plane over the (snapped) pixel coordinates.
        let scale = 1.0 / ONE as f64;
        let (x0, y0) = (x[0] as f64 * scale, y[0] as f64 * scale);
        let (dx1, dy1) = (x[1] as f64 * scale - x0, y[1] as f64 * scale - y0);
        let (dx2, dy2) = (x[2] as f64 * scale - x0, y[2] as f64 * scale - y0);
        let (dz1, dz2) = (inv_z[1] - inv_z[0], inv_z[2] - inv_z[0]);
        let denom = dx1 * dy2 - dx2 * dy1;
        let a = (dz1 * dy2 - dz2 * dy1) / denom;
        let b = (dx1 * dz2 - dx2 * dz1) / denom;
        let width = self.width;
        let last = u1 - u0;
        if last < NARROW_PX {
            self.fill_narrow(
                row,
                step_u,
                step_v,
                (u0, u1, v0, v1),
                (a, b, x0, y0, inv_z[0]),
                id,
            );
            return;
        }
        for v in v0..=v1 {
            // The row's span, exactly: edge k is `row[k] + step_u[k] * j` at column u0 + j.
            let (mut lo, mut hi) = (0i64, last);
            for (&e, &s) in row.iter().zip(&step_u) {
                if s > 0 {
                    lo = lo.max(-e.div_euclid(s));
                } else if s < 0 {
                    hi = hi.min(e.div_euclid(-s));
                } else if e < 0 {
                    hi = -1;
                }
            }
            if lo <= hi {
                let first = u0 + lo;
                let base = v as usize * width;
                let start = base + first as usize;
                let end = base + (u0 + hi) as usize + 1;
                let iz0 = (inv_z[0] + a * (first as f64 - x0) + b * (v as f64 - y0)) as f32;
                let a32 = a as f32;
                if let (Some(depths), Some(ids)) = (
                    self.inv_depth.get_mut(start..end),
                    self.triangle.get_mut(start..end),
                ) {
                    // Branch-free, no carried sum: the compiler vectorises this loop.
                    for (j, (depth, tri)) in depths.iter_mut().zip(ids.iter_mut()).enumerate() {
                        let izf = iz0 + a32 * j as f32;
                        let nearer = izf > *depth;
                        *depth = if nearer { izf } else { *depth };
                        *tri = if nearer { id } else { *tri };
                    }
                }
            }
            for (r, s) in row.iter_mut().zip(&step_v) {
                *r += s;
            }
        }
    }

    /// [`Raster::fill`] for a narrow bounding box: tests every pixel's edge functions,
    /// which is cheaper than solving for each row's span when rows are short.
    #[allow(clippy::too_many_arguments)]
    fn fill_narrow(
        &mut self,
        mut row: [i64; 3],
        step_u: [i64; 3],
        step_v: [i64; 3],
        (u0, u1, v0, v1): (i64, i64, i64, i64),
        (a, b, x0, y0, inv_z0): (f64, f64, f64, f64, f64),
        id: u32,
    ) {
        let width = self.width;
        for v in v0..=v1 {
            let mut e = row;
            let mut iz = inv_z0 + a * (u0 as f64 - x0) + b * (v as f64 - y0);
            let base = v as usize * width;
            for u in u0..=u1 {
                if (e[0] | e[1] | e[2]) >= 0 {
                    let i = base + u as usize;
                    let izf = iz as f32;
                    if let (Some(depth), Some(tri)) =
                        (self.inv_depth.get_mut(i), self.triangle.get_mut(i))
                        && izf > *depth
                    {
                        *depth = izf;
                        *tri = id;
                    }
                }
                for (e, s) in e.iter_mut().zip(&step_u) {
                    *e += s;
                }
                iz += a;
            }
            for (r, s) in row.iter_mut().zip(&step_v) {
                *r += s;
            }
        }
    }

    /// Turns inverse depth into depth and computes each seen pixel's incidence cosine.
    fn resolve(&mut self, intrinsics: &Intrinsics) {
        if self.rays_for != Some(*intrinsics) {
            self.rays.clear();
            for v in 0..self.height {
                for u in 0..self.width {
                    let ray = intrinsics.ray(u as f64, v as f64);
                    self.rays.push(ray.cast::<f32>());
                }
            }
            self.rays_for = Some(*intrinsics);
        }
        for ((&tri, &iz), (ray, (depth, cos))) in self.triangle.iter().zip(&self.inv_depth).zip(
            self.rays
                .iter()
                .zip(self.depth_m.iter_mut().zip(self.cos_incidence.iter_mut())),
        ) {
            let Some(n) = self.normals_in_camera.get(tri as usize) else {
                (*depth, *cos) = (0.0, 0.0);
                continue;
            };
            *depth = 1.0 / iz;
            *cos = n.dot(ray).abs();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::scene::SKIN_RGB;

    /// A camera at the bed origin looking along the bed's +z (so camera and bed axes agree).
    fn identity_camera() -> Isometry3<f64> {
        Isometry3::identity()
    }

    fn pixel_point(k: &Intrinsics, u: f64, v: f64, z: f64) -> Point3<f64> {
        k.deproject(u, v, z)
    }

    fn count(raster: &Raster, id: u32) -> usize {
        raster.triangle_ids().iter().filter(|&&t| t == id).count()
    }

    #[test]
    fn a_triangle_covers_the_expected_pixels() {
        let k = Intrinsics::kinect_v1();
        let mut scene = Scene::new();
        // Corners at pixel centres (100, 100), (200, 100), (100, 200), 1.5 m away.
        let v = [
            pixel_point(&k, 100.0, 100.0, 1.5),
            pixel_point(&k, 200.0, 100.0, 1.5),
            pixel_point(&k, 100.0, 200.0, 1.5),
        ];
        scene.add_mesh("t", &v, &[[0, 1, 2]], SKIN_RGB);
        let mut raster = Raster::new();
        raster.render(&scene, &identity_camera(), &k, 0.1);
        let w = k.width as usize;
        let covered = |u: usize, v: usize| raster.triangle_ids()[v * w + u] == 0;
        // Inside, on the top and left edges: drawn; beyond the hypotenuse and outside: not.
        assert!(covered(150, 120) && covered(100, 150) && covered(150, 100));
        assert!(covered(100, 100));
        assert!(!covered(99, 150) && !covered(150, 99) && !covered(160, 160));
        assert!(!covered(200, 100) && !covered(100, 200));
        // Rows 100..200: row v covers columns 100..(200 - (v - 100)), the hypotenuse's
        // centres excluded: 100 + 99 + ... + 1.
        assert_eq!(count(&raster, 0), (1..=100).sum::<usize>());
        let depth = raster.depth_m()[150 * w + 120];
        assert!((depth - 1.5).abs() < 1e-5);
        // Head-on: the incidence cosine is the ray's z component.
        let ray = k.ray(120.0, 150.0);
        assert!((f64::from(raster.cos_incidence()[150 * w + 120]) - ray.z).abs() < 1e-5);
    }

    #[test]
    fn shared_edges_are_filled_exactly_once() {
        let k = Intrinsics::kinect_v1();
        let corners = [
            pixel_point(&k, 100.0, 100.0, 1.0),
            pixel_point(&k, 200.0, 100.0, 1.0),
            pixel_point(&k, 200.0, 200.0, 1.0),
            pixel_point(&k, 100.0, 200.0, 1.0),
        ];
        let halves = [[0u32, 1, 2], [0, 2, 3]];
        let mut raster = Raster::new();
        let mut total = 0;
        for half in halves {
            let mut scene = Scene::new();
            scene.add_mesh("half", &corners, &[half], SKIN_RGB);
            raster.render(&scene, &identity_camera(), &k, 0.1);
            total += count(&raster, 0);
        }
        // A 100 x 100 pixel square, each pixel drawn by exactly one half.
        assert_eq!(total, 100 * 100);
        let mut scene = Scene::new();
        scene.add_mesh("square", &corners, &halves, SKIN_RGB);
        raster.render(&scene, &identity_camera(), &k, 0.1);
        assert_eq!(count(&raster, 0) + count(&raster, 1), 100 * 100);
    }

    #[test]
    fn nearer_triangles_occlude_farther_ones_and_depth_is_perspective_correct() {
        let k = Intrinsics::kinect_v1();
        let mut scene = Scene::new();
        let far = [
            Point3::new(-2.0, -2.0, 2.0),
            Point3::new(2.0, -2.0, 2.0),
            Point3::new(0.0, 2.0, 2.0),
        ];
        // A slanted triangle in front: z from 1 to 1.8 across the image.
        let near = [
            Point3::new(-0.3, -0.3, 1.0),
            Point3::new(0.3, -0.3, 1.0),
            Point3::new(0.0, 0.4, 1.8),
        ];
        scene.add_mesh("near", &near, &[[0, 1, 2]], SKIN_RGB);
        scene.add_mesh("far", &far, &[[0, 1, 2]], SKIN_RGB);
        let mut raster = Raster::new();
        raster.render(&scene, &identity_camera(), &k, 0.1);
        let w = k.width as usize;
        let centre = 240 * w + 320;
        assert_eq!(raster.triangle_ids()[centre], 0);
        // The plane through `near`: z = 1 + (y + 0.3) * 0.8 / 0.7; along the pixel's ray
        // y = z * (v - cy) / fy.
        let t = (240.0 - k.cy) / k.fy;
        let z_expected = (1.0 + 0.3 * 0.8 / 0.7) / (1.0 - t * 0.8 / 0.7);
        assert!((f64::from(raster.depth_m()[centre]) - z_expected).abs() < 1e-5);
        // Beside the near triangle, the far one shows at 2 m.
        let side = 240 * w + 100;
        assert_eq!(raster.triangle_ids()[side], 1);
        assert!((raster.depth_m()[side] - 2.0).abs() < 1e-5);
        let last = k.pixel_count() - 1;
        assert_eq!(raster.depth_m()[last], 0.0);
        assert_eq!(raster.triangle_ids()[last], NO_SURFACE);
    }

    #[test]
    fn triangles_crossing_the_near_plane_are_clipped() {
        let k = Intrinsics::kinect_v1();
        let mut scene = Scene::new();
        // A floor 0.5 m below the camera reaching behind it: only z >= near is drawn.
        scene.add_mesh(
            "floor",
            &[
                Point3::new(-5.0, 0.5, -5.0),
                Point3::new(5.0, 0.5, -5.0),
                Point3::new(0.0, 0.5, 20.0),
            ],
            &[[0, 1, 2]],
            SKIN_RGB,
        );
        let mut raster = Raster::new();
        raster.render(&scene, &identity_camera(), &k, 0.3);
        let w = k.width as usize;
        // Below the horizon the floor is seen at z = 0.5 * fy / (v - cy).
        let v = 400usize;
        let z = 0.5 * k.fy / (v as f64 - k.cy);
        assert!((f64::from(raster.depth_m()[v * w + 320]) - z).abs() < 1e-4);
        // Above the horizon nothing.
        assert_eq!(raster.triangle_ids()[100 * w + 320], NO_SURFACE);
        // Nothing nearer than the near plane.
        assert!(
            raster
                .depth_m()
                .iter()
                .all(|&d| d == 0.0 || d >= 0.3 - 1e-4)
        );
        // Head-on incidence of a floor seen straight down the bottom row's centre column
        // is its ray's y component.
        let last = (k.height as usize - 1) * w + 320;
        let ray = k.ray(320.0, f64::from(k.height - 1));
        assert!((f64::from(raster.cos_incidence()[last]) - ray.y).abs() < 1e-4);
    }
}
