//! The model side of the fit: the current shape in the model frame with its vertex
//! normals, a row-major copy of the modes for per-vertex access, and the regularised
//! projection the shape update solves.

use nalgebra::{DMatrix, DVector, Point3, Vector3};

use super::FitError;
use crate::shape::ShapeModel;

/// Area-weighted vertex normals of a triangle mesh (outward for counter-clockwise
/// triangles); a vertex in no triangle, or only in degenerate ones, gets a zero vector.
pub fn vertex_normals(points: &[Point3<f64>], triangles: &[[u32; 3]]) -> Vec<Vector3<f64>> {
    let mut normals = vec![Vector3::zeros(); points.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| i as usize);
        let (Some(pa), Some(pb), Some(pc)) = (points.get(a), points.get(b), points.get(c)) else {
            continue;
        };
        // Twice the area times the unit normal.
        let n = (pb - pa).cross(&(pc - pa));
        normals[a] += n;
        normals[b] += n;
        normals[c] += n;
    }
    for n in &mut normals {
        *n = n.try_normalize(1e-18).unwrap_or_else(Vector3::zeros);
    }
    normals
}

/// Mean-shape vertices within this of the model's head-ward or foot-ward end (model frame
/// y) are the ends its length is measured between, metres.
const END_BAND_M: f64 = 0.02;

/// A model prepared for fitting, built once per model.
#[derive(Debug, Clone)]
pub(crate) struct ModelCache {
    /// `P` row-major: row `3 i + a` (vertex `i`, axis `a`) is `t` contiguous values.
    rows: Vec<f64>,
    /// Number of modes `t`.
    pub(crate) t: usize,
    /// Mesh neighbours of each vertex.
    pub(crate) neighbours: Vec<Vec<u32>>,
    /// The shape parameters of one step along the torso's length direction: the unit
    /// direction, in standard deviations of the modes, that lengthens the model most (its
    /// head-ward end from its foot-ward end), scaled back to parameters. `None` when no
    /// mode changes the length. Acquisition starts from several lengths along it.
    pub(crate) length_step: Option<Vec<f64>>,
}

impl ModelCache {
    /// Checks the model and copies its modes row-major.
    pub(crate) fn new(model: &ShapeModel) -> Result<ModelCache, FitError> {
        model.validate()?;
        if model.n_points() < 3 || model.triangles.is_empty() {
            return Err(FitError::InvalidModel(
                "the model needs at least one triangle",
            ));
        }
        let t = model.n_modes();
        let mut rows = vec![0.0; model.modes.nrows() * t];
        for (r, chunk) in rows
            .chunks_exact_mut(t.max(1))
            .enumerate()
            .take(model.modes.nrows())
        {
            for (j, value) in chunk.iter_mut().enumerate().take(t) {
                *value = model.modes[(r, j)];
            }
        }
        let neighbours = super::offsets::vertex_neighbours(model.n_points(), &model.triangles);
        let mut cache = ModelCache {
            rows,
            t,
            neighbours,
            length_step: None,
        };
        cache.length_step = cache.length_step(model);
        Ok(cache)
    }

