//! The exam targets: each a rule on the anatomical landmarks of the mean shape, projected
//! onto the mean mesh along a ray and frozen as a [`ModelLandmark`].
//!
//! Lengths scale with the body: `S` is the sternum length (notch to xiphoid), `A` the
//! xiphoid-to-navel distance, `W` the chest half-width (mid-axillary lines at the xiphoid
//! level). The BLUE points use Lichtenstein's hands (BLUE protocol, Ma et al.'s reference
//! [5]): two hands of the patient's size, the upper one's little finger along the clavicle
//! and its fingertips at the midline, the lower one below it; a hand is taken as `0.5 S`
//! broad and `1.1 S` long (8.5 cm and 19 cm on a 17 cm sternum). Model frame: y towards
//! the head, x to the patient's left, z up from the bed; a rule names a point and a ray
//! (straight down onto the front, or horizontal inwards onto a flank) and the target is
//! the first surface the ray meets.
//!
//! The torso is cropped with the arms off, which leaves each flank open where the arm lay
//! against it (on MakeHuman bodies from about half the chest side's height up), so a flank
//! ray at its nominal height can pass through that opening, or graze its lower edge, on
//! some mean shapes. A flank target needs skin all round it, where the probe's face and
//! the landing's patch (40 mm square) lie: a flank ray that meets nothing, or meets the
//! torso within [`FLANK_PATCH_ROOM_M`] of the opening's edge, is lowered towards the bed
//! (further posterior on the same axillary line, as clinicians slide the probe under an
//! arm that lies against the chest) in [`FLANK_STEP_M`] steps, at most
//! [`FLANK_MAX_DROP_M`]; a front ray is never moved. Placed on the opening's edge, the
//! PLAPS points had only 3-4 of the patch's 8 sub-planes on every body and never landed.
//!
//! | target | protocol | rule |
//! |---|---|---|
//! | `fast_ruq` | FAST | right upper quadrant (Morison's pouch): right mid-axillary line (height of the right chest side) at `xiphoid - 0.35 A`, from the right |
//! | `fast_luq` | FAST | left upper quadrant (splenorenal): left posterior axillary line (half the left chest side's height) at `xiphoid - 0.2 A`, from the left |
//! | `fast_subxiphoid` | FAST | pericardial: midline at `xiphoid - 0.2 A`, from above |
//! | `fast_suprapubic` | FAST | midline at `pubis + 0.25 (navel - pubis)`, from above |
//! | `lung_upper_blue_{left,right}` | lung | middle of the upper hand: `notch - 0.5 hand breadth`, `0.45 hand length` from the midline, from above |
//! | `lung_lower_blue_{left,right}` | lung | middle of the lower palm: `notch - 1.5 hand breadths`, `0.7 hand length` from the midline (at most `0.85 W`), from above |
//! | `lung_plaps_{left,right}` | lung | the lower BLUE point's level on the posterior axillary line (half the chest side's height), from the side |
//! | `cardiac_plax` | cardiac | parasternal long axis: left parasternal, 3rd-4th intercostal space: `notch - 0.55 S`, `0.2 W` left, from above |
//! | `cardiac_psax` | cardiac | parasternal short axis: the same window, `notch - 0.6 S`, `0.2 W` left, from above |
//! | `cardiac_a4c` | cardiac | apical four-chamber: the apex, 5th intercostal space lateral to the mid-clavicular line: xiphoid level, `0.55 W` left, from above |

use nalgebra::{Point3, Vector3};
use teleecho_body::Landmarks;
use teleecho_geometry::line_triangle;

use super::landmarks::{LandmarkError, ModelLandmark, OrientationPrior, Protocol};

/// Where a ray starts from the target's line: far enough to be outside any torso, metres.
const OUTSIDE_M: f64 = 2.0;

/// Step by which a flank ray that met no surface is lowered towards the bed, metres.
const FLANK_STEP_M: f64 = 0.005;

/// Furthest a flank ray is lowered before the target counts as having no surface, metres.
const FLANK_MAX_DROP_M: f64 = 0.06;

/// Least distance from a flank target to the torso mesh's open edge, metres: the corner
/// of the landing's 40 mm patch (28 mm from its centre) plus a few millimetres.
const FLANK_PATCH_ROOM_M: f64 = 0.032;

