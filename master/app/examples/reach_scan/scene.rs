//! The candidate placements, the bodies and the targets on them.

use super::*;

/// One candidate robot base placement.
#[derive(Clone)]
pub(crate) struct Placement {
    pub(crate) label: String,
    pub(crate) bed_from_robot_base: Isometry3<f64>,
}

impl Placement {
    /// At `(x, y, z)` in the bed frame, its x axis facing [`FACE_AT`].
    pub(crate) fn facing(kind: &str, x: f64, y: f64, z: f64) -> Placement {
        let yaw = (FACE_AT[1] - y).atan2(FACE_AT[0] - x);
        Placement {
            label: format!(
                "{kind} ({x:+.2},{y:+.2},{z:+.2}) yaw {:+4.0}",
                yaw.to_degrees()
            ),
            bed_from_robot_base: Isometry3::from_parts(
                Translation3::new(x, y, z),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
            ),
        }
    }
}

/// The candidates: the current placement first, then beside the bed (both sides), at the
/// head end and diagonal near a shoulder.
pub(crate) fn placements() -> Vec<Placement> {
    let current = default_bed_from_robot_base();
    let (t, yaw) = (
        current.translation.vector,
        current.rotation.euler_angles().2,
    );
    let mut out = vec![Placement {
        label: format!(
            "CURRENT ({:+.2},{:+.2},{:+.2}) yaw {:+4.0}",
            t.x,
            t.y,
            t.z,
            yaw.to_degrees()
        ),
        bed_from_robot_base: current,
    }];
    let heights = [-0.1, 0.0, 0.1, 0.2, 0.3];
    for side in [1.0, -1.0] {
        let kind = if side > 0.0 { "left " } else { "right" };
        for x in [0.45, 0.55, 0.65, 0.75] {
            for y in [-0.3, -0.15, 0.0, 0.15, 0.3, 0.45] {
                for z in heights {
                    out.push(Placement::facing(kind, side * x, y, z));
                }
            }
        }
    }
    // Lower than the heights above: does a lower cart help the near flank?
    for x in [0.55, 0.75] {
        for y in [0.0, 0.3] {
            for z in [-0.3, -0.2] {
                out.push(Placement::facing("low  ", x, y, z));
            }
        }
    }
    for (x, y) in [(0.0, 1.05), (0.0, 1.2), (0.3, 1.05), (-0.3, 1.05)] {
        for z in heights {
            out.push(Placement::facing("head ", x, y, z));
        }
    }
    for (x, y) in [(0.5, 0.7), (0.6, 0.9), (-0.5, 0.7), (-0.6, 0.9)] {
        for z in heights {
            out.push(Placement::facing("diag ", x, y, z));
        }
    }
    out
}

/// The bodies: the default patient and four of other sizes.
pub(crate) fn bodies() -> Vec<(&'static str, BodyMesh)> {
    let p = |gender, age, muscle, weight, height| BodyParams {
        gender,
        age,
        muscle,
        weight,
        height,
        proportions: 0.5,
    };
    [
        ("default", BodyParams::default()),
        ("small woman", p(0.0, 0.5, 0.3, 0.3, 0.1)),
        ("large man", p(1.0, 0.6, 0.6, 0.9, 0.8)),
        ("tall thin man", p(1.0, 0.4, 0.5, 0.2, 1.0)),
        ("heavy short woman", p(0.0, 0.7, 0.3, 1.0, 0.3)),
    ]
    .into_iter()
    .map(|(name, params)| (name, synthesize(&params).unwrap()))
    .collect()
}

/// A target on a body: its landmark, true point and outward unit normal, bed frame.
pub(crate) struct Target<'a> {
    pub(crate) landmark: &'a ModelLandmark,
    pub(crate) point_in_bed: Point3<f64>,
    pub(crate) outward_in_bed: Vector3<f64>,
}

pub(crate) fn targets<'a>(
    landmarks: &'a [ModelLandmark],
    body: &BodyMesh,
) -> Vec<Option<Target<'a>>> {
    landmarks
        .iter()
        .map(|landmark| {
            let point_in_bed = landmark.position_on_original_mesh(&body.vertices_m).ok()?;
            let [a, b, c] = landmark
                .triangle_original
                .map(|i| body.vertices_m[i as usize]);
            let reference = (b - a).cross(&(c - a));
            let outward_in_bed =
                body.outward_normal_near(&point_in_bed, &reference, NORMAL_RADIUS_M)?;
            Some(Target {
                landmark,
                point_in_bed,
                outward_in_bed,
            })
        })
        .collect()
}
