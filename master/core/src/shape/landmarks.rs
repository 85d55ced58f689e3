//! Landmarks on the torso model: exam targets frozen as a triangle of *original*
//! MakeHuman vertex indices plus barycentric coordinates.
//!
//! Because a landmark names original vertices (indices into MakeHuman's `base.obj`, which
//! every synthesised body shares), the same definition evaluates on any shape of the
//! model's topology (the mean, a fitted model: [`ModelLandmark::position_on_model`]) and on
//! any full MakeHuman-topology mesh, such as the simulator's true body
//! ([`ModelLandmark::position_on_original_mesh`]): the ground truth for target errors.
//! How the targets are placed is in [`super::targets`].

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// The exam protocol a landmark belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Protocol {
    /// Focused assessment with sonography for trauma (FAST); the console opens on it.
    #[default]
    Fast,
    /// Lung ultrasound, the BLUE protocol's points.
    Lung,
    /// Focused cardiac ultrasound windows.
    Cardiac,
}

impl Protocol {
    /// The protocol's name as the command line spells it (`fast`, `lung`, `cardiac`).
    pub fn as_str(self) -> &'static str {
        match self {
            Protocol::Fast => "fast",
            Protocol::Lung => "lung",
            Protocol::Cardiac => "cardiac",
        }
    }

    /// The code stored in the model file.
    pub(crate) fn code(self) -> u8 {
        match self {
            Protocol::Fast => 0,
            Protocol::Lung => 1,
            Protocol::Cardiac => 2,
        }
    }

    /// The protocol for a stored code.
    pub(crate) fn from_code(code: u8) -> Option<Protocol> {
        match code {
            0 => Some(Protocol::Fast),
            1 => Some(Protocol::Lung),
            2 => Some(Protocol::Cardiac),
            _ => None,
        }
    }
}

/// A probe orientation prior: mean and standard deviation of the probe's roll, pitch and
/// yaw when a sonographer obtains a view (Hao et al. Table 1, 14 volunteers), radians.
///
/// Hao et al.'s convention: the angles are Euler angles in the order X, Y, Z (roll about
/// the probe's x axis, then pitch about y, then yaw about z) of the probe's final pose
/// relative to its *reference pose*, the pose with the probe's x, y and z axes
/// perpendicular to the body planes Hao et al. call L, A and I (their Fig. 1b). TeleEcho
/// reads the reference pose as: probe z along the inward normal (into the patient, bed −z
/// on a supine body), x towards the patient's left (bed +x), y = z × x towards the feet
/// (bed −y); so `reference_from_probe = Rx(roll) Ry(pitch) Rz(yaw)`. The paper does not
/// define the planes further: treat the reading as an assumption (docs/shape-model.md).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OrientationPrior {
    /// Mean roll (about the probe's x axis), radians.
    pub roll_mean_rad: f64,
    /// Standard deviation of the roll, radians.
    pub roll_sd_rad: f64,
    /// Mean pitch (about the probe's y axis), radians.
    pub pitch_mean_rad: f64,
    /// Standard deviation of the pitch, radians.
    pub pitch_sd_rad: f64,
    /// Mean yaw (about the probe's z axis), radians.
    pub yaw_mean_rad: f64,
    /// Standard deviation of the yaw, radians.
    pub yaw_sd_rad: f64,
}

impl OrientationPrior {
    /// The six values in stored order: roll, pitch, yaw means then their deviations.
    pub(crate) fn to_array(self) -> [f64; 6] {
        [
            self.roll_mean_rad,
            self.pitch_mean_rad,
            self.yaw_mean_rad,
            self.roll_sd_rad,
            self.pitch_sd_rad,
            self.yaw_sd_rad,
        ]
    }

    /// The prior from the stored order of [`OrientationPrior::to_array`].
    pub(crate) fn from_array(a: [f64; 6]) -> OrientationPrior {
        OrientationPrior {
            roll_mean_rad: a[0],
            pitch_mean_rad: a[1],
            yaw_mean_rad: a[2],
            roll_sd_rad: a[3],
            pitch_sd_rad: a[4],
            yaw_sd_rad: a[5],
        }
    }
}