/// Hao et al. Table 1 (degrees): roll, pitch, yaw as (mean, sd).
const A4C_DEG: [(f64, f64); 3] = [(-36.2, 4.8), (27.8, 5.7), (167.5, 9.4)];
const PLAX_DEG: [(f64, f64); 3] = [(15.8, 6.2), (1.9, 4.9), (45.4, 12.1)];
const PSAX_DEG: [(f64, f64); 3] = [(8.4, 5.2), (-3.6, 4.3), (125.7, 7.1)];

/// The prior for a row of Hao et al. Table 1.
fn prior(deg: [(f64, f64); 3]) -> OrientationPrior {
    let r = f64::to_radians;
    OrientationPrior {
        roll_mean_rad: r(deg[0].0),
        roll_sd_rad: r(deg[0].1),
        pitch_mean_rad: r(deg[1].0),
        pitch_sd_rad: r(deg[1].1),
        yaw_mean_rad: r(deg[2].0),
        yaw_sd_rad: r(deg[2].1),
    }
}

/// One target's rule: a point the ray passes through and its direction.
struct Rule {
    name: &'static str,
    protocol: Protocol,
    through_m: Point3<f64>,
    direction: Vector3<f64>,
    /// Whether the ray may be lowered when it meets nothing (flank rays).
    lowers: bool,
    prior: Option<OrientationPrior>,
}

/// The rules for a body with these landmarks (see the module documentation).
fn rules(a: &Landmarks) -> Result<Vec<Rule>, LandmarkError> {
    if !a
        .named()
        .iter()
        .all(|(_, p)| p.coords.iter().all(|c| c.is_finite()))
    {
        return Err(LandmarkError::Anatomy("a landmark is not finite"));
    }
    let notch = a.sternal_notch_m;
    let xiphoid = a.xiphoid_m;
    let navel = a.navel_m;
    let pubis = a.pubic_symphysis_m;
    if !(notch.y > xiphoid.y && xiphoid.y > navel.y && navel.y > pubis.y) {
        return Err(LandmarkError::Anatomy(
            "notch, xiphoid, navel and pubis must descend along y",
        ));
    }
    let midline_x = (notch.x + xiphoid.x + navel.x + pubis.x) / 4.0;
    let s = notch.y - xiphoid.y;
    let abdomen = xiphoid.y - navel.y;
    let half_width = (a.chest_left_m.x - a.chest_right_m.x) / 2.0;
    if half_width <= 0.0 {
        return Err(LandmarkError::Anatomy(
            "chest left is not left of chest right",
        ));
    }
    let hand_breadth = 0.5 * s;
    let hand_length = 1.1 * s;
    let down = -Vector3::z();
    let from_left = -Vector3::x();
    let from_right = Vector3::x();
    let front = |name, protocol, x_from_midline: f64, y: f64, prior| Rule {
        name,
        protocol,
        through_m: Point3::new(midline_x + x_from_midline, y, 0.0),
        direction: down,
        lowers: false,
        prior,
    };
    let side = |name, protocol, left: bool, y: f64, z: f64| Rule {
        name,
        protocol,
        through_m: Point3::new(midline_x, y, z),
        direction: if left { from_left } else { from_right },
        lowers: true,
        prior: None,
    };
    let posterior_axillary_left_z = 0.5 * a.chest_left_m.z;
    let posterior_axillary_right_z = 0.5 * a.chest_right_m.z;
    let upper_blue_y = notch.y - 0.5 * hand_breadth;
    let lower_blue_y = notch.y - 1.5 * hand_breadth;
    let upper_blue_x = 0.45 * hand_length;
    let lower_blue_x = (0.7 * hand_length).min(0.85 * half_width);
    Ok(vec![
        side(
            "fast_ruq",
            Protocol::Fast,
            false,
            xiphoid.y - 0.35 * abdomen,
            a.chest_right_m.z,
        ),
        side(
            "fast_luq",
            Protocol::Fast,
            true,
            xiphoid.y - 0.2 * abdomen,
            posterior_axillary_left_z,
        ),
        front(
            "fast_subxiphoid",
            Protocol::Fast,
            0.0,
            xiphoid.y - 0.2 * abdomen,
            None,
        ),
        front(
            "fast_suprapubic",
            Protocol::Fast,
            0.0,
            pubis.y + 0.25 * (navel.y - pubis.y),
            None,
        ),
        front(
            "lung_upper_blue_left",
            Protocol::Lung,
            upper_blue_x,
            upper_blue_y,
            None,
        ),
        front(
            "lung_upper_blue_right",
            Protocol::Lung,
            -upper_blue_x,
            upper_blue_y,
            None,
        ),
        front(
            "lung_lower_blue_left",
            Protocol::Lung,
            lower_blue_x,
            lower_blue_y,
            None,
        ),
        front(
            "lung_lower_blue_right",
            Protocol::Lung,
            -lower_blue_x,
            lower_blue_y,
            None,
        ),
        side(
            "lung_plaps_left",
            Protocol::Lung,
            true,
            lower_blue_y,
            posterior_axillary_left_z,
        ),
        side(
            "lung_plaps_right",
            Protocol::Lung,
            false,
            lower_blue_y,
            posterior_axillary_right_z,
        ),
        front(
            "cardiac_plax",
            Protocol::Cardiac,
            0.2 * half_width,
            notch.y - 0.55 * s,
            Some(prior(PLAX_DEG)),
        ),
        front(
            "cardiac_psax",
            Protocol::Cardiac,
            0.2 * half_width,
            notch.y - 0.6 * s,
            Some(prior(PSAX_DEG)),
        ),
        front(
            "cardiac_a4c",
            Protocol::Cardiac,
            0.55 * half_width,
            xiphoid.y,
            Some(prior(A4C_DEG)),
        ),
    ])
}

