//! The shape update of Zhang et al. section III.C: normal-shooting correspondences on the
//! camera-visible front, Procrustes of the updated shape to the model, projection onto the
//! modes, clamping.
//!
//! For each front vertex `v` with normal `n` (robot base frame), the cloud point nearest
//! `v` within a gate gives a local plane; the vertex's target is where the line
//! `v + s n` crosses that plane (the denoised surface along the normal), kept if
//! `|s|` is within the shooting range and the normals agree. The seed replaces the vertex
//! by the cloud point and projects the whole shape; here the targets are weighted (Tukey
//! on `s`) and the projection is a weighted least-squares one with the model's Gaussian
//! prior over the observed vertices only, so the unobserved back and flanks follow the
//! modes rather than pinning the shape to its previous state.

use nalgebra::{Isometry3, Point3, Vector3};
use teleecho_geometry::fit_rigid_weighted;

use super::FitError;
use super::cloud::PreparedCloud;
use super::icp::{IcpOptions, tukey};
use super::surface::ModelCache;
use crate::shape::ShapeModel;

/// How the shape is updated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShapeOptions {
    /// Largest distance along the vertex normal a target may lie, metres.
    pub max_shoot_m: f64,
    /// The prior's noise scale `σ` (metres): larger keeps the shape nearer the mean.
    pub prior_sigma_m: f64,
    /// Parameters are clamped to `±limit_sd sqrt(b_i)` (Zhang et al.: 3).
    pub limit_sd: f64,
    /// Fewest targets a shape update needs (else the shape is left alone).
    pub min_targets: usize,
}

impl Default for ShapeOptions {
    /// 25 mm shooting range, a 4 mm prior scale, ±3 sd, 50 targets.
    fn default() -> Self {
        ShapeOptions {
            max_shoot_m: 0.025,
            prior_sigma_m: 0.004,
            limit_sd: 3.0,
            min_targets: 50,
        }
    }
}

/// What one shape update did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ShapeStep {
    /// Targets found.
    pub(crate) targets: usize,
    /// Parameters clamped.
    pub(crate) clamped: usize,
}

/// One shape update: finds the targets for the front of `shape_m` placed by `pose`,
/// then updates `pose` (Procrustes) and `params` (projection, clamp) in place. Leaves both
/// unchanged, and returns `targets < min_targets`, when too few targets are found.
#[allow(
    clippy::too_many_arguments,
    reason = "internal step over the fit state's parts"
)]
pub(crate) fn shape_step(
    model: &ShapeModel,
    cache: &ModelCache,
    cloud: &mut PreparedCloud,
    shape_m: &[Point3<f64>],
    normals_m: &[Vector3<f64>],
    pose: &mut Isometry3<f64>,
    params: &mut [f64],
    icp: &IcpOptions,
    options: &ShapeOptions,
    gate_m: f64,
) -> Result<ShapeStep, FitError> {
    let cos_max = icp.max_normal_angle_rad.cos();
    let mut from = Vec::with_capacity(shape_m.len() / 2);
    let mut to = Vec::with_capacity(shape_m.len() / 2);
    let mut weights = Vec::with_capacity(shape_m.len() / 2);
    let mut vertices = Vec::with_capacity(shape_m.len() / 2);
    for (i, (v_m, n_m)) in shape_m.iter().zip(normals_m).enumerate() {
        let n = pose.rotation * n_m;
        if n.z < icp.min_up_normal {
            continue;
        }
        let v = *pose * v_m;
        let Some((j, _)) = cloud.nearest(&v, gate_m) else {
            continue;
        };
        let Some(plane) = cloud.plane(j) else {
            continue;
        };
        let cos = n.dot(&plane.normal);
        if cos.abs() < cos_max {
            continue;
        }
        let s = (plane.centroid - v).dot(&plane.normal) / cos;
        let w = tukey(s, options.max_shoot_m);
        if w <= 0.0 {
            continue;
        }
        from.push(*v_m);
        to.push(v + s * n);
        weights.push(w);
        vertices.push(i as u32);
    }
    let targets = from.len();
    if targets < options.min_targets.max(3) {
        return Ok(ShapeStep {
            targets,
            clamped: 0,
        });
    }
    // Procrustes: the rigid transform taking the current shape onto the targets.
    let fit = fit_rigid_weighted(&from, &to, Some(&weights))?;
    *pose = fit.to_from_from;
    let model_from_robot_base = pose.inverse();
    let observed: Vec<(u32, Point3<f64>, f64)> = vertices
        .iter()
        .zip(&to)
        .zip(&weights)
        .map(|((&i, y), &w)| (i, model_from_robot_base * y, w))
        .collect();
    let mut l = cache.project_weighted(model, &observed, options.prior_sigma_m)?;
    let clamped = model.clamp(&mut l, options.limit_sd);
    if params.len() != l.len() {
        return Err(FitError::InvalidModel(
            "parameter count differs from the model's modes",
        ));
    }
    params.copy_from_slice(&l);
    Ok(ShapeStep { targets, clamped })
}
