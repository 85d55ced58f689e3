//! The z-buffer rasteriser as it was before the current [`crate::camera::Raster`]: kept
//! unchanged so the camera benchmark can measure the two in the same run (see
//! [`super`]). Not used by the simulator.

use nalgebra::{Isometry3, Point3, Vector3};
use teleecho_slave_core::perception::Intrinsics;

use crate::camera::scene::Scene;

use crate::camera::raster::NO_SURFACE;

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

/// The earlier z-buffer rasteriser and its per-pixel outputs.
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
        let camera_from_bed = bed_from_camera.inverse();
        self.vertices_in_camera.clear();
        self.vertices_in_camera
            .extend(scene.vertices_in_bed().iter().map(|p| camera_from_bed * p));
        self.normals_in_camera.clear();
        let near_m = if near_m.is_finite() {
            near_m.max(1e-6)
        } else {
            1e-6
        };
        let single_sided = scene.single_sided();
        for (id, t) in scene.triangles().iter().enumerate() {
            let corners = t.map(|i| {
                self.vertices_in_camera
                    .get(i as usize)
                    .copied()
                    .unwrap_or_else(Point3::origin)
            });
            let normal = (corners[1] - corners[0])
                .cross(&(corners[2] - corners[0]))
                .try_normalize(1e-18)
                .unwrap_or_else(Vector3::zeros);
            self.normals_in_camera.push(normal.cast::<f32>());
            let facing_away = normal.dot(&corners[0].coords) > 0.0;
            if normal == Vector3::zeros()
                || (facing_away && single_sided.get(id).copied().unwrap_or(false))
            {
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
        for (buffer, value) in [
            (&mut self.inv_depth, 0.0),
            (&mut self.depth_m, 0.0),
            (&mut self.cos_incidence, 0.0),
        ] {
            buffer.clear();
            buffer.resize(n, value);
        }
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
                let mut iz = inv_z[0] + a * (first as f64 - x0) + b * (v as f64 - y0);
                if let (Some(depths), Some(ids)) = (
                    self.inv_depth.get_mut(start..end),
                    self.triangle.get_mut(start..end),
                ) {
                    for (depth, tri) in depths.iter_mut().zip(ids.iter_mut()) {
                        let izf = iz as f32;
                        if izf > *depth {
                            *depth = izf;
                            *tri = id;
                        }
                        iz += a;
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
                continue;
            };
            *depth = 1.0 / iz;
            *cos = n.dot(ray).abs();
        }
    }
}
