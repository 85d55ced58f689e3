//! Where the arm can take the probe, as far as the console knows before the ambulance's own
//! inverse-kinematics check: a [`ReachModel`] the planner asks about every pose of a
//! candidate path. [`ReachShell`] is a kinematics-free model of a 7-DoF arm with a
//! spherical shoulder and wrist (the KUKA iiwa 7 by default); a console holding the arm's
//! full kinematics can implement the trait with real inverse kinematics instead.

use nalgebra::{Isometry3, Point3, Vector3};

/// Whether the arm can place the probe tip at a pose. Called along a path in order, so an
/// implementation may warm-start each solve from the last (hence `&mut self`).
pub trait ReachModel {
    /// Whether `robot_base_from_probe_tip` is reachable.
    fn reaches(&mut self, robot_base_from_probe_tip: &Isometry3<f64>) -> bool;

    /// Called before the poses of a new candidate path, which start again at the probe's
    /// current pose (a warm-started solver goes back to the arm's current joints).
    fn restart(&mut self) {}
}

/// A reach model from the arm's geometry: the wrist centre (the probe tip moved back
/// along its axis by the tool and last link) must lie between `min_m` and `max_m` from the
/// shoulder, and the probe tip inside the workspace box.
#[derive(Debug, Clone, PartialEq)]
pub struct ReachShell {
    /// The shoulder (joints 1-2 intersection), robot base frame, metres.
    pub shoulder_m: Point3<f64>,
    /// Probe tip to wrist centre along the probe axis, metres.
    pub tip_to_wrist_m: f64,
    /// Least shoulder-to-wrist distance (the elbow's folding limit plus a margin), metres.
    pub min_m: f64,
    /// Greatest shoulder-to-wrist distance (the arm nearly straight), metres.
    pub max_m: f64,
    /// Lower corner of the workspace box, robot base frame, metres.
    pub workspace_min_m: [f64; 3],
    /// Upper corner of the workspace box, robot base frame, metres.
    pub workspace_max_m: [f64; 3],
}

impl Default for ReachShell {
    /// The iiwa 7 (shoulder 0.34 m above the base, upper arm and forearm 0.40 m each,
    /// wrist to flange 0.126 m) with the 0.16 m probe tool; the elbow's 120-degree limit
    /// keeps the wrist at least 0.40 m from the shoulder, 0.45 m with margin, and a nearly
    /// straight arm reaches 0.78 m. The workspace box is the ambulance's default envelope.
    fn default() -> Self {
        ReachShell {
            shoulder_m: Point3::new(0.0, 0.0, 0.34),
            tip_to_wrist_m: 0.126 + 0.16,
            min_m: 0.45,
            max_m: 0.78,
            workspace_min_m: [-0.2, -0.8, -0.1],
            workspace_max_m: [1.0, 0.8, 0.9],
        }
    }
}

impl ReachModel for ReachShell {
    fn reaches(&mut self, pose: &Isometry3<f64>) -> bool {
        let tip = Point3::from(pose.translation.vector);
        let inside = (0..3).all(|k| {
            matches!(
                (self.workspace_min_m.get(k), self.workspace_max_m.get(k)),
                (Some(lo), Some(hi)) if (*lo..=*hi).contains(&tip[k])
            )
        });
        let wrist = tip - pose.rotation * Vector3::z() * self.tip_to_wrist_m;
        let distance = (wrist - self.shoulder_m).norm();
        inside && distance >= self.min_m && distance <= self.max_m
    }
}
