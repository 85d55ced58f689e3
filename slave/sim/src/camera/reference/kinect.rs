//! The Kinect model's per-pixel pass as it was before the table-driven
//! [`KinectModel::apply`]: a `SmallRng` draw per random decision, a ziggurat Gaussian per
//! reading. Kept unchanged so the camera benchmark can measure the two in the same run.

use rand::Rng;
use rand::rngs::SmallRng;
use rand_distr::{Distribution, StandardNormal};

use super::raster::Raster;
use crate::camera::kinect::{AxialNoise, KinectModel};
use crate::camera::scene::Rgb;

/// Mask bit: near a depth edge.
const EDGE: u8 = 1;
/// Mask bit: edge neighbourhood being grown.
const GROWN: u8 = 2;
/// Mask bit: in the projector's shadow.
const SHADOW: u8 = 4;

/// The earlier [`KinectModel::apply`]: turns a render into a frame's buffers: `depth_mm` (one value per pixel) and `rgb`
/// (three bytes per pixel), both resized to the raster; `mask` is a reusable scratch
/// buffer.
pub fn apply(
    model: &KinectModel,
    raster: &Raster,
    triangle_rgb: &[Rgb],
    rng: &mut SmallRng,
    mask: &mut Vec<u8>,
    depth_mm: &mut Vec<u16>,
    rgb: &mut Vec<u8>,
) {
    let n = raster.width() * raster.height();
    depth_mm.clear();
    depth_mm.resize(n, 0);
    rgb.clear();
    rgb.resize(3 * n, 0);
    let fx_px = raster.intrinsics().map_or(0.0, |k| k.fx);
    build_mask(model, raster, fx_px, mask);
    let grazing = model.grazing.map(|g| {
        let (c0, c1) = (g.start_rad.cos(), g.full_rad.cos());
        (c0 as f32, 1.0 / (c0 - c1).max(1e-9) as f32)
    });
    let edge_p = model.edges.map_or(0.0, |e| e.probability);
    let sensor = Sensor::new(model);
    let colour = model.colour;
    // Triangular noise from two uniform bytes (std 255/sqrt(6)) scaled to the sigma.
    let colour_scale = colour.noise_sigma / (255.0 / 6f32.sqrt());
    let pixels = raster
        .triangle_ids()
        .iter()
        .zip(raster.depth_m())
        .zip(raster.cos_incidence())
        .zip(mask.iter())
        .zip(depth_mm.iter_mut().zip(rgb.chunks_exact_mut(3)));
    for ((((&tri, &z), &cos), &m), (out_depth, out_rgb)) in pixels {
        let seen = triangle_rgb.get(tri as usize);
        let (base, shade) = match seen {
            Some(c) => (*c, 1.0 - colour.shading + colour.shading * cos),
            None => (colour.background, 1.0),
        };
        let bits = if colour_scale > 0.0 {
            rng.random::<u64>()
        } else {
            0x00ff_00ff_00ff_00ff // zero noise: 0xff + 0x00 - 255
        };
        for (c, (out, &b)) in out_rgb.iter_mut().zip(&base).enumerate() {
            let word = bits >> (16 * c);
            let noise = (word & 0xff) as f32 + ((word >> 8) & 0xff) as f32 - 255.0;
            let value = f32::from(b) * shade + noise * colour_scale;
            *out = (value.clamp(0.0, 255.0) + 0.5) as u8;
        }
        if seen.is_none()
            || m & SHADOW != 0
            || (m & EDGE != 0 && edge_p > 0.0 && rng.random::<f64>() < edge_p)
        {
            continue;
        }
        if let Some((c0, inv_span)) = grazing
            && cos < c0
            && rng.random::<f32>() < (c0 - cos) * inv_span
        {
            continue;
        }
        let z_m = sensor.measure(model, f64::from(z), f64::from(cos), rng);
        if z_m >= model.min_depth_m && z_m <= model.max_depth_m {
            // In range, so positive and far below 65.535 m: `+ 0.5` then `as` rounds.
            *out_depth = (z_m * 1000.0 + 0.5) as u16;
        }
    }
}

