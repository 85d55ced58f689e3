//! The clearance oracle: how far a point, or the probe as a body, is from everything the
//! console knows the arm must not touch: the fitted torso model's triangles and the live
//! cloud's points (each point a small sphere, since the cloud samples the surface only every
//! voxel), all in the robot base frame. A uniform grid makes each query touch only the
//! cells near it; distances beyond a cap are reported as the cap.
//!
//! [`min_plan_clearance_m`] measures a finished [`Plan`] the way the ambulance executes it
//! (straight chords between waypoints, poses interpolated linearly and by slerp), so a test
//! can hold any plan against a *true* surface mesh.

use nalgebra::{Isometry3, Point3, Vector3};
use teleecho_geometry::closest_on_triangle;
use teleecho_protocol::Plan;

use super::grid::Grid;
use super::pose::isometry_from_pose;

/// Default grid cell side, metres: a few triangles or cloud voxels per cell.
pub const DEFAULT_CELL_M: f64 = 0.02;

/// The probe as a body: a union of spheres fixed in the `probe_tip` frame (z out of the
/// face into the patient, x along the transducer array), metres.
#[derive(Debug, Clone, PartialEq)]
pub struct ProbeBody {
    /// Sphere centres in the `probe_tip` frame and radii, metres.
    pub spheres: Vec<(Vector3<f64>, f64)>,
}

impl Default for ProbeBody {
    /// The simulated linear probe (docs/frames.md: 40 mm face along x) and its F/T sensor:
    /// five 10 mm spheres along the array, centred 7 mm behind the face (they cover its
    /// corners at x = ±20 mm and stand 3 mm proud of it), two 13 mm spheres at the face's
    /// shoulders, and a 22 mm shaft from 30 mm to 130 mm behind the face (the housing and
    /// the sensor).
    fn default() -> Self {
        let mut spheres: Vec<(Vector3<f64>, f64)> = [-0.015, -0.0075, 0.0, 0.0075, 0.015]
            .iter()
            .map(|&x| (Vector3::new(x, 0.0, -0.007), 0.01))
            .collect();
        spheres.push((Vector3::new(-0.01, 0.0, -0.018), 0.013));
        spheres.push((Vector3::new(0.01, 0.0, -0.018), 0.013));
        for k in 0..=10 {
            spheres.push((Vector3::new(0.0, 0.0, -0.03 - 0.01 * f64::from(k)), 0.022));
        }
        ProbeBody { spheres }
    }
}

impl ProbeBody {
    /// A capsule along the probe axis: spheres of `radius_m` from the tip back for
    /// `length_m`, at most half a radius apart (at most 64).
    pub fn capsule(radius_m: f64, length_m: f64) -> ProbeBody {
        let radius = if radius_m.is_finite() {
            radius_m.max(0.0)
        } else {
            0.0
        };
        let length = if length_m.is_finite() {
            length_m.max(0.0)
        } else {
            0.0
        };
        let n = ((length / (radius / 2.0).max(1e-3)).ceil() as usize).min(63);
        let spheres = (0..=n)
            .map(|i| {
                let back = if n == 0 {
                    0.0
                } else {
                    length * i as f64 / n as f64
                };
                (Vector3::new(0.0, 0.0, -back), radius)
            })
            .collect();
        ProbeBody { spheres }
    }

    /// Whether every centre and radius is finite and every radius non-negative.
    pub fn is_valid(&self) -> bool {
        !self.spheres.is_empty()
            && self
                .spheres
                .iter()
                .all(|(c, r)| c.iter().all(|v| v.is_finite()) && r.is_finite() && *r >= 0.0)
    }
}

/// What the probe must not touch: triangles (a fitted model or a true surface mesh) and
/// points (the live cloud, each a sphere of `point_radius_m`), robot base frame, metres.
/// Non-finite vertices or points, and triangles that name a missing or non-finite vertex,
/// are left out.
#[derive(Debug, Clone)]
pub struct ObstacleSet {
    vertices_m: Vec<Point3<f64>>,
    triangles: Vec<[u32; 3]>,
    points_m: Vec<Point3<f64>>,
    point_radius_m: f64,
    grid: Option<Grid>,
}

