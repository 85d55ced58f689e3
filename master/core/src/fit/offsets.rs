//! The local layer on top of the statistical fit: per-vertex offsets along the normal
//! where the camera sees the skin, smoothed over the mesh.
//!
//! A model of a few modes cannot follow every body (a belly or bust outside the training
//! population): the statistical fit stops some millimetres to centimetres off the skin
//! there. After it, each front vertex shoots along its normal to the cloud's local plane
//! (as the shape update does); the offsets are then smoothed over the mesh's edges (a few
//! Jacobi sweeps of a membrane energy with the observations as weighted data), so they
//! vary slowly, fill small holes from their neighbours and fade to zero away from what the
//! cameras see. The statistical part (pose, parameters, quality) is not changed by them.

use nalgebra::{Isometry3, Point3, Vector3};

use super::cloud::PreparedCloud;
use super::icp::{IcpOptions, tukey};

/// How the local offsets are made.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OffsetOptions {
    /// Whether to compute them (off: the fitted surface is the statistical shape).
    pub enabled: bool,
    /// Largest offset along the normal, metres.
    pub max_offset_m: f64,
    /// Membrane stiffness relative to one observation's weight: larger is smoother.
    pub smoothing: f64,
    /// Jacobi sweeps of the smoothing.
    pub sweeps: usize,
}

impl Default for OffsetOptions {
    /// On; up to 30 mm; stiffness 2; 10 sweeps.
    fn default() -> Self {
        OffsetOptions {
            enabled: true,
            max_offset_m: 0.03,
            smoothing: 2.0,
            sweeps: 10,
        }
    }
}

/// Mesh neighbours of each vertex (from the triangles), built once per model.
pub(crate) fn vertex_neighbours(n: usize, triangles: &[[u32; 3]]) -> Vec<Vec<u32>> {
    let mut neighbours = vec![Vec::new(); n];
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if (a as usize) < n && (b as usize) < n {
                neighbours[a as usize].push(b);
                neighbours[b as usize].push(a);
            }
        }
    }
    for list in &mut neighbours {
        list.sort_unstable();
        list.dedup();
    }
    neighbours
}

/// The offsets (metres, along `normals_m`) for `shape_m` placed by `pose`.
#[allow(
    clippy::too_many_arguments,
    reason = "internal step over the fit state's parts"
)]
pub(crate) fn local_offsets(
    cloud: &mut PreparedCloud,
    shape_m: &[Point3<f64>],
    normals_m: &[Vector3<f64>],
    neighbours: &[Vec<u32>],
    pose: &Isometry3<f64>,
    icp: &IcpOptions,
    options: &OffsetOptions,
    gate_m: f64,
) -> Vec<f64> {
    let n = shape_m.len();
    let mut data = vec![0.0; n];
    let mut weight = vec![0.0; n];
    let cos_max = icp.max_normal_angle_rad.cos();
    for i in 0..n {
        let nv = pose.rotation * normals_m[i];
        if nv.z < icp.min_up_normal {
            continue;
        }
        let v = pose * shape_m[i];
        let Some((j, _)) = cloud.nearest(&v, gate_m.max(options.max_offset_m)) else {
            continue;
        };
        let Some(plane) = cloud.plane(j) else {
            continue;
        };
        let cos = nv.dot(&plane.normal);
        if cos.abs() < cos_max {
            continue;
        }
        let s = (plane.centroid - v).dot(&plane.normal) / cos;
        let w = tukey(s, options.max_offset_m);
        if w > 0.0 {
            data[i] = s;
            weight[i] = w;
        }
    }
    let mut offsets = data.clone();
    let mut next = vec![0.0; n];
    let k = options.smoothing.max(0.0);
    for _ in 0..options.sweeps {
        for i in 0..n {
            let around = &neighbours[i];
            let sum: f64 = around.iter().map(|&j| offsets[j as usize]).sum();
            // A faint pull to zero makes unobserved regions fade instead of copying.
            let denom = weight[i] + k * around.len() as f64 + 0.05;
            next[i] = (weight[i] * data[i] + k * sum) / denom;
        }
        std::mem::swap(&mut offsets, &mut next);
    }
    for o in &mut offsets {
        *o = if o.is_finite() {
            o.clamp(-options.max_offset_m, options.max_offset_m)
        } else {
            0.0
        };
    }
    offsets
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn neighbours_are_symmetric_and_unique() {
        let n = vertex_neighbours(4, &[[0, 1, 2], [0, 2, 3], [9, 0, 1]]);
        assert_eq!(n[0], vec![1, 2, 3]);
        assert_eq!(n[2], vec![0, 1, 3]);
        assert_eq!(n[3], vec![0, 2]);
    }
}
