//! [`KinectModel`]: how a first-generation Kinect turns the true depth of a rendered scene
//! into what its driver delivers.
//!
//! Per pixel, in order:
//! 1. axial noise: Gaussian, with the standard deviation of Khoshelham & Elberink 2012
//!    (`1.425e-3 z^2` m, [`AxialNoise::Quadratic`]) or of Nguyen, Izadi & Lovell 2012
//!    (with its incidence-angle term, [`AxialNoise::Nguyen2012`]);
//! 2. disparity quantisation: the Kinect v1 measures disparity in 1/8 px steps with a
//!    7.5 cm baseline and a 580 px IR focal length, so depth comes in steps of
//!    `z^2 / (8 f b)` (2.9 mm at 1 m, 11 mm at 2 m). Both published noise models were
//!    fitted to real, quantised depth, so the noise added before quantising is reduced
//!    by the quantisation's own variance (`step^2 / 12`) and the output's spread matches
//!    the published figure;
//! 3. range: readings outside `[min_depth_m, max_depth_m]` become 0;
//! 4. dropouts (0): at grazing incidence, near depth discontinuities, and in the
//!    projector's shadow (the IR projector sits a baseline to the camera's right, so
//!    background just left of a nearer object gets no pattern);
//! 5. rounding to whole millimetres (OpenNI's Z16 format).
//!
//! Colour is the seen triangle's colour, shaded a little by incidence, plus a few units of
//! per-pixel noise; the colour camera sees surfaces whose depth dropped out.

use rand::Rng;
use rand::rngs::SmallRng;
use rand_distr::{Distribution, StandardNormal};

use super::raster::Raster;
use super::scene::Rgb;

/// Standard deviation model of the axial (depth) noise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AxialNoise {
    /// No noise.
    Off,
    /// `sigma = coefficient * z^2` (Khoshelham & Elberink 2012: 1.425e-3 per metre).
    Quadratic {
        /// The coefficient, 1/m.
        coefficient_per_m: f64,
    },
    /// Nguyen, Izadi & Lovell 2012: `sigma = 0.0012 + 0.0019 (z - 0.4)^2
    /// + 0.0001 / sqrt(z) * theta^2 / (pi/2 - theta)^2` metres, with `theta` the angle of
    /// incidence (needs an `acos` per pixel, so it is a little slower).
    Nguyen2012,
}

impl AxialNoise {
    /// The standard deviation at depth `z_m` and incidence cosine `cos_incidence`, metres.
    pub fn sigma_m(&self, z_m: f64, cos_incidence: f64) -> f64 {
        match *self {
            AxialNoise::Off => 0.0,
            AxialNoise::Quadratic { coefficient_per_m } => coefficient_per_m * z_m * z_m,
            AxialNoise::Nguyen2012 => {
                let theta = cos_incidence.clamp(0.0, 1.0).acos();
                let grazing = (std::f64::consts::FRAC_PI_2 - theta).max(1e-3);
                0.0012
                    + 0.0019 * (z_m - 0.4) * (z_m - 0.4)
                    + 0.0001 / z_m.max(1e-3).sqrt() * theta * theta / (grazing * grazing)
            }
        }
    }
}

/// Disparity quantisation of a structured-light camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DisparityQuantisation {
    /// Projector-to-camera baseline, metres (Kinect v1: 0.075).
    pub baseline_m: f64,
    /// Focal length of the IR camera, pixels (Kinect v1: 580).
    pub focal_px: f64,
    /// Disparity steps per pixel (Kinect v1: 8).
    pub steps_per_px: f64,
}

impl DisparityQuantisation {
    /// The Kinect v1's: 0.075 m, 580 px, 1/8 px.
    pub fn kinect_v1() -> DisparityQuantisation {
        DisparityQuantisation {
            baseline_m: 0.075,
            focal_px: 580.0,
            steps_per_px: 8.0,
        }
    }

    /// `z_m` rounded to the nearest representable depth: `z = f b / (round(f b / z * s) / s)`.
    pub fn quantise(&self, z_m: f64) -> f64 {
        let fb = self.focal_px * self.baseline_m;
        let steps = (fb / z_m * self.steps_per_px).round();
        if steps > 0.0 {
            fb * self.steps_per_px / steps
        } else {
            f64::INFINITY
        }
    }

    /// The depth step at `z_m`, metres.
    pub fn step_m(&self, z_m: f64) -> f64 {
        z_m * z_m / (self.focal_px * self.baseline_m * self.steps_per_px)
    }
}

/// Dropouts at grazing incidence: none up to `start_rad`, then a probability rising
/// linearly in `cos(theta)` (within 2 % of linear in `theta` over 70 to 80 degrees) to
/// certainty at `full_rad`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GrazingDropout {
    /// Incidence angle where dropouts start, radians.
    pub start_rad: f64,
    /// Incidence angle beyond which every reading drops, radians.
    pub full_rad: f64,
}

/// Dropouts near depth discontinuities (the speckle pattern breaks up there).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EdgeDropout {
    /// A jump in true depth between neighbouring pixels larger than this is an edge, metres.
    pub threshold_m: f64,
    /// Pixels on each side of an edge that may drop (1 or more).
    pub width_px: u32,
    /// Probability that such a pixel drops.
    pub probability: f64,
}

/// The IR projector's shadow: surfaces the projector cannot light give no reading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProjectorShadow {
    /// Offset of the projector along the camera's +x axis, metres (Kinect v1: 0.075).
    pub baseline_m: f64,
}

/// How the colour image is made from the seen surfaces.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColourModel {
    /// Share of the colour that follows the incidence cosine (0: flat colour).
    pub shading: f32,
    /// Standard deviation of the per-channel noise, 8-bit units.
    pub noise_sigma: f32,
    /// Colour where no surface is seen.
    pub background: Rgb,
}

