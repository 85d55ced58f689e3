//! The fitted patient surface as a triangle mesh: closest point, signed distance and
//! ray picking.

use std::collections::HashMap;

use nalgebra::{Point3, Unit, Vector3};

use crate::HapticError;
use teleecho_geometry::{closest_on_triangle_barycentric, line_triangle};

/// A point on the surface found by [`TriangleSurface::closest`] or
/// [`TriangleSurface::raycast`]: where to put the probe tip and which way is out.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfacePoint {
    /// The point on the surface (scene frame, metres).
    pub point_m: Point3<f64>,
    /// Unit normal pointing out of the patient at `point_m`.
    pub outward_normal: Unit<Vector3<f64>>,
    /// Signed distance from the query point to the surface (metres): negative inside
    /// (below the surface, against the outward normal); 0 for ray hits.
    pub distance_m: f64,
}

#[derive(Clone, Debug)]
struct Triangle {
    indices: [u32; 3],
    face_normal: Unit<Vector3<f64>>,
    centre_m: Point3<f64>,
    radius_m: f64,
}

/// A triangle mesh to snap to and feel: closest point and the outward normal there.
///
/// Triangles wind counter-clockwise seen from outside (right-hand rule gives the outward
/// normal). The sign of distances uses angle-weighted pseudonormals (Bærentzen and
/// Aanæs), so points near edges and vertices get the right side too. Queries are brute
/// force with a bounding-sphere cull, plenty for ~3,300 triangles at 1 kHz.
#[derive(Clone, Debug)]
pub struct TriangleSurface {
    vertices_m: Vec<Point3<f64>>,
    triangles: Vec<Triangle>,
    vertex_normals: Vec<Vector3<f64>>,
    edge_normals: HashMap<(u32, u32), Vector3<f64>>,
    smooth_normals: bool,
}

impl TriangleSurface {
    /// Builds the surface, rejecting out-of-range indices and non-finite vertices;
    /// degenerate (zero-area or repeated-index) triangles are skipped.
    pub fn new(
        vertices_m: Vec<Point3<f64>>,
        triangles: Vec<[u32; 3]>,
    ) -> Result<TriangleSurface, HapticError> {
        if let Some(i) = vertices_m
            .iter()
            .position(|v| !v.coords.iter().all(|c| c.is_finite()))
        {
            return Err(HapticError::InvalidMesh(format!(
                "vertex {i} is not finite"
            )));
        }
        let count = vertices_m.len();
        let mut kept = Vec::with_capacity(triangles.len());
        let mut vertex_normals = vec![Vector3::zeros(); count];
        let mut edge_normals: HashMap<(u32, u32), Vector3<f64>> = HashMap::new();
        for (t, indices) in triangles.into_iter().enumerate() {
            if let Some(bad) = indices.iter().find(|&&i| i as usize >= count) {
                return Err(HapticError::InvalidMesh(format!(
                    "triangle {t} uses vertex {bad} of {count}"
                )));
            }
            let [a, b, c] = indices.map(|i| vertices_m[i as usize]);
            let Some(face_normal) = Unit::try_new((b - a).cross(&(c - a)), f64::MIN_POSITIVE)
            else {
                continue;
            };
            // Zero area relative to the edge lengths: degenerate (or repeated index).
            let longest = (b - a).norm().max((c - a).norm()).max((c - b).norm());
            if (b - a).cross(&(c - a)).norm() <= 1e-12 * longest * longest {
                continue;
            }
            let corners = [a, b, c];
            for k in 0..3 {
                let here = corners[k];
                let e1 = corners[(k + 1) % 3] - here;
                let e2 = corners[(k + 2) % 3] - here;
                let angle = e1.cross(&e2).norm().atan2(e1.dot(&e2));
                vertex_normals[indices[k] as usize] += face_normal.into_inner() * angle;
                let (i, j) = (indices[k], indices[(k + 1) % 3]);
                *edge_normals
                    .entry((i.min(j), i.max(j)))
                    .or_insert_with(Vector3::zeros) += face_normal.into_inner();
            }
            let centre_m = Point3::from((a.coords + b.coords + c.coords) / 3.0);
            let radius_m = corners
                .iter()
                .map(|v| (v - centre_m).norm())
                .fold(0.0, f64::max);
            kept.push(Triangle {
                indices,
                face_normal,
                centre_m,
                radius_m,
            });
        }
        Ok(TriangleSurface {
            vertices_m,
            triangles: kept,
            vertex_normals,
            edge_normals,
            smooth_normals: false,
        })
    }

    /// Chooses the normal reported in [`SurfacePoint::outward_normal`]: `false` (the
    /// default) gives the exact geometric normal (face normal inside a face, averaged on
    /// edges and vertices), right for boxes and flat patches; `true` interpolates vertex
    /// normals across each face, so the probe axis turns smoothly over a coarse torso.
    /// The sign of distances is geometric either way.
    pub fn with_smooth_normals(mut self, smooth: bool) -> Self {
        self.smooth_normals = smooth;
        self
    }

