//! Generalized Procrustes alignment of shapes in full point correspondence (Zhang et al.
//! section III.B, eq. 1-2): every shape is rigidly aligned to the current mean, the mean is
//! recomputed, and this repeats until the mean stops moving.
//!
//! Rigid only (rotation and translation, no scaling): body size stays in the shapes, so it
//! becomes a mode of variation, as Zhang et al.'s first mode ("global changing of body
//! size"). The mean is re-anchored after every update onto the *anchor*, the plain average
//! of the shapes as given: GPA fixes shapes only up to one common rigid motion, and
//! anchoring keeps the model frame the frame the training shapes came in (for the shipped
//! model, the bed frame of the population: z up from the bed, y to the head, x to the
//! patient's left).

use nalgebra::{Isometry3, Point3};
use teleecho_geometry::{RigidFitError, fit_rigid_weighted};
use thiserror::Error;

/// When the alignment stops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProcrustesOptions {
    /// At most this many align-to-mean rounds.
    pub max_iterations: usize,
    /// Converged once the mean moves by less than this RMS distance in a round, metres.
    pub tolerance_m: f64,
}

impl Default for ProcrustesOptions {
    /// 100 rounds, 1 nm (a round that moves the mean by a nanometre changes nothing a
    /// fitted model could see; convergence typically takes a handful of rounds).
    fn default() -> Self {
        ProcrustesOptions {
            max_iterations: 100,
            tolerance_m: 1e-9,
        }
    }
}

/// Why the shapes could not be aligned.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ProcrustesError {
    /// Fewer than two shapes: there is nothing to align.
    #[error("Procrustes alignment needs at least 2 shapes ({0} given)")]
    TooFewShapes(usize),
    /// A shape has a different number of points than the first.
    #[error("shape {index} has {got} points, the first {expected}")]
    PointCount {
        /// The shape's position in the input.
        index: usize,
        /// Points of the first shape.
        expected: usize,
        /// Points of this shape.
        got: usize,
    },
    /// A shape has a point that is NaN or infinite.
    #[error("shape {0} has a non-finite point")]
    NonFinite(usize),
    /// A rigid fit failed (fewer than three points, or all points on one spot).
    #[error("rigid fit of shape {index} failed: {source}")]
    Fit {
        /// The shape (or `usize::MAX` for the mean onto the anchor).
        index: usize,
        /// The fit's error.
        #[source]
        source: RigidFitError,
    },
}

/// The aligned shapes, their transforms and how the alignment went.
#[derive(Debug, Clone, PartialEq)]
pub struct Procrustes {
    /// Each input shape moved into the model frame, in input order.
    pub aligned_m: Vec<Vec<Point3<f64>>>,
    /// `model_from_shape[i]` maps shape `i` as given into the model frame. Anything
    /// defined on a training body (its anatomical landmarks) maps with it.
    pub model_from_shape: Vec<Isometry3<f64>>,
    /// The mean of the aligned shapes (Zhang et al. eq. 2), model frame.
    pub mean_m: Vec<Point3<f64>>,
    /// Align-to-mean rounds run.
    pub iterations: usize,
    /// Whether the mean moved by less than the tolerance in the last round.
    pub converged: bool,
    /// RMS distance of the aligned points to their mean points, metres.
    pub residual_rms_m: f64,
}