/// Places every exam target on the mean mesh (`mean_m` with `triangles`, point `i` having
/// original index `original_index[i]`) from the mean shape's anatomical landmarks, and
/// freezes each as triangle + barycentric coordinates. Targets come in the order of the
/// module documentation's table.
pub fn place_exam_targets(
    mean_m: &[Point3<f64>],
    triangles: &[[u32; 3]],
    original_index: &[u32],
    anatomy: &Landmarks,
) -> Result<Vec<ModelLandmark>, LandmarkError> {
    if original_index.len() != mean_m.len() {
        return Err(LandmarkError::PointCount {
            expected: original_index.len(),
            got: mean_m.len(),
        });
    }
    let mut out = Vec::new();
    let drops = if FLANK_STEP_M > 0.0 {
        (FLANK_MAX_DROP_M / FLANK_STEP_M).round() as usize
    } else {
        0
    };
    let open_edges = open_edges(triangles);
    for rule in rules(anatomy)? {
        let tries = if rule.lowers { drops } else { 0 };
        let (triangle, barycentric) = (0..=tries)
            .find_map(|k| {
                let through = rule.through_m - Vector3::z() * (k as f64 * FLANK_STEP_M);
                let origin = through - OUTSIDE_M * rule.direction;
                let hit = first_hit(mean_m, triangles, &origin, &rule.direction, OUTSIDE_M)?;
                let room = || {
                    let at = barycentric_point(mean_m, &hit)?;
                    let edge_m = distance_to_edges(mean_m, &open_edges, &at)?;
                    Some(edge_m >= FLANK_PATCH_ROOM_M)
                };
                (!rule.lowers || room() == Some(true)).then_some(hit)
            })
            .ok_or(LandmarkError::NoSurface(rule.name))?;
        let mut triangle_original = [0u32; 3];
        for (o, &i) in triangle_original.iter_mut().zip(&triangle) {
            *o = *original_index
                .get(i as usize)
                .ok_or(LandmarkError::NoSurface(rule.name))?;
        }
        out.push(ModelLandmark {
            name: rule.name.to_owned(),
            protocol: rule.protocol,
            triangle_original,
            barycentric,
            orientation_prior: rule.prior,
        });
    }
    Ok(out)
}

/// The mesh's open edges (each in exactly one triangle), as vertex pairs.
fn open_edges(triangles: &[[u32; 3]]) -> Vec<[u32; 2]> {
    let mut uses: std::collections::HashMap<[u32; 2], usize> = std::collections::HashMap::new();
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *uses.entry([a.min(b), a.max(b)]).or_default() += 1;
        }
    }
    let mut edges: Vec<[u32; 2]> = uses
        .into_iter()
        .filter(|(_, n)| *n == 1)
        .map(|(e, _)| e)
        .collect();
    edges.sort_unstable();
    edges
}

/// The point a hit names (its triangle's vertices weighted by its barycentric coordinates).
fn barycentric_point(
    points: &[Point3<f64>],
    (triangle, w): &([u32; 3], [f64; 3]),
) -> Option<Point3<f64>> {
    let mut sum = Vector3::zeros();
    for (&i, &wi) in triangle.iter().zip(w) {
        sum += points.get(i as usize)?.coords * wi;
    }
    Some(Point3::from(sum))
}