    /// Number of triangles kept (degenerate ones skipped).
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// The closest surface point to `point_m`, with the signed distance to it; `None` for
    /// an empty surface or a non-finite query.
    pub fn closest(&self, point_m: &Point3<f64>) -> Option<SurfacePoint> {
        if !point_m.coords.iter().all(|c| c.is_finite()) {
            return None;
        }
        let mut best: Option<(usize, Point3<f64>, [f64; 3], f64)> = None;
        for (t, tri) in self.triangles.iter().enumerate() {
            if let Some((_, _, _, best_sq)) = best {
                let gap = (point_m - tri.centre_m).norm() - tri.radius_m;
                if gap > 0.0 && gap * gap > best_sq {
                    continue;
                }
            }
            let [a, b, c] = self.corners(tri);
            let (q, weights) = closest_on_triangle_barycentric(point_m, &a, &b, &c);
            let sq = (point_m - q).norm_squared();
            if best.is_none_or(|(_, _, _, best_sq)| sq < best_sq) {
                best = Some((t, q, weights, sq));
            }
        }
        let (t, q, weights, sq) = best?;
        let tri = &self.triangles[t];
        let pseudo = self.pseudonormal(tri, &weights);
        let offset = point_m - q;
        let sign = if offset.dot(&pseudo) < 0.0 { -1.0 } else { 1.0 };
        Some(SurfacePoint {
            point_m: q,
            outward_normal: self.reported_normal(tri, &weights, pseudo),
            distance_m: sign * sq.sqrt(),
        })
    }

    /// First hit along a ray (for picking with the mouse in the viewport); either side of
    /// a triangle counts. `None` on a miss or a non-finite ray.
    pub fn raycast(
        &self,
        origin_m: &Point3<f64>,
        direction: &Unit<Vector3<f64>>,
    ) -> Option<SurfacePoint> {
        let finite = origin_m
            .coords
            .iter()
            .chain(direction.iter())
            .all(|c| c.is_finite());
        if !finite {
            return None;
        }
        let mut best: Option<(usize, f64, [f64; 3])> = None;
        for (t, tri) in self.triangles.iter().enumerate() {
            let [a, b, c] = self.corners(tri);
            if let Some((along, weights)) =
                line_triangle(origin_m, direction, &a, &b, &c).filter(|(t, _)| *t >= 0.0)
                && best.is_none_or(|(_, best_along, _)| along < best_along)
            {
                best = Some((t, along, weights));
            }
        }
        let (t, along, weights) = best?;
        let tri = &self.triangles[t];
        let pseudo = self.pseudonormal(tri, &weights);
        Some(SurfacePoint {
            point_m: origin_m + direction.into_inner() * along,
            outward_normal: self.reported_normal(tri, &weights, pseudo),
            distance_m: 0.0,
        })
    }

    fn corners(&self, tri: &Triangle) -> [Point3<f64>; 3] {
        tri.indices.map(|i| self.vertices_m[i as usize])
    }

    /// The normal of the feature (face, edge or vertex) the weights put the point on.
    fn pseudonormal(&self, tri: &Triangle, weights: &[f64; 3]) -> Vector3<f64> {
        let on: Vec<u32> = (0..3)
            .filter(|&k| weights[k] > 0.0)
            .map(|k| tri.indices[k])
            .collect();
        let normal = match on.as_slice() {
            [v] => self.vertex_normals[*v as usize],
            [i, j] => self
                .edge_normals
                .get(&((*i).min(*j), (*i).max(*j)))
                .copied()
                .unwrap_or_else(|| tri.face_normal.into_inner()),
            _ => tri.face_normal.into_inner(),
        };
        if normal.norm() > 0.0 && normal.iter().all(|c| c.is_finite()) {
            normal
        } else {
            tri.face_normal.into_inner()
        }
    }

    fn reported_normal(
        &self,
        tri: &Triangle,
        weights: &[f64; 3],
        pseudo: Vector3<f64>,
    ) -> Unit<Vector3<f64>> {
        let wanted = if self.smooth_normals {
            (0..3)
                .map(|k| {
                    let n = self.vertex_normals[tri.indices[k] as usize];
                    n.try_normalize(f64::MIN_POSITIVE).unwrap_or(n) * weights[k]
                })
                .sum::<Vector3<f64>>()
        } else {
            pseudo
        };
        Unit::try_new(wanted, 1e-12).unwrap_or(tri.face_normal)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;

    /// The unit cube [0,1]^3 with outward-wound faces.
    fn cube() -> TriangleSurface {
        let v = (0..8)
            .map(|i| Point3::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64))
            .collect();
        let quads: [[u32; 4]; 6] = [
            [0, 2, 3, 1], // z = 0, normal -z
            [4, 5, 7, 6], // z = 1, normal +z
            [0, 1, 5, 4], // y = 0, normal -y
            [2, 6, 7, 3], // y = 1, normal +y
            [0, 4, 6, 2], // x = 0, normal -x
            [1, 3, 7, 5], // x = 1, normal +x
        ];
        let tris = quads
            .iter()
            .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
            .collect();
        TriangleSurface::new(v, tris).unwrap()
    }

