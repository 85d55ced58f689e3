//! The home pose of a placement, its joint margins, and what the arm at home hides from
//! the cameras or hits.

use super::*;

/// Degrees left to each joint's limit.
pub(crate) fn margins_deg(q: &[f64; JOINTS]) -> [f64; JOINTS] {
    std::array::from_fn(|j| (JOINT_LIMITS_RAD[j] - q[j].abs()).to_degrees())
}

/// The home pose for a placement: which home, its joints, or `None` if none is valid.
///
/// The probe points down with its array along the patient's left (bed +x), the protocol's
/// default in-plane orientation (`ProbeOrientation::Across`), so a landing starts without
/// a half turn about the probe axis, which would sweep joint 7 towards its ±175° stop; only
/// where no such home is valid is the array turned the other way. Each is solved from
/// seeds in the arm's usual elbow-up shape and its mirror through the base axis (joint 1
/// turned half a turn, joints 2, 4 and 6 negated), keeping the one with the widest least
/// joint margin.
pub(crate) fn solve_home(
    arm: &Arm,
    robot_base_from_bed: &Isometry3<f64>,
) -> Option<(&'static str, [f64; JOINTS])> {
    let over_centre = robot_base_from_bed * Point3::new(0.0, 0.0, HOME_HEIGHT_M);
    let towards = Vector3::new(over_centre.x, over_centre.y, 0.0)
        .try_normalize(1e-9)
        .unwrap_or(Vector3::x());
    let in_front = Point3::from(towards * HOME_REACH_M + Vector3::z() * over_centre.z);
    let patients_left = robot_base_from_bed.rotation * Vector3::x();
    let wrap = |a: f64| (a + PI).rem_euclid(2.0 * PI) - PI;
    for (which, point) in [("centre", over_centre), ("front ", in_front)] {
        let a1 = point.y.atan2(point.x);
        let flips = [0.0, PI].map(|flip| {
            // Probe z down, probe x along `towards` (or against it).
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a1 + flip)
                * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI)
        });
        let (along_left, against_left): (Vec<_>, Vec<_>) = flips
            .into_iter()
            .partition(|rotation| (rotation * Vector3::x()).dot(&patients_left) >= 0.0);
        for rotations in [along_left, against_left] {
            let mut best: Option<([f64; JOINTS], f64)> = None;
            for rotation in rotations {
                let pose = Isometry3::from_parts(Translation3::from(point.coords), rotation);
                for [q2, q4, q6] in [
                    [HOME_RAD[1], HOME_RAD[3], HOME_RAD[5]],
                    [0.475, -1.506, 1.161],
                    [0.8, -1.2, 1.0],
                ] {
                    for seed in [
                        [a1, q2, 0.0, q4, 0.0, q6, 0.0],
                        [wrap(a1 + PI), -q2, 0.0, -q4, 0.0, -q6, 0.0],
                    ] {
                        let Ok(solution) = arm.solve_probe_tip(&pose, &seed) else {
                            continue;
                        };
                        if arm.near_limit(&solution.q).is_some() {
                            continue;
                        }
                        let least = margins_deg(&solution.q)
                            .into_iter()
                            .fold(f64::INFINITY, f64::min);
                        if best.is_none_or(|(_, b)| least > b) {
                            best = Some((solution.q, least));
                        }
                    }
                }
            }
            if let Some((q, _)) = best {
                return Some((which, q));
            }
        }
    }
    None
}

/// The closest distance between segments `p0-p1` and `q0-q1`.
pub(crate) fn segment_distance(
    p0: &Point3<f64>,
    p1: &Point3<f64>,
    q0: &Point3<f64>,
    q1: &Point3<f64>,
) -> f64 {
    let (d1, d2, r) = (p1 - p0, q1 - q0, p0 - q0);
    let (a, e, f) = (d1.dot(&d1), d2.dot(&d2), d2.dot(&r));
    let (c, b) = (d1.dot(&r), d1.dot(&d2));
    let denom = a * e - b * b;
    let mut s = if denom > 1e-12 {
        ((b * f - c * e) / denom).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let mut t = if e > 1e-12 { (b * s + f) / e } else { 0.0 };
    if t < 0.0 {
        t = 0.0;
        s = if a > 1e-12 {
            (-c / a).clamp(0.0, 1.0)
        } else {
            0.0
        };
    } else if t > 1.0 {
        t = 1.0;
        s = if a > 1e-12 {
            ((b - c) / a).clamp(0.0, 1.0)
        } else {
            0.0
        };
    }
    ((p0 + d1 * s) - (q0 + d2 * t)).norm()
}

/// Shares of `skin_in_bed` the arm at `q` hides from camera 0, camera 1 and both.
pub(crate) fn hidden_shares(
    q: &[f64; JOINTS],
    bed_from_robot_base: &Isometry3<f64>,
    skin_in_bed: &[Point3<f64>],
) -> [f64; 3] {
    let links = link_points_in_robot_base(q).map(|p| bed_from_robot_base * p);
    let hidden_from = |eye: &Point3<f64>, point: &Point3<f64>| {
        links
            .windows(2)
            .any(|w| segment_distance(eye, point, &w[0], &w[1]) < LINK_RADIUS_M)
    };
    let eyes = DEFAULT_EYES_IN_BED.map(Point3::from);
    let mut counts = [0usize; 3];
    for point in skin_in_bed {
        let h = [hidden_from(&eyes[0], point), hidden_from(&eyes[1], point)];
        counts[0] += usize::from(h[0]);
        counts[1] += usize::from(h[1]);
        counts[2] += usize::from(h[0] && h[1]);
    }
    counts.map(|c| c as f64 / skin_in_bed.len().max(1) as f64)
}

/// Whether a link of the arm at `q` (shoulder to flange, as capsules of the links' radius)
/// reaches into the bed.
pub(crate) fn hits_bed(q: &[f64; JOINTS], bed_from_robot_base: &Isometry3<f64>) -> bool {
    let links = link_points_in_robot_base(q).map(|p| bed_from_robot_base * p);
    let half = Vector3::new(BED_HALF_WIDTH_M, BED_HALF_LENGTH_M, BED_THICKNESS_M / 2.0);
    let centre = Vector3::new(0.0, 0.0, -BED_THICKNESS_M / 2.0);
    links.windows(2).skip(1).any(|w| {
        (0..=20).any(|k| {
            let p = w[0] + (w[1] - w[0]) * (f64::from(k) / 20.0);
            let d = p.coords - centre;
            let outside = Vector3::new(
                (d.x.abs() - half.x).max(0.0),
                (d.y.abs() - half.y).max(0.0),
                (d.z.abs() - half.z).max(0.0),
            );
            outside.norm() < LINK_RADIUS_M
        })
    })
}
