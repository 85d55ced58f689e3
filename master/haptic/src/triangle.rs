//! Point-triangle and ray-triangle queries (Ericson, Real-Time Collision Detection §5.1.5;
//! Möller-Trumbore).

use nalgebra::{Point3, Vector3};

/// The closest point of triangle `abc` to `p` and its barycentric weights `[wa, wb, wc]`;
/// a zero weight tells which edge or vertex the point lies on.
pub(crate) fn closest_on_triangle(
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

/// Distance along the ray to triangle `abc` (either side) and the barycentric weights of
/// the hit, or `None` when the ray misses or runs parallel to the triangle.
pub(crate) fn ray_triangle(
    origin: &Point3<f64>,
    direction: &Vector3<f64>,
    a: &Point3<f64>,
    b: &Point3<f64>,
    c: &Point3<f64>,
) -> Option<(f64, [f64; 3])> {
    let ab = b - a;
    let ac = c - a;
    let pvec = direction.cross(&ac);
    let det = ab.dot(&pvec);
    let scale = ab.norm() * ac.norm() * direction.norm();
    if det.abs() <= 1e-12 * scale {
        return None;
    }
    let inv = 1.0 / det;
    let tvec = origin - a;
    let u = tvec.dot(&pvec) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let qvec = tvec.cross(&ab);
    let v = direction.dot(&qvec) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = ac.dot(&qvec) * inv;
    (t >= 0.0).then_some((t, [1.0 - u - v, u, v]))
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;

    #[test]
    fn regions_of_a_right_triangle() {
        let a = Point3::new(0.0, 0.0, 0.0);
        let b = Point3::new(1.0, 0.0, 0.0);
        let c = Point3::new(0.0, 1.0, 0.0);
        let (q, w) = closest_on_triangle(&Point3::new(0.2, 0.2, 1.0), &a, &b, &c);
        assert!((q - Point3::new(0.2, 0.2, 0.0)).norm() < 1e-12);
        assert!(w.iter().all(|w| *w > 0.0));
        let (q, w) = closest_on_triangle(&Point3::new(-1.0, -1.0, 0.0), &a, &b, &c);
        assert_eq!((q, w), (a, [1.0, 0.0, 0.0]));
        let (q, w) = closest_on_triangle(&Point3::new(1.0, 1.0, 0.0), &a, &b, &c);
        assert!((q - Point3::new(0.5, 0.5, 0.0)).norm() < 1e-12);
        assert_eq!(w[0], 0.0);
    }

    #[test]
    fn ray_hits_and_misses() {
        let a = Point3::new(0.0, 0.0, 0.0);
        let b = Point3::new(1.0, 0.0, 0.0);
        let c = Point3::new(0.0, 1.0, 0.0);
        let down = -Vector3::z();
        let (t, _) = ray_triangle(&Point3::new(0.2, 0.2, 2.0), &down, &a, &b, &c).unwrap();
        assert!((t - 2.0).abs() < 1e-12);
        assert!(ray_triangle(&Point3::new(0.8, 0.8, 2.0), &down, &a, &b, &c).is_none());
        assert!(ray_triangle(&Point3::new(0.2, 0.2, -2.0), &down, &a, &b, &c).is_none());
        assert!(ray_triangle(&Point3::new(0.2, 0.2, 2.0), &Vector3::x(), &a, &b, &c).is_none());
    }
}
