//! Local planes of the cloud for ICP: the centroid and normal of a point's neighbours
//! (principal component analysis: the normal is the covariance's least eigenvector).
//!
//! This is the ICP's normal, estimated per matched point and cached; the landing pose
//! uses Ma et al.'s patch method instead (a separate module), which averages sub-plane
//! normals over a larger square.

use nalgebra::{Matrix3, Point3, Vector3};

/// A plane fitted to a neighbourhood of the cloud (robot base frame, metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalPlane {
    /// The neighbours' centroid: a denoised point on the surface.
    pub centroid: Point3<f64>,
    /// Unit normal, its sign chosen so `z >= 0` (towards the cameras above the bed); ICP
    /// uses it unsigned.
    pub normal: Vector3<f64>,
    /// Neighbours the plane rests on.
    pub neighbours: u32,
    /// Surface variation `λ0 / (λ0 + λ1 + λ2)`: 0 on a plane, 1/3 for isotropic scatter.
    pub variation: f64,
}

/// Fits a plane to `points` (at least 3, else `None`); `None` as well when they are
/// collinear or not finite.
pub fn fit_plane(points: &[Point3<f64>]) -> Option<LocalPlane> {
    if points.len() < 3 {
        return None;
    }
    let n = points.len() as f64;
    let centroid = Point3::from(points.iter().map(|p| p.coords).sum::<Vector3<f64>>() / n);
    let mut c = Matrix3::zeros();
    for p in points {
        let d = p - centroid;
        c += d * d.transpose();
    }
    c /= n;
    let (normal, variation) = least_eigenvector(&c)?;
    let normal = if normal.z < 0.0 { -normal } else { normal };
    Some(LocalPlane {
        centroid,
        normal,
        neighbours: points.len() as u32,
        variation,
    })
}

/// The unit eigenvector of the smallest eigenvalue of a symmetric positive semi-definite
/// 3x3 matrix, and `λ_min / trace`. Closed form (trigonometric eigenvalues, then the
/// largest cross product of two rows of `A - λ I`): a few hundred flops, no iteration.
pub(crate) fn least_eigenvector(a: &Matrix3<f64>) -> Option<(Vector3<f64>, f64)> {
    let trace = a.trace();
    if !trace.is_finite() || trace <= 0.0 {
        return None;
    }
    let p1 = a[(0, 1)].powi(2) + a[(0, 2)].powi(2) + a[(1, 2)].powi(2);
    let q = trace / 3.0;
    let p2 = (a[(0, 0)] - q).powi(2) + (a[(1, 1)] - q).powi(2) + (a[(2, 2)] - q).powi(2) + 2.0 * p1;
    let p = (p2 / 6.0).sqrt();
    if p <= 1e-15 * trace {
        // Isotropic: no preferred direction.
        return None;
    }
    let b = (a - Matrix3::identity() * q) / p;
    let r = (b.determinant() / 2.0).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    // Eigenvalues: q + 2p cos(phi) >= ... >= q + 2p cos(phi + 2π/3).
    let lambda_min = q + 2.0 * p * (phi + 2.0 * std::f64::consts::FRAC_PI_3).cos();
    let m = a - Matrix3::identity() * lambda_min;
    let (r0, r1, r2) = (
        m.row(0).transpose(),
        m.row(1).transpose(),
        m.row(2).transpose(),
    );
    let candidates = [r0.cross(&r1), r0.cross(&r2), r1.cross(&r2)];
    let best = candidates
        .iter()
        .max_by(|x, y| x.norm_squared().total_cmp(&y.norm_squared()))?;
    let v = best.try_normalize(1e-30)?;
    Some((v, (lambda_min / trace).max(0.0)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tilted_plane_normal_and_variation() {
        let normal = Vector3::new(0.3, -0.2, 0.9).normalize();
        let u = normal.cross(&Vector3::x()).normalize();
        let v = normal.cross(&u);
        let points: Vec<Point3<f64>> = (0..25)
            .map(|i| {
                let (a, b) = (f64::from(i % 5) * 0.01, f64::from(i / 5) * 0.01);
                Point3::from(a * u + b * v + Vector3::new(0.1, 0.2, 0.3))
            })
            .collect();
        let plane = fit_plane(&points).unwrap();
        assert!((plane.normal - normal).norm() < 1e-9, "{}", plane.normal);
        assert!(plane.variation < 1e-12);
        assert_eq!(plane.neighbours, 25);
    }

    #[test]
    fn eigenvector_of_a_diagonal_matrix_and_degenerate_inputs() {
        let a = Matrix3::from_diagonal(&Vector3::new(3.0, 0.5, 2.0));
        let (v, share) = least_eigenvector(&a).unwrap();
        assert!((v.y.abs() - 1.0).abs() < 1e-12);
        assert!((share - 0.5 / 5.5).abs() < 1e-12);
        assert!(least_eigenvector(&Matrix3::identity()).is_none());
        assert!(least_eigenvector(&Matrix3::zeros()).is_none());
        let line = [
            Point3::origin(),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(2.0, 0.0, 0.0),
        ];
        assert!(fit_plane(&line).is_none_or(|p| p.normal.x.abs() < 1e-9));
        assert!(fit_plane(&line[..2]).is_none());
    }
}