/// Distance from `p` to the nearest of `edges` (segments between `points`), metres;
/// infinite when there are none, `None` if an edge names a missing point.
fn distance_to_edges(points: &[Point3<f64>], edges: &[[u32; 2]], p: &Point3<f64>) -> Option<f64> {
    let mut best = f64::INFINITY;
    for [a, b] in edges {
        let (a, b) = (points.get(*a as usize)?, points.get(*b as usize)?);
        let ab = b - a;
        let t = ((p - a).dot(&ab) / ab.norm_squared().max(1e-18)).clamp(0.0, 1.0);
        best = best.min((p - (a + ab * t)).norm());
    }
    Some(best)
}

/// The triangle the ray `origin + t direction` (`0 < t <= max_t`) meets first, and the
/// hit's barycentric coordinates on it (Möller-Trumbore, both faces). `max_t` ends the ray
/// at the rule's point (the midline or the bed), so a flank ray that passes through an
/// opening never lands on the far side of the torso.
fn first_hit(
    points: &[Point3<f64>],
    triangles: &[[u32; 3]],
    origin: &Point3<f64>,
    direction: &Vector3<f64>,
    max_t: f64,
) -> Option<([u32; 3], [f64; 3])> {
    let mut best: Option<(f64, [u32; 3], [f64; 3])> = None;
    for t in triangles {
        let (Some(a), Some(b), Some(c)) = (
            points.get(t[0] as usize),
            points.get(t[1] as usize),
            points.get(t[2] as usize),
        ) else {
            continue;
        };
        let Some((dist, w)) = line_triangle(origin, direction, a, b, c) else {
            continue;
        };
        if dist > 0.0 && dist <= max_t && best.is_none_or(|(d, _, _)| dist < d) {
            best = Some((dist, *t, w));
        }
    }
    best.map(|(_, t, w)| (t, w))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A box-like "torso": a grid top at z = 0.2 over x, y in [-0.15, 0.15] x [-0.3, 0.3]
    /// and flat sides, enough for the rays to hit.
    fn slab() -> (Vec<Point3<f64>>, Vec<[u32; 3]>) {
        let mut points = Vec::new();
        let mut triangles = Vec::new();
        // Top and two sides as separate grids: (origin, u axis, v axis).
        let faces = [
            (
                Point3::new(-0.15, -0.3, 0.2),
                Vector3::new(0.3, 0.0, 0.0),
                Vector3::new(0.0, 0.6, 0.0),
            ),
            (
                Point3::new(0.15, -0.3, 0.0),
                Vector3::new(0.0, 0.0, 0.2),
                Vector3::new(0.0, 0.6, 0.0),
            ),
            (
                Point3::new(-0.15, -0.3, 0.0),
                Vector3::new(0.0, 0.6, 0.0),
                Vector3::new(0.0, 0.0, 0.2),
            ),
        ];
        let m = 10;
        for (o, u, v) in faces {
            let base = points.len() as u32;
            for i in 0..=m {
                for j in 0..=m {
                    points.push(o + u * (i as f64 / m as f64) + v * (j as f64 / m as f64));
                }
            }
            for i in 0..m {
                for j in 0..m {
                    let k = base + (i * (m + 1) + j) as u32;
                    let r = (m + 1) as u32;
                    triangles.push([k, k + r, k + r + 1]);
                    triangles.push([k, k + r + 1, k + 1]);
                }
            }
        }
        (points, triangles)
    }

    fn anatomy() -> Landmarks {
        let p = Point3::new;
        Landmarks {
            sternal_notch_m: p(0.0, 0.28, 0.15),
            xiphoid_m: p(0.0, 0.1, 0.2),
            navel_m: p(0.0, -0.1, 0.2),
            pubic_symphysis_m: p(0.0, -0.25, 0.15),
            shoulder_left_m: p(0.18, 0.3, 0.1),
            shoulder_right_m: p(-0.18, 0.3, 0.1),
            chest_left_m: p(0.15, 0.1, 0.1),
            chest_right_m: p(-0.15, 0.1, 0.1),
            waist_left_m: p(0.14, -0.1, 0.1),
            waist_right_m: p(-0.14, -0.1, 0.1),
            hip_left_m: p(0.16, -0.25, 0.08),
            hip_right_m: p(-0.16, -0.25, 0.08),
        }
    }

    #[test]
    fn targets_land_where_their_rules_say() {
        let (points, triangles) = slab();
        let original: Vec<u32> = (0..points.len() as u32).map(|i| i + 1000).collect();
        let targets = place_exam_targets(&points, &triangles, &original, &anatomy()).unwrap();
        assert_eq!(targets.len(), 13);
        let find = |n: &str| {
            let t = targets.iter().find(|t| t.name == n).unwrap();
            t.position_on_model(&original, &points).unwrap()
        };
        let ruq = find("fast_ruq");
        assert!(
            (ruq - Point3::new(-0.15, 0.1 - 0.35 * 0.2, 0.1)).norm() < 1e-9,
            "{ruq}"
        );
        let luq = find("fast_luq");
        assert!(
            (luq - Point3::new(0.15, 0.1 - 0.2 * 0.2, 0.05)).norm() < 1e-9,
            "{luq}"
        );
        let sub = find("fast_subxiphoid");
        assert!((sub - Point3::new(0.0, 0.06, 0.2)).norm() < 1e-9, "{sub}");
        let a4c = find("cardiac_a4c");
        assert!(a4c.x > 0.05 && (a4c.z - 0.2).abs() < 1e-9);
        let upper = find("lung_upper_blue_left");
        let lower = find("lung_lower_blue_left");
        assert!(lower.y < upper.y && lower.x > upper.x);
        assert!((find("lung_upper_blue_right").x + upper.x).abs() < 1e-9);
        for t in &targets {
            let w = t.barycentric;
            assert!(w.iter().all(|&c| (-1e-12..=1.0 + 1e-12).contains(&c)));
            assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            assert_eq!(
                t.orientation_prior.is_some(),
                t.protocol == Protocol::Cardiac
            );
        }
        let prior = targets
            .iter()
            .find(|t| t.name == "cardiac_a4c")
            .unwrap()
            .orientation_prior
            .unwrap();
        assert!((prior.yaw_mean_rad.to_degrees() - 167.5).abs() < 1e-9);
    }

    #[test]
    fn a_flank_ray_through_the_arm_opening_is_lowered_until_the_patch_is_on_skin() {
        let (points, triangles) = slab();
        // Open the left side (x = 0.15) above z = 0.08, as the arm crop does, and raise
        // the left chest side so the LUQ and PLAPS rays (at half its height, 0.09) pass
        // through the opening.
        let open = |t: &[u32; 3]| {
            t.iter()
                .all(|&i| (points[i as usize].x - 0.15).abs() < 1e-9)
                && t.iter().any(|&i| points[i as usize].z > 0.085)
        };
        let kept: Vec<[u32; 3]> = triangles.iter().copied().filter(|t| !open(t)).collect();
        assert!(kept.len() < triangles.len());
        let original: Vec<u32> = (0..points.len() as u32).collect();
        let mut anatomy = anatomy();
        anatomy.chest_left_m.z = 0.18;
        let targets = place_exam_targets(&points, &kept, &original, &anatomy).unwrap();
        let find = |n: &str| {
            let t = targets.iter().find(|t| t.name == n).unwrap();
            t.position_on_model(&original, &points).unwrap()
        };
        // Lowered in 5 mm steps on the same line past the opening's edge (z = 0.08, which
        // the ray first meets at 0.08) to the first height at least FLANK_PATCH_ROOM_M
        // below it: 0.045 (and 45 mm above the side's lower edge); not the far (right)
        // side, which the ray meets through the opening first.
        let luq = find("fast_luq");
        assert!(
            (luq - Point3::new(0.15, 0.1 - 0.2 * 0.2, 0.045)).norm() < 1e-9,
            "{luq}"
        );
        let plaps = find("lung_plaps_left");
        assert!(
            (plaps.x - 0.15).abs() < 1e-9 && (plaps.z - 0.045).abs() < 1e-9,
            "{plaps}"
        );
        // The right side is whole: its PLAPS point stays at half its chest side's height.
        assert!((find("lung_plaps_right").z - 0.05).abs() < 1e-9);
        // The front targets do not move.
        let sub = find("fast_subxiphoid");
        assert!((sub - Point3::new(0.0, 0.06, 0.2)).norm() < 1e-9, "{sub}");
    }

    #[test]
    fn refuses_degenerate_anatomy_and_missing_surface() {
        let (points, triangles) = slab();
        let original: Vec<u32> = (0..points.len() as u32).collect();
        let mut bad = anatomy();
        bad.xiphoid_m.y = 0.5;
        assert!(matches!(
            place_exam_targets(&points, &triangles, &original, &bad),
            Err(LandmarkError::Anatomy(_))
        ));
        assert!(matches!(
            place_exam_targets(&points, &triangles[..10], &original, &anatomy()),
            Err(LandmarkError::NoSurface(_))
        ));
    }
}