/// Aligns `shapes` (each the same points in the same order) by generalized Procrustes
/// analysis (see the module documentation).
pub fn generalized_procrustes(
    shapes: &[Vec<Point3<f64>>],
    options: &ProcrustesOptions,
) -> Result<Procrustes, ProcrustesError> {
    let Some(first) = shapes.first() else {
        return Err(ProcrustesError::TooFewShapes(0));
    };
    if shapes.len() < 2 {
        return Err(ProcrustesError::TooFewShapes(shapes.len()));
    }
    let n = first.len();
    for (index, shape) in shapes.iter().enumerate() {
        if shape.len() != n {
            return Err(ProcrustesError::PointCount {
                index,
                expected: n,
                got: shape.len(),
            });
        }
        if !shape.iter().all(|p| p.coords.iter().all(|c| c.is_finite())) {
            return Err(ProcrustesError::NonFinite(index));
        }
    }
    let anchor = mean_of(shapes.iter().map(Vec::as_slice), n);
    let mut mean = anchor.clone();
    let mut transforms = vec![Isometry3::identity(); shapes.len()];
    let mut aligned: Vec<Vec<Point3<f64>>> = shapes.to_vec();
    let mut iterations = 0;
    let mut converged = false;
    while iterations < options.max_iterations {
        iterations += 1;
        for (index, shape) in shapes.iter().enumerate() {
            let fit = fit_rigid_weighted(shape, &mean, None)
                .map_err(|source| ProcrustesError::Fit { index, source })?;
            transforms[index] = fit.to_from_from;
            aligned[index] = shape.iter().map(|p| fit.to_from_from * p).collect();
        }
        let raw_mean = mean_of(aligned.iter().map(Vec::as_slice), n);
        // Re-anchor: the mean (and every shape with it) back onto the anchor's frame.
        let anchor_from_mean = fit_rigid_weighted(&raw_mean, &anchor, None)
            .map_err(|source| ProcrustesError::Fit {
                index: usize::MAX,
                source,
            })?
            .to_from_from;
        let new_mean: Vec<Point3<f64>> = raw_mean.iter().map(|p| anchor_from_mean * p).collect();
        for (t, shape) in transforms.iter_mut().zip(aligned.iter_mut()) {
            *t = anchor_from_mean * *t;
            for p in shape.iter_mut() {
                *p = anchor_from_mean * *p;
            }
        }
        let moved = rms_distance(&mean, &new_mean);
        mean = new_mean;
        if moved < options.tolerance_m {
            converged = true;
            break;
        }
    }
    let residual_sq: f64 = aligned
        .iter()
        .flat_map(|s| s.iter().zip(&mean).map(|(p, m)| (p - m).norm_squared()))
        .sum();
    let residual_rms_m = (residual_sq / (n * shapes.len()).max(1) as f64).sqrt();
    Ok(Procrustes {
        aligned_m: aligned,
        model_from_shape: transforms,
        mean_m: mean,
        iterations,
        converged,
        residual_rms_m,
    })
}

/// The point-wise mean of shapes of `n` points.
fn mean_of<'a>(shapes: impl Iterator<Item = &'a [Point3<f64>]>, n: usize) -> Vec<Point3<f64>> {
    let mut sum = vec![Point3::origin(); n];
    let mut count = 0usize;
    for shape in shapes {
        count += 1;
        for (s, p) in sum.iter_mut().zip(shape) {
            s.coords += p.coords;
        }
    }
    let k = count.max(1) as f64;
    sum.into_iter().map(|s| s / k).collect()
}

