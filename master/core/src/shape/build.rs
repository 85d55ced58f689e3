//! Building a [`ShapeModel`] from training shapes in full correspondence (Zhang et al.
//! section III.B): generalized Procrustes alignment (eq. 1-2), PCA of the aligned shapes
//! (eq. 3), and the modes that explain a chosen share of the variance (eq. 4).
//!
//! PCA uses the Gram-matrix trick: with `k` shapes of `3n` coordinates (`k << 3n`), the
//! eigenvectors of the `k x k` matrix `G = X^T X` of the centred shapes `X` give those of
//! the `3n x 3n` covariance `X X^T / (k - 1)`: `u_i = X v_i / sqrt(lambda_i)` with
//! variance `b_i = lambda_i / (k - 1)`. At most `k - 1` modes have non-zero variance.

use nalgebra::{DMatrix, Isometry3, Point3, SymmetricEigen};
use thiserror::Error;

use super::model::{ShapeError, ShapeModel};
use super::procrustes::{ProcrustesError, ProcrustesOptions, generalized_procrustes};

/// The share of the variance the shipped model's modes explain: 98 % (14 modes on the
/// shipped population). Zhang et al. keep 95 % (`f_v`; 9 modes here). Chosen on ten
/// validation bodies kept apart from the ten the accuracy is reported on: the exam targets'
/// mean error was 6.5 / 5.6 / 7.7 mm at 95 / 98 / 99 %, and 6.6 / 5.8 / 6.4 mm on the
/// reported bodies (docs/benchmarks.md, "How many modes"). Fewer modes cannot represent
/// the bodies (the model's own floor halves from 95 to 99 %); more are poorly determined
/// by the front the cameras see.
pub const DEFAULT_VARIANCE_SHARE: f64 = 0.98;

/// How to build a model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BuildOptions {
    /// Keep the fewest modes whose variances add up to at least this share of the total
    /// (Zhang et al.'s `f_v`, 0.95 there), in `(0, 1]`.
    pub variance_share: f64,
    /// The Procrustes alignment's stopping rule.
    pub procrustes: ProcrustesOptions,
}

impl Default for BuildOptions {
    /// [`DEFAULT_VARIANCE_SHARE`] of the variance, default Procrustes options.
    fn default() -> Self {
        BuildOptions {
            variance_share: DEFAULT_VARIANCE_SHARE,
            procrustes: ProcrustesOptions::default(),
        }
    }
}

/// A step of a build, reported as it happens (for a progress bar).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BuildProgress {
    /// The Procrustes alignment finished.
    Aligned {
        /// Rounds it took.
        iterations: usize,
        /// RMS distance of the aligned points to the mean, metres.
        residual_rms_m: f64,
    },
    /// The Gram matrix is being filled: `done` of `total` rows.
    Gram {
        /// Rows done.
        done: usize,
        /// Rows in all (the number of shapes).
        total: usize,
    },
    /// The eigen-decomposition finished and the modes are formed.
    Decomposed {
        /// Modes kept.
        modes_kept: usize,
    },
}

