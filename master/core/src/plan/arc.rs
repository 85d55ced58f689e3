//! The circular arc of Zhang et al. III.D: the unique circle through a start, a middle and
//! an end point, traversed from the start through the middle to the end. Three collinear
//! (or coincident) points have no circle; the path is then the straight polyline through
//! them.

use nalgebra::{Point3, Vector3};

/// Points closer to collinear than this (the triangle's area over the product of two of
/// its sides, i.e. the sine of the angle at the end point) make a straight path.
const COLLINEAR_SINE: f64 = 1e-9;

/// A path through three points: a circular arc, or a polyline when they are collinear.
#[derive(Debug, Clone, PartialEq)]
pub enum ArcPath {
    /// A circle arc: `centre + radius (cos θ u + sin θ v)` for `θ` from 0 to `sweep_rad`.
    Circle {
        /// Centre of the circle, metres.
        centre_m: Point3<f64>,
        /// Radius, metres.
        radius_m: f64,
        /// Unit vector from the centre to the start.
        u: Vector3<f64>,
        /// Unit vector in the circle's plane, 90 degrees ahead of `u` in the direction of
        /// travel.
        v: Vector3<f64>,
        /// Angle swept from the start to the end, radians, in (0, 2π).
        sweep_rad: f64,
        /// Angle at which the middle point lies, radians, in (0, `sweep_rad`).
        middle_rad: f64,
    },
    /// Straight segments start → middle → end (collinear or coincident points).
    Polyline {
        /// The three points in order.
        points_m: [Point3<f64>; 3],
    },
}

impl ArcPath {
    /// The path from `start` through `middle` to `end`. Non-finite input gives a polyline
    /// whose lengths are NaN, which the planner refuses.
    pub fn through(start: Point3<f64>, middle: Point3<f64>, end: Point3<f64>) -> ArcPath {
        let a = start - end;
        let b = middle - end;
        let axb = a.cross(&b);
        let scale = a.norm() * b.norm();
        let polyline = ArcPath::Polyline {
            points_m: [start, middle, end],
        };
        if !(scale.is_finite() && scale > 0.0) || axb.norm() <= COLLINEAR_SINE * scale {
            return polyline;
        }
        // Circumcentre of the triangle (start, middle, end), relative to `end`.
        let offset =
            (b * a.norm_squared() - a * b.norm_squared()).cross(&axb) / (2.0 * axb.norm_squared());
        let centre = end + offset;
        let radius = (start - centre).norm();
        // Direction of travel: start -> middle -> end turns about this normal.
        let Some(normal) = (middle - start).cross(&(end - middle)).try_normalize(0.0) else {
            return polyline;
        };
        let Some(u) = (start - centre).try_normalize(0.0) else {
            return polyline;
        };
        let v = normal.cross(&u);
        let angle_of = |p: &Point3<f64>| {
            let d = p - centre;
            let theta = d.dot(&v).atan2(d.dot(&u));
            if theta <= 0.0 {
                theta + std::f64::consts::TAU
            } else {
                theta
            }
        };
        ArcPath::Circle {
            centre_m: centre,
            radius_m: radius,
            u,
            v,
            sweep_rad: angle_of(&end),
            middle_rad: angle_of(&middle),
        }
    }

    /// Length of the path, metres.
    pub fn length_m(&self) -> f64 {
        match self {
            ArcPath::Circle {
                radius_m,
                sweep_rad,
                ..
            } => radius_m * sweep_rad,
            ArcPath::Polyline {
                points_m: [a, b, c],
            } => (b - a).norm() + (c - b).norm(),
        }
    }

    /// The radius of curvature, metres (infinite for a polyline).
    pub fn radius_m(&self) -> f64 {
        match self {
            ArcPath::Circle { radius_m, .. } => *radius_m,
            ArcPath::Polyline { .. } => f64::INFINITY,
        }
    }