/// RMS distance between corresponding points.
fn rms_distance(a: &[Point3<f64>], b: &[Point3<f64>]) -> f64 {
    let sq: f64 = a.iter().zip(b).map(|(p, q)| (p - q).norm_squared()).sum();
    (sq / a.len().max(1) as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    /// A bumpy, non-symmetric blob of `n` points, scaled by `size`.
    fn blob(n: usize, size: f64, bump: f64) -> Vec<Point3<f64>> {
        (0..n)
            .map(|i| {
                let t = i as f64;
                Point3::new(
                    size * (0.3 * (t * 0.71).sin() + 0.05 * t / n as f64),
                    size * (0.5 * (t * 1.37).cos() + bump * (t * 0.2).sin()),
                    size * 0.2 * (t * 0.43).sin() * (t * 0.11).cos(),
                )
            })
            .collect()
    }

    fn motion(i: usize) -> Isometry3<f64> {
        let f = i as f64;
        Isometry3::new(
            Vector3::new(0.1 * f, -0.05 * f, 0.02 * f.sin()),
            Vector3::new(0.3 * (f * 0.9).sin(), -0.2 * f.cos(), 0.5 * (f * 0.4).sin()),
        )
    }

    #[test]
    fn recovers_known_rigid_motions_of_one_shape() {
        let base = blob(200, 1.0, 0.1);
        let shapes: Vec<_> = (0..6)
            .map(|i| base.iter().map(|p| motion(i) * p).collect())
            .collect();
        let gpa = generalized_procrustes(&shapes, &ProcrustesOptions::default()).unwrap();
        assert!(gpa.converged);
        assert!(gpa.residual_rms_m < 1e-9, "{}", gpa.residual_rms_m);
        // Every shape's recovered transform undoes its motion up to one common transform.
        let common = gpa.model_from_shape[0] * motion(0);
        for (i, t) in gpa.model_from_shape.iter().enumerate() {
            let err = ((t * motion(i)).to_homogeneous() - common.to_homogeneous())
                .abs()
                .max();
            assert!(err < 1e-9, "shape {i}: {err}");
        }
        for shape in &gpa.aligned_m {
            assert!(rms_distance(shape, &gpa.mean_m) < 1e-9);
        }
    }

    #[test]
    fn aligned_shapes_do_not_depend_on_their_input_poses_and_keep_size() {
        // Different shapes (two sizes, different bumps), once as given, once moved.
        let shapes: Vec<_> = (0..5)
            .map(|i| blob(150, 1.0 + 0.1 * i as f64, 0.05 * i as f64))
            .collect();
        let moved: Vec<_> = shapes
            .iter()
            .enumerate()
            .map(|(i, s)| s.iter().map(|p| motion(i + 1) * p).collect())
            .collect();
        let opts = ProcrustesOptions::default();
        let a = generalized_procrustes(&shapes, &opts).unwrap();
        let b = generalized_procrustes(&moved, &opts).unwrap();
        assert!(a.converged && b.converged);
        assert!((a.residual_rms_m - b.residual_rms_m).abs() < 1e-9);
        assert!(
            a.residual_rms_m > 1e-3,
            "the shapes differ: {}",
            a.residual_rms_m
        );
        // The results agree up to one rigid motion.
        let fit = fit_rigid_weighted(&b.mean_m, &a.mean_m, None).unwrap();
        for (sa, sb) in a.aligned_m.iter().zip(&b.aligned_m) {
            let sb: Vec<_> = sb.iter().map(|p| fit.to_from_from * p).collect();
            assert!(rms_distance(sa, &sb) < 1e-8);
        }
        // No scaling: each aligned shape keeps its spread about its centroid.
        for (given, aligned) in shapes.iter().zip(&a.aligned_m) {
            let spread = |s: &[Point3<f64>]| {
                let centroid =
                    s.iter().fold(Vector3::zeros(), |acc, p| acc + p.coords) / s.len() as f64;
                s.iter()
                    .map(|p| (p.coords - centroid).norm_squared())
                    .sum::<f64>()
            };
            assert!((spread(given) - spread(aligned)).abs() < 1e-9);
        }
    }

    #[test]
    fn mean_stays_in_the_frame_of_the_given_shapes() {
        // Unmoved shapes that differ only slightly: the mean is close to their average.
        let shapes: Vec<_> = (0..4).map(|i| blob(100, 1.0, 0.02 * i as f64)).collect();
        let gpa = generalized_procrustes(&shapes, &ProcrustesOptions::default()).unwrap();
        let average = mean_of(shapes.iter().map(Vec::as_slice), 100);
        assert!(rms_distance(&gpa.mean_m, &average) < 1e-2);
        // Anchored: the best rigid motion from the mean onto the average is the identity.
        let fit = fit_rigid_weighted(&gpa.mean_m, &average, None).unwrap();
        let err = (fit.to_from_from.to_homogeneous() - nalgebra::Matrix4::identity())
            .abs()
            .max();
        assert!(err < 1e-8, "{err}");
    }

    #[test]
    fn refuses_bad_input() {
        let opts = ProcrustesOptions::default();
        let s = blob(10, 1.0, 0.0);
        assert_eq!(
            generalized_procrustes(std::slice::from_ref(&s), &opts),
            Err(ProcrustesError::TooFewShapes(1))
        );
        let short = blob(9, 1.0, 0.0);
        assert!(matches!(
            generalized_procrustes(&[s.clone(), short], &opts),
            Err(ProcrustesError::PointCount { index: 1, .. })
        ));
        let mut nan = s.clone();
        nan[3].y = f64::NAN;
        assert_eq!(
            generalized_procrustes(&[s, nan], &opts),
            Err(ProcrustesError::NonFinite(1))
        );
    }
}