/// The depth and colour model of a simulated Kinect v1. See the module docs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KinectModel {
    /// Closest valid reading, metres (Kinect v1 default mode: 0.8).
    pub min_depth_m: f64,
    /// Farthest valid reading, metres (Kinect v1: 4.0).
    pub max_depth_m: f64,
    /// Axial noise.
    pub noise: AxialNoise,
    /// Disparity quantisation, if any.
    pub quantisation: Option<DisparityQuantisation>,
    /// Grazing-angle dropouts, if any.
    pub grazing: Option<GrazingDropout>,
    /// Depth-edge dropouts, if any.
    pub edges: Option<EdgeDropout>,
    /// Projector shadow, if any.
    pub shadow: Option<ProjectorShadow>,
    /// Colour image model.
    pub colour: ColourModel,
}

impl Default for KinectModel {
    fn default() -> Self {
        KinectModel::kinect_v1()
    }
}

/// Mask bit: near a depth edge.
const EDGE: u8 = 1;
/// Mask bit: edge neighbourhood being grown.
const GROWN: u8 = 2;
/// Mask bit: in the projector's shadow.
const SHADOW: u8 = 4;

impl KinectModel {
    /// The Kinect v1 as published: 0.8 to 4.0 m, `1.425e-3 z^2` noise, 1/8 px disparity,
    /// dropouts from 70 degrees (all beyond 78), at 4 cm depth edges (2 px, half of
    /// them) and in the projector's shadow; colour shaded by a quarter, noise 2 units.
    pub fn kinect_v1() -> KinectModel {
        KinectModel {
            min_depth_m: 0.8,
            max_depth_m: 4.0,
            noise: AxialNoise::Quadratic {
                coefficient_per_m: 1.425e-3,
            },
            quantisation: Some(DisparityQuantisation::kinect_v1()),
            grazing: Some(GrazingDropout {
                start_rad: 70f64.to_radians(),
                full_rad: 78f64.to_radians(),
            }),
            edges: Some(EdgeDropout {
                threshold_m: 0.04,
                width_px: 2,
                probability: 0.5,
            }),
            shadow: Some(ProjectorShadow { baseline_m: 0.075 }),
            colour: ColourModel {
                shading: 0.25,
                noise_sigma: 2.0,
                background: [20, 20, 20],
            },
        }
    }

    /// The same range and colour shading with no noise, quantisation, dropouts or shadow:
    /// ground-truth depth rounded to millimetres, for tests and references.
    pub fn ideal() -> KinectModel {
        KinectModel {
            noise: AxialNoise::Off,
            quantisation: None,
            grazing: None,
            edges: None,
            shadow: None,
            colour: ColourModel {
                noise_sigma: 0.0,
                ..KinectModel::kinect_v1().colour
            },
            ..KinectModel::kinect_v1()
        }
    }

    /// Turns a render into a frame's buffers: `depth_mm` (one value per pixel) and `rgb`
    /// (three bytes per pixel), both resized to the raster; `mask` is a reusable scratch
    /// buffer.
    pub fn apply(
        &self,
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
        self.build_mask(raster, fx_px, mask);
        let grazing = self.grazing.map(|g| {
            let (c0, c1) = (g.start_rad.cos(), g.full_rad.cos());
            (c0 as f32, 1.0 / (c0 - c1).max(1e-9) as f32)
        });
        let edge_p = self.edges.map_or(0.0, |e| e.probability);
        let sensor = Sensor::new(self);
        let colour = self.colour;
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
            let z_m = sensor.measure(self, f64::from(z), f64::from(cos), rng);
            if z_m >= self.min_depth_m && z_m <= self.max_depth_m {
                // In range, so positive and far below 65.535 m: `+ 0.5` then `as` rounds.
                *out_depth = (z_m * 1000.0 + 0.5) as u16;
            }
        }
    }

    /// Marks edge and shadow pixels in `mask`.
    fn build_mask(&self, raster: &Raster, fx_px: f64, mask: &mut Vec<u8>) {
        let (w, h) = (raster.width(), raster.height());
        mask.clear();
        mask.resize(w * h, 0);
        let depth = raster.depth_m();
        if let Some(edges) = self.edges.filter(|e| e.probability > 0.0) {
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
        if let Some(shadow) = self.shadow {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantisation_matches_the_kinect_steps() {
        let q = DisparityQuantisation::kinect_v1();
        // 1 m is 43.5 px of disparity: exactly 348 steps.
        assert!((q.quantise(1.0) - 1.0).abs() < 1e-12);
        assert!((q.step_m(1.0) - 1.0 / 348.0).abs() < 1e-12);
        let z = q.quantise(1.7);
        assert!((z - 1.7).abs() <= 0.5 * q.step_m(1.7) * 1.01);
        // Quantised values are fixed points.
        assert!((q.quantise(z) - z).abs() < 1e-12);
    }

    #[test]
    fn noise_models_give_the_published_sigmas() {
        let k = AxialNoise::Quadratic {
            coefficient_per_m: 1.425e-3,
        };
        assert!((k.sigma_m(2.0, 1.0) - 5.7e-3).abs() < 1e-12);
        let n = AxialNoise::Nguyen2012;
        // Head-on at 1 m: 1.2 mm + 1.9 mm * 0.36.
        assert!((n.sigma_m(1.0, 1.0) - (0.0012 + 0.0019 * 0.36)).abs() < 1e-9);
        // The angle term grows steeply towards grazing.
        assert!(n.sigma_m(1.0, 0.2) > 2.0 * n.sigma_m(1.0, 1.0));
        assert_eq!(AxialNoise::Off.sigma_m(3.0, 0.5), 0.0);
    }
}