    /// See [`ModelCache::length_step`]. The length is the mean y (model frame, towards the
    /// head) of the mean shape's vertices within [`END_BAND_M`] of its largest y, minus
    /// that of the vertices within it of its smallest; `g_j`, its change per standard
    /// deviation of mode `j`, is linear in the parameters, so `g / |g|` (in standard
    /// deviations) is the direction that changes the length most for a given prior cost.
    fn length_step(&self, model: &ShapeModel) -> Option<Vec<f64>> {
        let (lo, hi) = model
            .mean_m
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p.y), hi.max(p.y))
            });
        // Per mode: the summed y change of the head-ward and of the foot-ward end.
        let mut top = (vec![0.0; self.t], 0usize);
        let mut bottom = (vec![0.0; self.t], 0usize);
        for (i, p) in model.mean_m.iter().enumerate() {
            let end = if p.y >= hi - END_BAND_M {
                &mut top
            } else if p.y <= lo + END_BAND_M {
                &mut bottom
            } else {
                continue;
            };
            end.1 += 1;
            for (c, &pj) in end.0.iter_mut().zip(self.row(3 * i + 1)) {
                *c += pj;
            }
        }
        if top.1 == 0 || bottom.1 == 0 {
            return None;
        }
        let sd: Vec<f64> = model
            .variances_m2
            .iter()
            .map(|b| b.max(0.0).sqrt())
            .collect();
        let per_sd: Vec<f64> = (0..self.t)
            .map(|j| (top.0[j] / top.1 as f64 - bottom.0[j] / bottom.1 as f64) * sd[j])
            .collect();
        let norm = per_sd.iter().map(|g| g * g).sum::<f64>().sqrt();
        if !(norm.is_finite() && norm > 0.0) {
            return None;
        }
        Some(per_sd.iter().zip(&sd).map(|(g, s)| g / norm * s).collect())
    }

    fn row(&self, r: usize) -> &[f64] {
        &self.rows[r * self.t..(r + 1) * self.t]
    }

    /// Solves `min_l Σ w_i |x̄_i + P_i l − z_i|² + σ² Σ_j l_j² / b_j` over the observed
    /// vertices (model frame): a weighted least-squares projection with the model's own
    /// Gaussian prior, so unobserved vertices follow the modes instead of dragging the fit
    /// back to the previous shape. `σ = prior_sigma_m`; a mode with `b_j = 0` stays at 0.
    pub(crate) fn project_weighted(
        &self,
        model: &ShapeModel,
        observed: &[(u32, Point3<f64>, f64)],
        prior_sigma_m: f64,
    ) -> Result<Vec<f64>, FitError> {
        let t = self.t;
        if t == 0 {
            return Ok(Vec::new());
        }
        let mut a = DMatrix::<f64>::zeros(t, t);
        let mut rhs = DVector::<f64>::zeros(t);
        for &(vertex, z, w) in observed {
            let i = vertex as usize;
            let Some(mean) = model.mean_m.get(i) else {
                continue;
            };
            let d = z - mean;
            for axis in 0..3 {
                let row = self.row(3 * i + axis);
                let da = d[axis] * w;
                for (j, &pj) in row.iter().enumerate() {
                    rhs[j] += pj * da;
                    let wpj = w * pj;
                    // Upper triangle only; mirrored below.
                    for (k, &pk) in row.iter().enumerate().skip(j) {
                        a[(j, k)] += wpj * pk;
                    }
                }
            }
        }
        let s2 = prior_sigma_m * prior_sigma_m;
        for j in 0..t {
            for k in 0..j {
                a[(j, k)] = a[(k, j)];
            }
            let b = model.variances_m2[j];
            a[(j, j)] += if b > 0.0 { s2 / b } else { 1e12 };
        }
        let chol = a
            .cholesky()
            .ok_or(FitError::Degenerate("shape normal equations"))?;
        let l = chol.solve(&rhs);
        if l.iter().all(|v| v.is_finite()) {
            Ok(l.iter().copied().collect())
        } else {
            Err(FitError::Degenerate("shape parameters not finite"))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_length_step_lengthens_the_shipped_torso_by_one_unit_of_prior() {
        let model = crate::shape::shipped_model().unwrap().model;
        let cache = ModelCache::new(&model).unwrap();
        let step = cache.length_step.clone().unwrap();
        let mahalanobis: f64 = step
            .iter()
            .zip(&model.variances_m2)
            .map(|(l, b)| l * l / b)
            .sum();
        assert!((mahalanobis - 1.0).abs() < 1e-9, "{mahalanobis}");
        let extent = |shape: &[Point3<f64>]| {
            let ys = shape.iter().map(|p| p.y);
            ys.clone().fold(f64::NEG_INFINITY, f64::max) - ys.fold(f64::INFINITY, f64::min)
        };
        let longer = model.synthesize(&step).unwrap();
        let change_m = extent(&longer) - extent(&model.mean_m);
        // About 4 cm per unit step on the shipped model (its first mode alone: 3.8 cm/sd).
        assert!(change_m > 0.03 && change_m < 0.06, "{change_m}");
    }

    #[test]
    fn normals_of_a_tetrahedron_point_outwards() {
        let p = [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(0.0, 1.0, 0.0),
            Point3::new(0.0, 0.0, 1.0),
        ];
        let tris = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3], [7, 8, 9]];
        let n = vertex_normals(&p, &tris);
        let centre = Point3::new(0.25, 0.25, 0.25);
        for (v, nv) in p.iter().zip(&n) {
            assert!((v - centre).dot(nv) > 0.0);
            assert!((nv.norm() - 1.0).abs() < 1e-12);
        }
    }
}
