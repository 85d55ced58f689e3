//! Initial alignment from the cloud alone.
//!
//! The robot base relates to the bed by a turn about z, so only the yaw and a translation
//! are unknown. The cloud's dominant horizontal axis (principal component of the points'
//! xy) is the body's long axis; the model's y axis (towards the head) is laid along it
//! both ways (head one end or the other), and the caller keeps whichever candidate ICP
//! fits best. Should the cloud be nearly round in xy, the two perpendicular yaws are
//! tried too. The translation puts the model's front vertex over its own centre onto the
//! cloud's surface over the cloud's centre (median height of the points nearby).

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use super::cloud::PreparedCloud;

/// Where the fit starts.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum InitialGuess {
    /// From the cloud alone (no click).
    #[default]
    Auto,
    /// A point on the skin over the torso's centre, robot base frame (e.g. clicked by the
    /// operator); the yaw still comes from the cloud.
    Point(Point3<f64>),
    /// A full `robot_base_from_model` pose: the only candidate tried.
    Pose(Isometry3<f64>),
}

/// Radius around the centre whose points give the surface height, metres.
const CENTRE_RADIUS_M: f64 = 0.08;
/// Below this ratio of the xy principal variances the long axis is ambiguous.
const MIN_AXIS_RATIO: f64 = 1.5;
/// Model vertices whose normal z exceeds this count as the front.
const FRONT_UP: f64 = 0.5;

/// Candidate `robot_base_from_model` poses, best guess first.
pub(crate) fn candidates(
    mean_m: &[Point3<f64>],
    normals_m: &[nalgebra::Vector3<f64>],
    cloud: &PreparedCloud,
    guess: &InitialGuess,
) -> Vec<Isometry3<f64>> {
    if let InitialGuess::Pose(pose) = guess {
        return vec![*pose];
    }
    let points = cloud.points();
    let n = points.len().max(1) as f64;
    let centre = points
        .iter()
        .map(|p| p.coords.xy())
        .sum::<nalgebra::Vector2<f64>>()
        / n;
    let (mut cxx, mut cxy, mut cyy) = (0.0, 0.0, 0.0);
    for p in points {
        let d = p.coords.xy() - centre;
        cxx += d.x * d.x;
        cxy += d.x * d.y;
        cyy += d.y * d.y;
    }
    let axis_angle = 0.5 * (2.0 * cxy).atan2(cxx - cyy);
    let half_trace = 0.5 * (cxx + cyy);
    let root = (0.25 * (cxx - cyy).powi(2) + cxy * cxy).sqrt();
    let ratio = (half_trace + root) / (half_trace - root).max(1e-12);
    // Yaw that turns the model's +y onto the axis direction.
    let yaw = axis_angle - std::f64::consts::FRAC_PI_2;
    let mut yaws = vec![yaw, yaw + std::f64::consts::PI];
    if ratio < MIN_AXIS_RATIO {
        yaws.push(yaw + std::f64::consts::FRAC_PI_2);
        yaws.push(yaw - std::f64::consts::FRAC_PI_2);
    }

    let cloud_ref = match guess {
        InitialGuess::Point(p) => *p,
        _ => Point3::new(centre.x, centre.y, surface_height(points, centre)),
    };
    let model_ref = model_reference(mean_m, normals_m);
    yaws.into_iter()
        .map(|yaw| {
            let rotation = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw);
            let t = cloud_ref - rotation * model_ref;
            Isometry3::from_parts(Translation3::from(t), rotation)
        })
        .collect()
}

/// Median z of the points within [`CENTRE_RADIUS_M`] of `centre` in xy (all points if
/// none are that close).
fn surface_height(points: &[Point3<f64>], centre: nalgebra::Vector2<f64>) -> f64 {
    let mut near: Vec<f64> = points
        .iter()
        .filter(|p| (p.coords.xy() - centre).norm() < CENTRE_RADIUS_M)
        .map(|p| p.z)
        .collect();
    if near.is_empty() {
        near = points.iter().map(|p| p.z).collect();
    }
    teleecho_geometry::stats::quantile(&near, 0.5).unwrap_or(0.0)
}

/// The model's front vertex nearest (in xy) its centroid: the point laid onto the cloud's
/// surface over the cloud's centre.
fn model_reference(mean_m: &[Point3<f64>], normals_m: &[nalgebra::Vector3<f64>]) -> Point3<f64> {
    let n = mean_m.len().max(1) as f64;
    let centroid = mean_m.iter().map(|p| p.coords).sum::<Vector3<f64>>() / n;
    mean_m
        .iter()
        .zip(normals_m)
        .filter(|(_, nv)| nv.z > FRONT_UP)
        .map(|(p, _)| *p)
        .min_by(|a, b| {
            let da = (a.coords.xy() - centroid.xy()).norm_squared();
            let db = (b.coords.xy() - centroid.xy()).norm_squared();
            da.total_cmp(&db)
        })
        .unwrap_or(Point3::from(centroid))
}
