//! Triangle queries: the closest point of a triangle to a point (distances to meshes: the
//! console's clearance checks, the benchmarks' errors against the true skin) and where a
//! line crosses a triangle (the exam targets' rays onto the mean mesh, the landing's
//! fallback onto the fitted surface where the cameras do not see the skin).

use nalgebra::{Point3, Vector3};

/// The point of triangle `abc` closest to `p` (Ericson, Real-Time Collision Detection,
/// 5.1.5); degenerate triangles give a point on their edges.
pub fn closest_on_triangle(
    p: &Point3<f64>,
    a: &Point3<f64>,
    b: &Point3<f64>,
    c: &Point3<f64>,
) -> Point3<f64> {
    closest_on_triangle_barycentric(p, a, b, c).0
}

/// [`closest_on_triangle`] with the point's barycentric coordinates on `(a, b, c)`, for
/// interpolating vertex data there (the console's smooth surface normals).
pub fn closest_on_triangle_barycentric(
    p: &Point3<f64>,
    a: &Point3<f64>,
    b: &Point3<f64>,
    c: &Point3<f64>,
) -> (Point3<f64>, [f64; 3]) {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(&ap);
    let d2 = ac.dot(&ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (*a, [1.0, 0.0, 0.0]);
    }
    let bp = p - b;
    let d3 = ab.dot(&bp);
    let d4 = ac.dot(&bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (*b, [0.0, 1.0, 0.0]);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + ab * v, [1.0 - v, v, 0.0]);
    }
    let cp = p - c;
    let d5 = ab.dot(&cp);
    let d6 = ac.dot(&cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (*c, [0.0, 0.0, 1.0]);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + ac * w, [1.0 - w, 0.0, w]);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * w, [0.0, 1.0 - w, w]);
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    (a + ab * v + ac * w, [1.0 - v - w, v, w])
}

/// Where the line `origin + t direction` crosses triangle `abc` (Möller-Trumbore, either
/// face): the line parameter `t` (any sign, in units of `direction`'s length) and the
/// crossing's barycentric coordinates on `(a, b, c)`. `None` when the line misses the
/// triangle, runs parallel to it, or the triangle is degenerate.
pub fn line_triangle(
    origin: &Point3<f64>,
    direction: &Vector3<f64>,
    a: &Point3<f64>,
    b: &Point3<f64>,
    c: &Point3<f64>,
) -> Option<(f64, [f64; 3])> {
    let e1 = b - a;
    let e2 = c - a;
    let p = direction.cross(&e2);
    let det = e1.dot(&p);
    if !det.is_finite() || det.abs() < 1e-18 {
        return None;
    }
    let inv = 1.0 / det;
    let s = origin - a;
    let u = s.dot(&p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(&e1);
    let v = direction.dot(&q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = e2.dot(&q) * inv;
    t.is_finite().then_some((t, [1.0 - u - v, u, v]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_barycentric_closest_point_names_its_region_of_a_right_triangle() {
        let a = Point3::new(0.0, 0.0, 0.0);
        let b = Point3::new(1.0, 0.0, 0.0);
        let c = Point3::new(0.0, 1.0, 0.0);
        let (q, w) = closest_on_triangle_barycentric(&Point3::new(0.2, 0.2, 1.0), &a, &b, &c);
        assert!((q - Point3::new(0.2, 0.2, 0.0)).norm() < 1e-12);
        assert!(w.iter().all(|w| *w > 0.0));
        let (q, w) = closest_on_triangle_barycentric(&Point3::new(-1.0, -1.0, 0.0), &a, &b, &c);
        assert_eq!((q, w), (a, [1.0, 0.0, 0.0]));
        let (q, w) = closest_on_triangle_barycentric(&Point3::new(1.0, 1.0, 0.0), &a, &b, &c);
        assert!((q - Point3::new(0.5, 0.5, 0.0)).norm() < 1e-12);
        assert_eq!(w[0], 0.0);
    }

    #[test]
    fn a_line_crosses_a_triangle_on_either_side_of_its_origin() {
        let (a, b, c) = (
            Point3::new(0.0, 0.0, 1.0),
            Point3::new(1.0, 0.0, 1.0),
            Point3::new(0.0, 1.0, 1.0),
        );
        let down = Vector3::new(0.0, 0.0, -1.0);
        let (t, w) = line_triangle(&Point3::new(0.25, 0.25, 3.0), &down, &a, &b, &c).unwrap();
        assert!((t - 2.0).abs() < 1e-12);
        assert!((w[0] - 0.5).abs() < 1e-12 && (w[1] - 0.25).abs() < 1e-12);
        // From below the triangle the crossing lies behind the origin.
        let (t, _) = line_triangle(&Point3::new(0.25, 0.25, 0.0), &down, &a, &b, &c).unwrap();
        assert!((t + 1.0).abs() < 1e-12);
        // Outside the triangle, parallel to it, or on a degenerate one: no crossing.
        assert!(line_triangle(&Point3::new(0.9, 0.9, 3.0), &down, &a, &b, &c).is_none());
        let along = Vector3::new(1.0, 0.0, 0.0);
        assert!(line_triangle(&Point3::new(0.0, 0.2, 1.0), &along, &a, &b, &c).is_none());
        assert!(line_triangle(&Point3::new(0.1, 0.0, 3.0), &down, &a, &b, &a).is_none());
    }
}