/// Why a model could not be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum BuildError {
    /// The variance share is not in `(0, 1]`.
    #[error("variance share {0} is not in (0, 1]")]
    VarianceShare(f64),
    /// A triangle names a point the shapes do not have.
    #[error("triangle {index} names point {point}, the shapes have {points}")]
    TriangleIndex {
        /// The triangle's position.
        index: usize,
        /// The point it names.
        point: u32,
        /// Points per shape.
        points: usize,
    },
    /// The shapes are all the same after alignment: there is no variation to model.
    #[error("the training shapes do not vary after alignment")]
    NoVariation,
    /// The Procrustes alignment failed.
    #[error("Procrustes alignment failed: {0}")]
    Procrustes(#[from] ProcrustesError),
    /// The model came out inconsistent (a numerical failure).
    #[error("the built model is inconsistent: {0}")]
    Model(#[from] ShapeError),
}

/// What a build did, besides the model.
#[derive(Debug, Clone, PartialEq)]
pub struct BuildReport {
    /// Training shapes used.
    pub shapes: usize,
    /// Modes kept for the variance share.
    pub modes_kept: usize,
    /// The share of the total variance each mode explains, `b_i / V_T`, for every mode
    /// with non-zero variance (kept or not), decreasing: Zhang et al.'s Table I.
    pub explained_share_per_mode: Vec<f64>,
    /// Procrustes rounds.
    pub gpa_iterations: usize,
    /// Whether the alignment converged within its round limit.
    pub gpa_converged: bool,
    /// RMS distance of the aligned training points to the mean, metres.
    pub gpa_residual_rms_m: f64,
    /// `model_from_shape[i]` maps training shape `i` as given into the model frame, so
    /// anything measured on a training body (landmarks) can be averaged in the model frame.
    pub model_from_shape: Vec<Isometry3<f64>>,
}

/// A model and its build report.
#[derive(Debug, Clone, PartialEq)]
pub struct BuiltModel {
    /// The shape model.
    pub model: ShapeModel,
    /// How it was built.
    pub report: BuildReport,
}

/// Builds a shape model from `shapes` (each the same `n` points in the same order) sharing
/// `triangles`: align, PCA, keep the modes for `options.variance_share` (see the module
/// documentation). `progress` hears of each step.
pub fn build_model(
    shapes: &[Vec<Point3<f64>>],
    triangles: &[[u32; 3]],
    options: &BuildOptions,
    progress: &mut dyn FnMut(BuildProgress),
) -> Result<BuiltModel, BuildError> {
    let share = options.variance_share;
    if !(share > 0.0 && share <= 1.0) {
        return Err(BuildError::VarianceShare(share));
    }
    let gpa = generalized_procrustes(shapes, &options.procrustes)?;
    progress(BuildProgress::Aligned {
        iterations: gpa.iterations,
        residual_rms_m: gpa.residual_rms_m,
    });
    let n = gpa.mean_m.len();
    for (index, t) in triangles.iter().enumerate() {
        if let Some(&point) = t.iter().find(|&&i| i as usize >= n) {
            return Err(BuildError::TriangleIndex {
                index,
                point,
                points: n,
            });
        }
    }
    let k = gpa.aligned_m.len();
    // Centred shapes, one column each (interleaved xyz).
    let mut centred = DMatrix::<f64>::zeros(3 * n, k);
    for (j, shape) in gpa.aligned_m.iter().enumerate() {
        let mut column = centred.column_mut(j);
        for (i, (p, m)) in shape.iter().zip(&gpa.mean_m).enumerate() {
            let d = p - m;
            column[3 * i] = d.x;
            column[3 * i + 1] = d.y;
            column[3 * i + 2] = d.z;
        }
    }
    let mut gram = DMatrix::<f64>::zeros(k, k);
    for a in 0..k {
        for b in a..k {
            let g = centred.column(a).dot(&centred.column(b));
            gram[(a, b)] = g;
            gram[(b, a)] = g;
        }
        progress(BuildProgress::Gram {
            done: a + 1,
            total: k,
        });
    }
    let dof = (k - 1) as f64;
    let total_variance_m2 = gram.trace() / dof;
    // Below a nanometre of RMS variation per point there is nothing but round-off.
    if !(total_variance_m2 > n as f64 * 1e-18 && total_variance_m2.is_finite()) {
        return Err(BuildError::NoVariation);
    }
    let eigen = SymmetricEigen::new(gram);
    let mut order: Vec<usize> = (0..k).collect();
    order.sort_by(|&a, &b| eigen.eigenvalues[b].total_cmp(&eigen.eigenvalues[a]));
    // Modes with variance above round-off (the centring removes one dimension).
    let largest = eigen.eigenvalues[order[0]];
    let significant: Vec<usize> = order
        .into_iter()
        .filter(|&i| eigen.eigenvalues[i] > largest * 1e-12)
        .collect();
    let explained: Vec<f64> = significant
        .iter()
        .map(|&i| eigen.eigenvalues[i] / dof / total_variance_m2)
        .collect();
    let mut cumulative = 0.0;
    let mut modes_kept = explained.len();
    for (t, e) in explained.iter().enumerate() {
        cumulative += e;
        if cumulative >= share * (1.0 - 1e-12) {
            modes_kept = t + 1;
            break;
        }
    }
    let mut modes = DMatrix::<f64>::zeros(3 * n, modes_kept);
    let mut variances_m2 = Vec::with_capacity(modes_kept);
    for (t, &i) in significant.iter().take(modes_kept).enumerate() {
        let lambda = eigen.eigenvalues[i];
        let mut u = &centred * eigen.eigenvectors.column(i);
        // Re-normalise (round-off) and fix the sign: the largest component positive.
        let norm = u.norm();
        u /= norm;
        let imax = u.iamax();
        if u[imax] < 0.0 {
            u = -u;
        }
        modes.set_column(t, &u);
        variances_m2.push(lambda / dof);
    }
    progress(BuildProgress::Decomposed { modes_kept });
    let model = ShapeModel {
        mean_m: gpa.mean_m,
        modes,
        variances_m2,
        total_variance_m2,
        triangles: triangles.to_vec(),
    };
    model.validate()?;
    Ok(BuiltModel {
        model,
        report: BuildReport {
            shapes: k,
            modes_kept,
            explained_share_per_mode: explained,
            gpa_iterations: gpa.iterations,
            gpa_converged: gpa.converged,
            gpa_residual_rms_m: gpa.residual_rms_m,
            model_from_shape: gpa.model_from_shape,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Isometry3, Vector3};

    /// Shapes from a known 3-parameter family (size, a bump, a twist) plus small noise,
    /// each moved rigidly.
    fn family(k: usize) -> Vec<Vec<Point3<f64>>> {
        (0..k)
            .map(|j| {
                let f = j as f64;
                let size = 1.0 + 0.2 * (f * 1.3).sin();
                let bump = 0.1 * (f * 0.7).cos();
                let twist = 0.05 * (f * 2.1).sin();
                let motion = Isometry3::new(
                    Vector3::new(0.01 * f, 0.0, -0.02 * f),
                    Vector3::new(0.0, 0.1 * (f * 0.3).sin(), 0.05 * f.cos()),
                );
                (0..120)
                    .map(|i| {
                        let t = i as f64;
                        let noise = 1e-4 * ((t * 12.9898 + f * 78.233).sin() * 43_758.545).fract();
                        let p = Point3::new(
                            size * (t * 0.31).sin() + twist * (t * 0.05),
                            size * (t * 0.17).cos() + bump * (t * 0.4).sin(),
                            0.3 * size * (t * 0.23).sin() + noise,
                        );
                        motion * p
                    })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn modes_are_orthonormal_and_ordered() {
        let shapes = family(20);
        let mut steps = Vec::new();
        let built = build_model(&shapes, &[], &BuildOptions::default(), &mut |p| {
            steps.push(p)
        })
        .unwrap();
        let m = &built.model;
        let gram = m.modes.tr_mul(&m.modes);
        let err = (gram - DMatrix::identity(m.n_modes(), m.n_modes()))
            .abs()
            .max();
        assert!(err < 1e-10, "{err}");
        assert!(m.variances_m2.windows(2).all(|w| w[0] >= w[1]));
        assert!(m.explained_share() >= 0.95);
        // Three generating parameters: three modes explain nearly all, noise the rest.
        assert!(m.n_modes() <= 4, "{} modes", m.n_modes());
        assert!(built.report.explained_share_per_mode.len() <= 19);
        assert!(matches!(steps.first(), Some(BuildProgress::Aligned { .. })));
        assert!(matches!(
            steps.last(),
            Some(BuildProgress::Decomposed { .. })
        ));
        let shares: f64 = built.report.explained_share_per_mode.iter().sum();
        assert!((shares - 1.0).abs() < 1e-9, "{shares}");
    }

    #[test]
    fn a_training_shape_is_reproduced_within_the_dropped_variance() {
        let shapes = family(20);
        for share in [0.9, 0.99, 1.0] {
            let options = BuildOptions {
                variance_share: share,
                ..BuildOptions::default()
            };
            let built = build_model(&shapes, &[], &options, &mut |_| {}).unwrap();
            let m = &built.model;
            let dropped_m2 = m.total_variance_m2 - m.variances_m2.iter().sum::<f64>();
            // Sum over the training set of squared residuals equals (k-1) * dropped.
            let mut total_sq = 0.0;
            for (j, shape) in shapes.iter().enumerate() {
                let t = built.report.model_from_shape[j];
                let in_model: Vec<_> = shape.iter().map(|p| t * p).collect();
                let l = m.project(&in_model).unwrap();
                let y = m.synthesize(&l).unwrap();
                total_sq += in_model
                    .iter()
                    .zip(&y)
                    .map(|(a, b)| (a - b).norm_squared())
                    .sum::<f64>();
            }
            let expected = dropped_m2 * (shapes.len() - 1) as f64;
            assert!(
                (total_sq - expected).abs() <= 1e-9 + 1e-6 * expected,
                "share {share}: {total_sq} vs {expected}"
            );
            if share == 1.0 {
                assert!(total_sq < 1e-18, "all modes reproduce exactly: {total_sq}");
            }
        }
    }

    #[test]
    fn refuses_bad_options_and_input() {
        let shapes = family(5);
        let bad = BuildOptions {
            variance_share: 0.0,
            ..BuildOptions::default()
        };
        assert_eq!(
            build_model(&shapes, &[], &bad, &mut |_| {}),
            Err(BuildError::VarianceShare(0.0))
        );
        assert!(matches!(
            build_model(
                &shapes,
                &[[0, 1, 500]],
                &BuildOptions::default(),
                &mut |_| {}
            ),
            Err(BuildError::TriangleIndex { point: 500, .. })
        ));
        let same = vec![shapes[0].clone(), shapes[0].clone(), shapes[0].clone()];
        assert_eq!(
            build_model(&same, &[], &BuildOptions::default(), &mut |_| {}),
            Err(BuildError::NoVariation)
        );
    }
}
