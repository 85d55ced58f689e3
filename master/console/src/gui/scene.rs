//! The 3-D scene from a snapshot: the live cloud (coloured by height or by the cameras'
//! colour), the fitted torso (shaded, semi-transparent), the targets, the probe at its
//! live pose, the haptic cursor, and the planned path coloured by its clearance.

use std::sync::Arc;

use egui::{Color32, Rgba};
use nalgebra::{Isometry3, Point3};
use teleecho_viewport::{LineLayer, MeshLayer, PointLayer, Scene, Sphere, colours_by_height};

use super::snapshot::{Snapshot, TargetStatus};

/// How the cloud is coloured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Colouring {
    /// By height above the bed, in the fitted patient's frame.
    #[default]
    Height,
    /// By the colour the cameras saw (grey when the stream carries none).
    Camera,
}

/// Clearance below which the path is drawn red (the planner's margin), metres.
const CLEARANCE_RED_M: f64 = 0.015;
/// Clearance below which the path is drawn yellow, metres.
const CLEARANCE_YELLOW_M: f64 = 0.03;

/// The cloud's colours for one frame, kept while the frame and the colouring stay.
#[derive(Default)]
pub struct ColourCache {
    key: Option<(u64, Colouring, u64)>,
    colours: Arc<Vec<[u8; 4]>>,
    /// Bumped at every recolouring: the point layer's upload version.
    version: u64,
}

/// The patient's frame in the scene: the fit's model frame, or the scene's own frame
/// before there is a fit.
pub fn world_from_patient(view: &Snapshot) -> Isometry3<f32> {
    view.fit.as_ref().map_or_else(Isometry3::identity, |f| {
        f.robot_base_from_model.cast::<f32>()
    })
}

/// Builds the scene.
pub fn build(
    view: &Snapshot,
    colouring: Colouring,
    cache: &mut ColourCache,
    cursor: Option<(&Isometry3<f64>, bool)>,
) -> Scene {
    let mut scene = Scene::default();
    let patient = world_from_patient(view);
    if let Some(cloud) = &view.cloud {
        let fit_version = view.fit.as_ref().map_or(0, |f| f.version);
        // Height colours follow the fit's frame, but not at every fit: every 30th is
        // enough for a frame that barely moves.
        let key = (cloud.version, colouring, fit_version / 30);
        if cache.key != Some(key) {
            cache.key = Some(key);
            cache.version += 1;
            cache.colours = Arc::new(match (colouring, &cloud.colours) {
                (Colouring::Camera, Some(rgb)) => {
                    rgb.iter().map(|c| [c[0], c[1], c[2], 255]).collect()
                }
                (Colouring::Camera, None) => vec![[170, 170, 170, 255]; cloud.points_m.len()],
                (Colouring::Height, _) => colours_by_height(
                    &cloud.points_m,
                    &patient,
                    height_range(&cloud.points_m, &patient),
                ),
            });
        }
        scene.points = Some(PointLayer {
            positions_m: Arc::clone(&cloud.points_m),
            colours: Arc::clone(&cache.colours),
            version: cache.version,
            size_px: 2.0,
        });
    }
    if let Some(fit) = &view.fit {
        scene.meshes.push(MeshLayer {
            positions_m: Arc::clone(&fit.vertices_m),
            triangles: Arc::clone(&view.triangles),
            colour: if fit.trustworthy {
                Rgba::from_rgba_unmultiplied(0.95, 0.75, 0.6, 0.35)
            } else {
                Rgba::from_rgba_unmultiplied(0.9, 0.3, 0.3, 0.35)
            },
            version: fit.version,
        });
    }
    for target in &view.targets {
        if let Some(p) = target.position_m {
            scene.spheres.push(Sphere {
                centre_m: p,
                radius_m: 0.008,
                colour: status_colour(&target.status).into(),
            });
        }
    }
    if let Some(plan) = &view.plan {
        scene.lines.push(LineLayer {
            points_m: plan.path_m.clone(),
            colours: plan
                .clearance_m
                .iter()
                .map(|&c| clearance_colour(c))
                .collect(),
        });
        let goal = plan.robot_base_from_goal.translation.vector.cast::<f32>();
        scene.spheres.push(Sphere {
            centre_m: [goal.x, goal.y, goal.z],
            radius_m: 0.006,
            colour: Rgba::from(Color32::WHITE),
        });
    }
    if let Some((cursor, snapped)) = cursor {
        let c = cursor.translation.vector.cast::<f32>();
        scene.spheres.push(Sphere {
            centre_m: [c.x, c.y, c.z],
            radius_m: 0.012,
            colour: if snapped {
                Rgba::from(Color32::from_rgb(230, 60, 230))
            } else {
                Rgba::from(Color32::from_rgb(60, 200, 230))
            },
        });
    }
    scene.probe = view
        .robot
        .robot_base_from_probe_tip
        .map(|tip| tip.cast::<f32>());
    scene
}

/// The cloud's height range in the patient frame (its finite points), metres.
fn height_range(points_m: &[[f32; 3]], world_from_patient: &Isometry3<f32>) -> (f32, f32) {
    let patient_from_world = world_from_patient.inverse();
    points_m
        .iter()
        .map(|p| (patient_from_world * Point3::from(*p)).z)
        .filter(|z| z.is_finite())
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), z| {
            (lo.min(z), hi.max(z))
        })
}

/// A target's marker colour.
pub fn status_colour(status: &TargetStatus) -> Color32 {
    match status {
        TargetStatus::Open => Color32::from_rgb(250, 220, 60),
        TargetStatus::Planning | TargetStatus::Proposed | TargetStatus::Executing => {
            Color32::from_rgb(80, 160, 255)
        }
        TargetStatus::Reached => Color32::from_rgb(60, 220, 90),
        TargetStatus::Refused(_) | TargetStatus::Failed(_) => Color32::from_rgb(230, 60, 60),
    }
}

/// The path's colour at a clearance: red inside the planner's margin, yellow near it.
fn clearance_colour(clearance_m: f64) -> Color32 {
    if clearance_m < CLEARANCE_RED_M {
        Color32::from_rgb(230, 50, 50)
    } else if clearance_m < CLEARANCE_YELLOW_M {
        Color32::from_rgb(240, 200, 40)
    } else {
        Color32::from_rgb(40, 220, 255)
    }
}