    fn close(a: &Vector3<f64>, b: &Vector3<f64>) -> bool {
        (a - b).norm() < 1e-9
    }

    #[test]
    fn closest_above_face_is_positive_with_face_normal() {
        let s = cube();
        let hit = s.closest(&Point3::new(0.3, 0.6, 1.25)).unwrap();
        assert!(close(&hit.point_m.coords, &Vector3::new(0.3, 0.6, 1.0)));
        assert!((hit.distance_m - 0.25).abs() < 1e-12);
        assert!(close(&hit.outward_normal, &Vector3::z()));
    }

    #[test]
    fn closest_inside_is_negative() {
        let s = cube();
        let hit = s.closest(&Point3::new(0.5, 0.1, 0.5)).unwrap();
        assert!(close(&hit.point_m.coords, &Vector3::new(0.5, 0.0, 0.5)));
        assert!((hit.distance_m + 0.1).abs() < 1e-12);
        assert!(close(&hit.outward_normal, &-Vector3::y()));
    }

    #[test]
    fn near_an_edge_and_a_corner_the_sign_stays_outside() {
        let s = cube();
        // Beyond the edge x = 1, z = 1: the closest point is on the edge.
        let hit = s.closest(&Point3::new(1.1, 0.5, 1.1)).unwrap();
        assert!(close(&hit.point_m.coords, &Vector3::new(1.0, 0.5, 1.0)));
        assert!(hit.distance_m > 0.0);
        assert!(close(
            &hit.outward_normal,
            &Vector3::new(1.0, 0.0, 1.0).normalize()
        ));
        // Beyond the corner (1, 1, 1).
        let hit = s.closest(&Point3::new(1.2, 1.2, 1.2)).unwrap();
        assert!(close(&hit.point_m.coords, &Vector3::new(1.0, 1.0, 1.0)));
        assert!((hit.distance_m - 0.2 * 3f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn raycast_hits_first_face_and_misses() {
        let s = cube();
        let down = Unit::new_normalize(-Vector3::z());
        let hit = s.raycast(&Point3::new(0.4, 0.4, 3.0), &down).unwrap();
        assert!(close(&hit.point_m.coords, &Vector3::new(0.4, 0.4, 1.0)));
        assert!(close(&hit.outward_normal, &Vector3::z()));
        assert!(s.raycast(&Point3::new(2.0, 0.4, 3.0), &down).is_none());
        let up = Unit::new_normalize(Vector3::z());
        assert!(s.raycast(&Point3::new(0.4, 0.4, 3.0), &up).is_none());
    }

    #[test]
    fn rejects_bad_meshes_and_skips_degenerate_triangles() {
        let v = vec![
            Point3::origin(),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(0.0, 1.0, 0.0),
            Point3::new(2.0, 0.0, 0.0),
        ];
        assert!(matches!(
            TriangleSurface::new(v.clone(), vec![[0, 1, 4]]),
            Err(HapticError::InvalidMesh(_))
        ));
        let mut nan = v.clone();
        nan[2].y = f64::NAN;
        assert!(matches!(
            TriangleSurface::new(nan, vec![[0, 1, 2]]),
            Err(HapticError::InvalidMesh(_))
        ));
        // Repeated index and collinear vertices are skipped.
        let s = TriangleSurface::new(v, vec![[0, 1, 2], [0, 0, 1], [0, 1, 3]]).unwrap();
        assert_eq!(s.triangle_count(), 1);
        assert!(s.closest(&Point3::new(f64::NAN, 0.0, 0.0)).is_none());
        let empty = TriangleSurface::new(vec![], vec![]).unwrap();
        assert!(empty.closest(&Point3::origin()).is_none());
    }

    #[test]
    fn smooth_normals_interpolate_across_a_fold() {
        // Two triangles folded along the y axis like a roof: faces tilt ±45°.
        let v = vec![
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(0.0, 1.0, 0.0),
            Point3::new(1.0, 0.0, -1.0),
            Point3::new(-1.0, 0.0, -1.0),
        ];
        let s = TriangleSurface::new(v, vec![[0, 2, 1], [0, 1, 3]])
            .unwrap()
            .with_smooth_normals(true);
        let on_ridge = s.closest(&Point3::new(0.0, 0.3, 1.0)).unwrap();
        assert!(close(&on_ridge.outward_normal, &Vector3::z()));
        let halfway = s.closest(&Point3::new(0.4, 0.2, -0.4 + 0.01)).unwrap();
        let tilt = halfway.outward_normal.angle(&Vector3::z());
        assert!(tilt > 0.01 && tilt < std::f64::consts::FRAC_PI_4 - 0.01);
    }
}