/// Marks edge and shadow pixels in `mask`.
fn build_mask(model: &KinectModel, raster: &Raster, fx_px: f64, mask: &mut Vec<u8>) {
    let (w, h) = (raster.width(), raster.height());
    mask.clear();
    mask.resize(w * h, 0);
    let depth = raster.depth_m();
    if let Some(edges) = model.edges.filter(|e| e.probability > 0.0) {
        let threshold = edges.threshold_m as f32;
        // Zero depth (no surface) next to a surface counts as an edge too.
        let jump = |a: f32, b: f32| (a - b).abs() > threshold;
        for v in 0..h {
            for u in 0..w {
                let i = v * w + u;
                let d = depth[i];
                if u + 1 < w && jump(d, depth[i + 1]) {
                    mask[i] |= EDGE;
                    mask[i + 1] |= EDGE;
                }
                if v + 1 < h && jump(d, depth[i + w]) {
                    mask[i] |= EDGE;
                    mask[i + w] |= EDGE;
                }
            }
        }
        for _ in 1..edges.width_px {
            grow(mask, w, h);
        }
    }
    if let Some(shadow) = model.shadow {
        let fb = (fx_px * shadow.baseline_m) as f32;
        for v in 0..h {
            // The projector sees column u at projector column u - f b / z; scanning
            // from the right, a surface whose projector column lies right of one
            // already seen is hidden from the projector.
            let mut min_column = f32::INFINITY;
            for u in (0..w).rev() {
                let i = v * w + u;
                let z = depth[i];
                if z <= 0.0 {
                    continue;
                }
                let column = u as f32 - fb / z;
                if column > min_column + 0.1 {
                    mask[i] |= SHADOW;
                } else {
                    min_column = min_column.min(column);
                }
            }
        }
    }
}

/// Per-frame constants of [`KinectModel::apply`]'s depth measurement.
struct Sensor {
    /// `f b s`: disparity steps times depth (step count = `fbs / z`), if quantising.
    fbs: Option<f64>,
    /// With the quadratic model (or none), the pre-quantisation noise is `k z^2`: `k`.
    quadratic_pre: Option<f64>,
    /// `fbs / k` for every step count `k` down to half the minimum range (saves a
    /// division per pixel).
    depth_of_steps: Vec<f64>,
}

impl Sensor {
    fn new(model: &KinectModel) -> Sensor {
        let fbs = model
            .quantisation
            .map(|q| q.focal_px * q.baseline_m * q.steps_per_px);
        let quadratic_pre = match model.noise {
            AxialNoise::Off => Some(0.0),
            // The step is z^2 / fbs, so the noise left after quantisation's own share is
            // z^2 sqrt(c^2 - 1 / (12 fbs^2)).
            AxialNoise::Quadratic { coefficient_per_m } => Some(match fbs {
                Some(fbs) => (coefficient_per_m.powi(2) - 1.0 / (12.0 * fbs * fbs))
                    .max(0.0)
                    .sqrt(),
                None => coefficient_per_m,
            }),
            AxialNoise::Nguyen2012 => None,
        };
        let depth_of_steps = match fbs {
            Some(fbs) if model.min_depth_m > 0.0 => {
                let most = (2.0 * fbs / model.min_depth_m).min(1e5) as u64;
                (0..=most)
                    .map(|k| {
                        if k == 0 {
                            f64::INFINITY
                        } else {
                            fbs / k as f64
                        }
                    })
                    .collect()
            }
            _ => Vec::new(),
        };
        Sensor {
            fbs,
            quadratic_pre,
            depth_of_steps,
        }
    }

    /// One noisy, quantised reading of a surface at true depth `z_m`.
    fn measure(&self, model: &KinectModel, z_m: f64, cos: f64, rng: &mut SmallRng) -> f64 {
        let sigma = match (self.quadratic_pre, self.fbs) {
            (Some(k), _) => k * z_m * z_m,
            (None, Some(fbs)) => {
                let step = z_m * z_m / fbs;
                (model.noise.sigma_m(z_m, cos).powi(2) - step * step / 12.0)
                    .max(0.0)
                    .sqrt()
            }
            (None, None) => model.noise.sigma_m(z_m, cos),
        };
        let noisy = if sigma > 0.0 {
            let n: f64 = StandardNormal.sample(rng);
            z_m + sigma * n
        } else {
            z_m
        };
        match self.fbs {
            // Nearest disparity step (`as` truncates a non-negative value: + 0.5 rounds).
            Some(fbs) if noisy > 0.0 => {
                let steps = (fbs / noisy + 0.5) as u64;
                match self.depth_of_steps.get(steps as usize) {
                    Some(&z) => z,
                    None => fbs / steps as f64,
                }
            }
            Some(_) => 0.0,
            None => noisy,
        }
    }
}

/// Grows the [`EDGE`] pixels of `mask` by one pixel (4-neighbourhood).
fn grow(mask: &mut [u8], w: usize, h: usize) {
    for v in 0..h {
        for u in 0..w {
            let i = v * w + u;
            if mask[i] & EDGE == 0 {
                continue;
            }
            if u > 0 {
                mask[i - 1] |= GROWN;
            }
            if u + 1 < w {
                mask[i + 1] |= GROWN;
            }
            if v > 0 {
                mask[i - w] |= GROWN;
            }
            if v + 1 < h {
                mask[i + w] |= GROWN;
            }
        }
    }
    for m in mask.iter_mut() {
        if *m & GROWN != 0 {
            *m = (*m | EDGE) & !GROWN;
        }
    }
}
