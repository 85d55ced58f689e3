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
//!
//! The per-pixel pass itself ([`KinectModel::apply`]) is in [`super::kinect_pass`].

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
