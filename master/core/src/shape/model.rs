//! The statistical shape model of the torso (Zhang et al. section III.B): a mean shape, the
//! principal modes of variation of a training population in full point correspondence,
//! and their variances. Synthesis is `y = x_mean + P l` (eq. 5), projection
//! `l = P^T (y - x_mean)` (eq. 6), and a plausible shape keeps each `|l_i| <= c sqrt(b_i)`.
//!
//! Frame and units: the *model frame* is the frame the training shapes were aligned into
//! (for the shipped model, the bed frame of an average body: z up from the bed, y towards
//! the head, x to the patient's left), metres. Shape vectors interleave coordinates,
//! `[x_1, y_1, z_1, x_2, ...]`: the same vector as Zhang et al.'s eq. 1 up to a fixed
//! permutation, which changes neither the PCA nor any distance.

use nalgebra::{DMatrix, DVector, Point3};
use thiserror::Error;

/// Why a model or a shape does not fit together.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ShapeError {
    /// A shape has a different number of points than the model.
    #[error("shape has {got} points, the model {expected}")]
    PointCount {
        /// The model's points.
        expected: usize,
        /// The shape's points.
        got: usize,
    },
    /// A parameter vector has a different length than the model has modes.
    #[error("{got} shape parameters given, the model has {expected} modes")]
    ModeCount {
        /// The model's modes.
        expected: usize,
        /// Parameters given.
        got: usize,
    },
    /// The model's parts disagree in size, or a value is not finite.
    #[error("inconsistent shape model: {0}")]
    Inconsistent(&'static str),
}

/// A torso shape model: mean, modes, variances and the mesh connectivity they share.
#[derive(Debug, Clone, PartialEq)]
pub struct ShapeModel {
    /// The mean shape, model frame, metres.
    pub mean_m: Vec<Point3<f64>>,
    /// `P`: one column per mode, `3 n` rows (interleaved xyz), orthonormal columns,
    /// ordered by decreasing variance.
    pub modes: DMatrix<f64>,
    /// `b_i`: the variance of the training shapes along each mode, m², decreasing.
    pub variances_m2: Vec<f64>,
    /// The training population's total variance `V_T` (all modes, kept or not), m².
    pub total_variance_m2: f64,
    /// Triangles over the points, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
}

impl ShapeModel {
    /// Checks the parts agree in size, the values are finite and the variances are
    /// non-negative and decreasing.
    pub fn validate(&self) -> Result<(), ShapeError> {
        let n = self.mean_m.len();
        if self.modes.nrows() != 3 * n {
            return Err(ShapeError::Inconsistent("modes have the wrong row count"));
        }
        if self.modes.ncols() != self.variances_m2.len() {
            return Err(ShapeError::Inconsistent("one variance per mode"));
        }
        if !self
            .mean_m
            .iter()
            .all(|p| p.coords.iter().all(|c| c.is_finite()))
            || !self.modes.iter().all(|c| c.is_finite())
        {
            return Err(ShapeError::Inconsistent("non-finite value"));
        }
        if !self.variances_m2.iter().all(|b| b.is_finite() && *b >= 0.0)
            || self.variances_m2.windows(2).any(|w| w[1] > w[0])
            || !(self.total_variance_m2.is_finite()
                && self.total_variance_m2 >= self.variances_m2.iter().sum::<f64>() * (1.0 - 1e-9))
        {
            return Err(ShapeError::Inconsistent(
                "variances must be non-negative and decreasing",
            ));
        }
        if self.triangles.iter().flatten().any(|&i| i as usize >= n) {
            return Err(ShapeError::Inconsistent("triangle index out of range"));
        }
        Ok(())
    }

    /// Number of points per shape.
    pub fn n_points(&self) -> usize {
        self.mean_m.len()
    }

    /// Number of modes kept.
    pub fn n_modes(&self) -> usize {
        self.variances_m2.len()
    }

    /// Share of the training population's total variance the kept modes explain.
    pub fn explained_share(&self) -> f64 {
        if self.total_variance_m2 > 0.0 {
            self.variances_m2.iter().sum::<f64>() / self.total_variance_m2
        } else {
            1.0
        }
    }

    /// `y = x_mean + P l` (Zhang et al. eq. 5), model frame.
    pub fn synthesize(&self, params: &[f64]) -> Result<Vec<Point3<f64>>, ShapeError> {
        if params.len() != self.n_modes() {
            return Err(ShapeError::ModeCount {
                expected: self.n_modes(),
                got: params.len(),
            });
        }
        let offsets = &self.modes * DVector::from_column_slice(params);
        Ok(self
            .mean_m
            .iter()
            .enumerate()
            .map(|(i, p)| {
                Point3::new(
                    p.x + offsets[3 * i],
                    p.y + offsets[3 * i + 1],
                    p.z + offsets[3 * i + 2],
                )
            })
            .collect())
    }

    /// `l = P^T (y - x_mean)` (Zhang et al. eq. 6) for a shape already in the model frame.
    pub fn project(&self, shape_m: &[Point3<f64>]) -> Result<Vec<f64>, ShapeError> {
        if shape_m.len() != self.n_points() {
            return Err(ShapeError::PointCount {
                expected: self.n_points(),
                got: shape_m.len(),
            });
        }
        let mut residual = DVector::zeros(3 * shape_m.len());
        for (i, (y, x)) in shape_m.iter().zip(&self.mean_m).enumerate() {
            let d = y - x;
            residual[3 * i] = d.x;
            residual[3 * i + 1] = d.y;
            residual[3 * i + 2] = d.z;
        }
        Ok(self.modes.tr_mul(&residual).iter().copied().collect())
    }

    /// Clamps each parameter to `+/- limit_sd sqrt(b_i)` (Zhang et al. use 3); returns how
    /// many were clamped.
    pub fn clamp(&self, params: &mut [f64], limit_sd: f64) -> usize {
        let mut clamped = 0;
        for (l, b) in params.iter_mut().zip(&self.variances_m2) {
            let bound = limit_sd * b.sqrt();
            if l.abs() > bound {
                *l = l.clamp(-bound, bound);
                clamped += 1;
            }
        }
        clamped
    }
}