impl ObstacleSet {
    /// An obstacle set from a mesh (`vertices_m`, `triangles`) and cloud points, binned in
    /// cells of `cell_m` (see [`DEFAULT_CELL_M`]). Either part may be empty. A negative or
    /// non-finite `point_radius_m` counts as 0.
    pub fn new(
        vertices_m: &[Point3<f64>],
        triangles: &[[u32; 3]],
        points_m: &[Point3<f64>],
        point_radius_m: f64,
        cell_m: f64,
    ) -> ObstacleSet {
        let finite = |p: &Point3<f64>| p.coords.iter().all(|v| v.is_finite());
        let triangles: Vec<[u32; 3]> = triangles
            .iter()
            .filter(|t| {
                t.iter()
                    .all(|&i| vertices_m.get(i as usize).is_some_and(finite))
            })
            .copied()
            .collect();
        let points_m: Vec<Point3<f64>> = points_m.iter().filter(|p| finite(p)).copied().collect();
        let point_radius_m = if point_radius_m.is_finite() {
            point_radius_m.max(0.0)
        } else {
            0.0
        };
        let vertices_m = vertices_m.to_vec();
        let n_tri = triangles.len();
        let cell_m = if cell_m.is_finite() && cell_m > 0.0 {
            cell_m
        } else {
            DEFAULT_CELL_M
        };
        let grid = Grid::build(n_tri + points_m.len(), cell_m, |i| {
            if i < n_tri {
                let [a, b, c] = triangle_points(&vertices_m, &triangles[i]);
                (a.inf(&b).inf(&c), a.sup(&b).sup(&c))
            } else {
                let p = points_m[i - n_tri];
                let r = Vector3::repeat(point_radius_m);
                (p - r, p + r)
            }
        });
        ObstacleSet {
            vertices_m,
            triangles,
            points_m,
            point_radius_m,
            grid,
        }
    }

    /// A mesh alone (e.g. the true patient surface in a test), default cells.
    pub fn from_mesh(vertices_m: &[Point3<f64>], triangles: &[[u32; 3]]) -> ObstacleSet {
        ObstacleSet::new(vertices_m, triangles, &[], 0.0, DEFAULT_CELL_M)
    }

    /// Whether there is nothing to avoid.
    pub fn is_empty(&self) -> bool {
        self.grid.is_none()
    }

    /// Distance from `point_m` to the nearest obstacle surface, metres, or `cap_m` if
    /// nothing lies closer. Inside a cloud point's sphere the distance is 0. `cap_m` for a
    /// non-finite point.
    pub fn distance_m(&self, point_m: &Point3<f64>, cap_m: f64) -> f64 {
        let Some(grid) = &self.grid else {
            return cap_m;
        };
        if !point_m.coords.iter().all(|v| v.is_finite()) {
            return cap_m;
        }
        let n_tri = self.triangles.len();
        grid.nearest(point_m, cap_m, |i| {
            let i = i as usize;
            if i < n_tri {
                let [a, b, c] = triangle_points(&self.vertices_m, &self.triangles[i]);
                (closest_on_triangle(point_m, &a, &b, &c) - point_m).norm()
            } else {
                self.points_m.get(i - n_tri).map_or(f64::INFINITY, |q| {
                    ((q - point_m).norm() - self.point_radius_m).max(0.0)
                })
            }
        })
    }

    /// The probe body's clearance at `robot_base_from_probe_tip`: the least distance from
    /// any of its spheres' surfaces to an obstacle, metres (negative when it penetrates),
    /// capped at `cap_m`.
    pub fn probe_clearance_m(
        &self,
        probe: &ProbeBody,
        robot_base_from_probe_tip: &Isometry3<f64>,
        cap_m: f64,
    ) -> f64 {
        // Each sphere's query stops at once when the grid's empty-ring bound exceeds the
        // cap, so spheres far from everything cost a lookup each.
        probe
            .spheres
            .iter()
            .map(|(c, r)| {
                let centre = robot_base_from_probe_tip * Point3::from(*c);
                self.distance_m(&centre, cap_m + r) - r
            })
            .fold(cap_m, f64::min)
    }
}

/// The least clearance of `probe` along the whole free path of `plan` against
/// `obstacles`, sampled as the ambulance executes it (linear position, slerped rotation
/// between waypoints) at least every `step_m` metres and 0.05 rad, metres, capped at
/// `cap_m`. `cap_m` for a plan without waypoints.
pub fn min_plan_clearance_m(
    plan: &Plan,
    obstacles: &ObstacleSet,
    probe: &ProbeBody,
    step_m: f64,
    cap_m: f64,
) -> f64 {
    let step_m = if step_m.is_finite() && step_m > 1e-4 {
        step_m
    } else {
        0.005
    };
    let poses: Vec<Isometry3<f64>> = plan
        .waypoints
        .iter()
        .map(|w| isometry_from_pose(&w.robot_base_from_probe_tip))
        .collect();
    let mut least = match poses.first() {
        Some(first) => obstacles.probe_clearance_m(probe, first, cap_m),
        None => return cap_m,
    };
    for pair in poses.windows(2) {
        let [a, b] = pair else { continue };
        let length = (b.translation.vector - a.translation.vector).norm();
        let angle = a.rotation.angle_to(&b.rotation);
        let steps = ((length / step_m).max(angle / 0.05).ceil()).clamp(1.0, 1e5) as usize;
        for i in 1..=steps {
            let pose = a.lerp_slerp(b, i as f64 / steps as f64);
            least = least.min(obstacles.probe_clearance_m(probe, &pose, cap_m));
        }
    }
    least
}