/// Why a landmark could not be evaluated.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LandmarkError {
    /// The landmark names an original vertex the model does not have.
    #[error("original vertex {0} is not a point of the model")]
    NotInModel(u32),
    /// The landmark names an original vertex beyond the end of the mesh given.
    #[error("original vertex {original} is beyond the mesh's {vertices} vertices")]
    OutOfRange {
        /// The original index.
        original: u32,
        /// Vertices of the mesh.
        vertices: usize,
    },
    /// The shape given has a different number of points than the model's index list.
    #[error("shape has {got} points, the model's index list {expected}")]
    PointCount {
        /// Entries of the model's original-index list.
        expected: usize,
        /// Points given.
        got: usize,
    },
    /// The evaluated point is not finite (the shape has non-finite points).
    #[error("landmark `{0}` evaluates to a non-finite point")]
    NonFinite(String),
    /// Placing a target: its ray met no surface of the mean mesh.
    #[error("target `{0}`: its ray meets no surface of the mean mesh")]
    NoSurface(&'static str),
    /// Placing targets: the anatomical landmarks given are degenerate (not finite, or the
    /// notch not above the xiphoid, the xiphoid above the navel, the navel above the pubis).
    #[error("anatomical landmarks are degenerate: {0}")]
    Anatomy(&'static str),
}

/// A landmark on the model (see the module documentation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelLandmark {
    /// Its name, e.g. `fast_ruq` (snake case, unique in a model).
    pub name: String,
    /// The protocol it belongs to.
    pub protocol: Protocol,
    /// The triangle it lies on, as original MakeHuman vertex indices.
    pub triangle_original: [u32; 3],
    /// Barycentric coordinates on that triangle (non-negative, summing to 1).
    pub barycentric: [f64; 3],
    /// The probe orientation prior (cardiac windows, Hao et al.).
    pub orientation_prior: Option<OrientationPrior>,
}

/// A landmark resolved onto one model's point numbering, for repeated evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResolvedLandmark {
    /// The triangle as indices into the model's points.
    pub triangle: [usize; 3],
    /// Barycentric coordinates on it.
    pub barycentric: [f64; 3],
}

impl ResolvedLandmark {
    /// The landmark's point on a shape of the model's topology (same frame as the shape);
    /// `None` if the shape is too short or the point is not finite.
    pub fn position(&self, points_m: &[Point3<f64>]) -> Option<Point3<f64>> {
        barycentric_point(
            [
                *points_m.get(self.triangle[0])?,
                *points_m.get(self.triangle[1])?,
                *points_m.get(self.triangle[2])?,
            ],
            self.barycentric,
        )
    }

    /// The unit outward normal of the landmark's triangle on a shape (counter-clockwise
    /// triangles seen from outside); `None` for a degenerate triangle or short shape.
    pub fn triangle_normal(&self, points_m: &[Point3<f64>]) -> Option<Vector3<f64>> {
        let a = points_m.get(self.triangle[0])?;
        let b = points_m.get(self.triangle[1])?;
        let c = points_m.get(self.triangle[2])?;
        (b - a).cross(&(c - a)).try_normalize(1e-15)
    }
}

impl ModelLandmark {
    /// The landmark on a model whose points have the original indices `original_index`
    /// (as stored in the model file).
    pub fn resolve(&self, original_index: &[u32]) -> Result<ResolvedLandmark, LandmarkError> {
        let mut triangle = [0usize; 3];
        for (slot, &o) in triangle.iter_mut().zip(&self.triangle_original) {
            *slot = original_index
                .iter()
                .position(|&x| x == o)
                .ok_or(LandmarkError::NotInModel(o))?;
        }
        Ok(ResolvedLandmark {
            triangle,
            barycentric: self.barycentric,
        })
    }