    /// The point at path length `s_m` from the start (clamped to the path).
    pub fn point_at(&self, s_m: f64) -> Point3<f64> {
        let length = self.length_m();
        let s = if length > 0.0 {
            s_m.clamp(0.0, length)
        } else {
            0.0
        };
        match self {
            ArcPath::Circle {
                centre_m,
                radius_m,
                u,
                v,
                ..
            } => {
                let theta = s / radius_m;
                centre_m + (u * theta.cos() + v * theta.sin()) * *radius_m
            }
            ArcPath::Polyline {
                points_m: [a, b, c],
            } => {
                let first = (b - a).norm();
                if s <= first {
                    if first > 0.0 {
                        a + (b - a) * (s / first)
                    } else {
                        *a
                    }
                } else {
                    let second = (c - b).norm();
                    if second > 0.0 {
                        b + (c - b) * ((s - first) / second).min(1.0)
                    } else {
                        *c
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &Point3<f64>, b: &Point3<f64>) -> bool {
        (a - b).norm() < 1e-9
    }

    #[test]
    fn circle_passes_exactly_through_the_three_points() {
        let (a, m, c) = (
            Point3::new(0.4, -0.2, 0.5),
            Point3::new(0.55, 0.05, 0.62),
            Point3::new(0.6, 0.25, 0.2),
        );
        let path = ArcPath::through(a, m, c);
        let ArcPath::Circle {
            centre_m,
            radius_m,
            middle_rad,
            sweep_rad,
            ..
        } = path.clone()
        else {
            panic!("expected a circle, got {path:?}");
        };
        for p in [a, m, c] {
            assert!(((p - centre_m).norm() - radius_m).abs() < 1e-12);
        }
        assert!(close(&path.point_at(0.0), &a));
        assert!(close(&path.point_at(middle_rad * radius_m), &m));
        assert!(close(&path.point_at(path.length_m()), &c));
        assert!(middle_rad > 0.0 && middle_rad < sweep_rad);
        // Every sample lies on the circle, in the plane of the three points.
        let normal = (m - a).cross(&(c - a)).normalize();
        for i in 0..=100 {
            let p = path.point_at(path.length_m() * f64::from(i) / 100.0);
            assert!(((p - centre_m).norm() - radius_m).abs() < 1e-12);
            assert!((p - a).dot(&normal).abs() < 1e-12);
        }
    }

    #[test]
    fn a_middle_far_above_makes_the_long_way_round() {
        // Quarter points of a unit circle: start (1,0), middle (0,1), end (-1,0) is a half
        // circle; the middle at (0,-1) goes the other way.
        let path = ArcPath::through(
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(0.0, 1.0, 0.0),
            Point3::new(-1.0, 0.0, 0.0),
        );
        assert!((path.length_m() - std::f64::consts::PI).abs() < 1e-12);
        assert!(close(
            &path.point_at(std::f64::consts::FRAC_PI_2),
            &Point3::new(0.0, 1.0, 0.0)
        ));
        let path = ArcPath::through(
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(0.0, -1.0, 0.0),
            Point3::new(0.0, 1.0, 0.0),
        );
        // Three quarters of the circle, through (0,-1) and (-1,0).
        assert!((path.length_m() - 1.5 * std::f64::consts::PI).abs() < 1e-12);
        assert!(close(
            &path.point_at(std::f64::consts::PI),
            &Point3::new(-1.0, 0.0, 0.0)
        ));
    }

    #[test]
    fn collinear_points_give_a_straight_line() {
        let (a, m, c) = (
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(0.1, 0.1, 0.1),
            Point3::new(0.3, 0.3, 0.3),
        );
        let path = ArcPath::through(a, m, c);
        assert!(matches!(path, ArcPath::Polyline { .. }));
        assert!((path.length_m() - (c - a).norm()).abs() < 1e-12);
        assert!(close(
            &path.point_at(path.length_m() / 2.0),
            &Point3::new(0.15, 0.15, 0.15)
        ));
        assert!(path.radius_m().is_infinite());
        // Coincident points and NaN: no panic, finite or NaN lengths only.
        let p = Point3::new(0.2, 0.2, 0.2);
        let path = ArcPath::through(p, p, p);
        assert_eq!(path.length_m(), 0.0);
        assert!(close(&path.point_at(1.0), &p));
        let path = ArcPath::through(p, Point3::new(f64::NAN, 0.0, 0.0), p);
        assert!(path.length_m().is_nan());
    }
}