fn triangle_points(vertices: &[Point3<f64>], t: &[u32; 3]) -> [Point3<f64>; 3] {
    let get = |i: u32| {
        vertices
            .get(i as usize)
            .copied()
            .unwrap_or(Point3::new(f64::NAN, f64::NAN, f64::NAN))
    };
    [get(t[0]), get(t[1]), get(t[2])]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute(
        set_v: &[Point3<f64>],
        tris: &[[u32; 3]],
        pts: &[Point3<f64>],
        r: f64,
        p: &Point3<f64>,
    ) -> f64 {
        let t = tris.iter().map(|t| {
            let [a, b, c] = triangle_points(set_v, t);
            (closest_on_triangle(p, &a, &b, &c) - p).norm()
        });
        let q = pts.iter().map(|q| ((q - p).norm() - r).max(0.0));
        t.chain(q).fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn grid_distance_matches_brute_force() {
        // A bumpy sheet of triangles plus scattered points.
        let n = 12;
        let mut v = Vec::new();
        for j in 0..n {
            for i in 0..n {
                let (x, y) = (i as f64 * 0.03, j as f64 * 0.03);
                v.push(Point3::new(x, y, 0.02 * (7.0 * x).sin() * (5.0 * y).cos()));
            }
        }
        let mut t = Vec::new();
        for j in 0..n - 1 {
            for i in 0..n - 1 {
                let k = (j * n + i) as u32;
                t.push([k, k + 1, k + n as u32 + 1]);
                t.push([k, k + n as u32 + 1, k + n as u32]);
            }
        }
        let pts: Vec<_> = (0..40)
            .map(|k| {
                Point3::new(
                    0.01 * k as f64,
                    0.3 - 0.005 * k as f64,
                    0.05 + 0.001 * k as f64,
                )
            })
            .collect();
        let set = ObstacleSet::new(&v, &t, &pts, 0.004, 0.02);
        for k in 0..200 {
            let f = k as f64;
            let p = Point3::new(
                (f * 0.37).sin() * 0.4 + 0.15,
                (f * 0.71).cos() * 0.4 + 0.15,
                (f * 0.13).sin() * 0.15,
            );
            let want = brute(&v, &t, &pts, 0.004, &p).min(0.1);
            let got = set.distance_m(&p, 0.1);
            assert!(
                (want - got).abs() < 1e-12,
                "at {p:?}: grid {got}, brute {want}"
            );
        }
    }

    #[test]
    fn probe_clearance_accounts_for_its_extent() {
        let v = [
            Point3::new(-1.0, -1.0, 0.0),
            Point3::new(1.0, -1.0, 0.0),
            Point3::new(0.0, 1.0, 0.0),
        ];
        let set = ObstacleSet::from_mesh(&v, &[[0, 1, 2]]);
        let probe = ProbeBody::capsule(0.02, 0.12);
        // Pointing down 0.1 m above the plane: the tip sphere is 0.08 m clear.
        let down = Isometry3::new(
            Vector3::new(0.0, 0.0, 0.1),
            Vector3::x() * std::f64::consts::PI,
        );
        assert!((set.probe_clearance_m(&probe, &down, 1.0) - 0.08).abs() < 1e-9);
        // Lying flat (axis along x) at the same height: still 0.08 m, the shaft is level.
        let flat = Isometry3::new(
            Vector3::new(0.0, 0.0, 0.1),
            Vector3::y() * std::f64::consts::FRAC_PI_2,
        );
        assert!((set.probe_clearance_m(&probe, &flat, 1.0) - 0.08).abs() < 1e-9);
        // Pointing up: the shaft reaches down 0.12 m, through the plane.
        let up = Isometry3::translation(0.0, 0.0, 0.1);
        assert!(set.probe_clearance_m(&probe, &up, 1.0) < 0.0);
        // The default probe, face down 50 mm above the plane: its face spheres stand 3 mm
        // proud of the face.
        let default = ProbeBody::default();
        assert!(default.is_valid());
        let face_down = Isometry3::new(
            Vector3::new(0.0, 0.0, 0.05),
            Vector3::x() * std::f64::consts::PI,
        );
        assert!((set.probe_clearance_m(&default, &face_down, 1.0) - 0.047).abs() < 1e-9);
    }

    #[test]
    fn hostile_inputs_give_numbers_not_panics() {
        let nan = Point3::new(f64::NAN, 0.0, 0.0);
        let set = ObstacleSet::new(
            &[nan, Point3::origin()],
            &[[0, 1, 5], [0, 0, 1]],
            &[nan],
            f64::NAN,
            -1.0,
        );
        assert!(set.is_empty());
        assert_eq!(set.distance_m(&Point3::origin(), 0.3), 0.3);
        let set = ObstacleSet::new(
            &[],
            &[],
            &[Point3::origin(), Point3::new(5e3, 0.0, 0.0)],
            0.0,
            0.02,
        );
        assert!((set.distance_m(&Point3::new(0.0, 0.0, 0.05), 1.0) - 0.05).abs() < 1e-12);
        assert_eq!(set.distance_m(&nan, 0.2), 0.2);
    }
}