    /// The landmark's point on a shape of the model's topology (`points_m[i]` is the point
    /// with original index `original_index[i]`): the mean, a synthesised or fitted shape.
    pub fn position_on_model(
        &self,
        original_index: &[u32],
        points_m: &[Point3<f64>],
    ) -> Result<Point3<f64>, LandmarkError> {
        if points_m.len() != original_index.len() {
            return Err(LandmarkError::PointCount {
                expected: original_index.len(),
                got: points_m.len(),
            });
        }
        self.resolve(original_index)?
            .position(points_m)
            .ok_or_else(|| LandmarkError::NonFinite(self.name.clone()))
    }

    /// The landmark's point on a full MakeHuman-topology mesh whose vertex `i` has original
    /// index `i` (a body from `teleecho_body::synthesize`, posed or not).
    pub fn position_on_original_mesh(
        &self,
        vertices_m: &[Point3<f64>],
    ) -> Result<Point3<f64>, LandmarkError> {
        let mut corners = [Point3::origin(); 3];
        for (c, &o) in corners.iter_mut().zip(&self.triangle_original) {
            *c = *vertices_m
                .get(o as usize)
                .ok_or(LandmarkError::OutOfRange {
                    original: o,
                    vertices: vertices_m.len(),
                })?;
        }
        barycentric_point(corners, self.barycentric)
            .ok_or_else(|| LandmarkError::NonFinite(self.name.clone()))
    }
}

/// `sum w_i p_i`, or `None` if it is not finite.
fn barycentric_point(corners: [Point3<f64>; 3], w: [f64; 3]) -> Option<Point3<f64>> {
    let p = Point3::from(
        corners[0].coords * w[0] + corners[1].coords * w[1] + corners[2].coords * w[2],
    );
    p.coords.iter().all(|c| c.is_finite()).then_some(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn landmark() -> ModelLandmark {
        ModelLandmark {
            name: "t".into(),
            protocol: Protocol::Fast,
            triangle_original: [10, 20, 30],
            barycentric: [0.2, 0.3, 0.5],
            orientation_prior: None,
        }
    }

    #[test]
    fn evaluates_the_same_point_on_model_and_original_numbering() {
        let original_index = [5u32, 30, 10, 20];
        let model_points = [
            Point3::new(9.0, 9.0, 9.0),
            Point3::new(0.0, 0.0, 1.0),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(0.0, 1.0, 0.0),
        ];
        let mut full = vec![Point3::new(7.0, 7.0, 7.0); 40];
        full[10] = model_points[2];
        full[20] = model_points[3];
        full[30] = model_points[1];
        let l = landmark();
        let a = l.position_on_model(&original_index, &model_points).unwrap();
        let b = l.position_on_original_mesh(&full).unwrap();
        assert_eq!(a, b);
        assert!((a - Point3::new(0.2, 0.3, 0.5)).norm() < 1e-15);
        let n = l
            .resolve(&original_index)
            .unwrap()
            .triangle_normal(&model_points)
            .unwrap();
        assert!((n.norm() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn refuses_missing_vertices_and_non_finite_points() {
        let l = landmark();
        assert_eq!(
            l.position_on_model(&[10, 20], &[Point3::origin(); 2]),
            Err(LandmarkError::NotInModel(30))
        );
        assert_eq!(
            l.position_on_model(&[10, 20, 30], &[Point3::origin(); 2]),
            Err(LandmarkError::PointCount {
                expected: 3,
                got: 2
            })
        );
        assert!(matches!(
            l.position_on_original_mesh(&[Point3::origin(); 25]),
            Err(LandmarkError::OutOfRange { original: 30, .. })
        ));
        let mut full = vec![Point3::origin(); 31];
        full[20].x = f64::NAN;
        assert!(matches!(
            l.position_on_original_mesh(&full),
            Err(LandmarkError::NonFinite(_))
        ));
    }
}
