//! One landing plan on the live patient: the self-filtered cloud, the fitted surface for
//! the skin the arm hides, the obstacles, the arm's reach, and the planner. The headless
//! exam and the graphical console plan through this, so both propose the same plans.

use nalgebra::{Isometry3, Point3, Vector3};
use teleecho_master_core::plan::{
    LandingConfig, ObstacleSet, PlanRefusal, PlannedLanding, PlannerConfig, SurfaceCloud,
    TargetGoal, isometry_from_pose,
};
use teleecho_protocol::{PlanId, RobotState};
use teleecho_robot_model::Arm;

use crate::reach::IkReach;

/// Cloud points within this distance of the probe's axis segment are the probe and the
/// arm's wrist, not the patient (the console's self-filter for obstacles), metres.
const SELF_FILTER_RADIUS_M: f64 = 0.07;
/// How far back along the probe axis the self-filter reaches, metres.
const SELF_FILTER_LENGTH_M: f64 = 0.45;
/// How far in front of the probe face the self-filter reaches (the cloud's voxel and noise
/// around the face), metres.
const SELF_FILTER_FRONT_M: f64 = 0.01;
/// Clearances along the path are reported up to this distance, metres.
const CLEARANCE_CAP_M: f64 = 0.1;

/// Everything one plan is made from, owned so the job can run off the async task.
pub struct PlanRequest {
    /// Where the probe should land.
    pub goal: TargetGoal,
    /// The plan's id.
    pub plan_id: PlanId,
    /// The plan's label, shown to the operator and logged by the ambulance.
    pub label: String,
    /// The arm's latest state: the plan starts at its probe pose and joints.
    pub state: RobotState,
    /// The latest cloud frame, robot base frame, metres.
    pub cloud_m: Vec<[f32; 3]>,
    /// The fitted torso's vertices, robot base frame, metres.
    pub fitted_m: Vec<Point3<f64>>,
    /// The model's triangles.
    pub triangles: Vec<[u32; 3]>,
    /// The arm as the ambulance described it, with the joint margin it enforces
    /// (`RobotModel::from_description` of its `HelloAck`), so a plan this accepts is one
    /// the ambulance's own check accepts.
    pub arm: Arm,
}

/// A plan and the clearance of the probe tip from the patient at each of its waypoints
/// (metres, capped at 0.1 m), for drawing the path coloured by clearance.
pub struct Planned {
    /// The plan, its summary and its landing.
    pub landing: PlannedLanding,
    /// Tip clearance per waypoint, metres.
    pub waypoint_clearance_m: Vec<f64>,
}

impl PlanRequest {
    /// Plans (up to a second in a release build): the landing on the live surface, a
    /// clear arc to it, checked against the arm's reach.
    pub fn run(self) -> Result<Planned, PlanRefusal> {
        let start = isometry_from_pose(&self.state.robot_base_from_probe_tip);
        let cloud = patient_points(&self.cloud_m, &start);
        // The skin the arm hides from the cameras is taken from the fitted surface.
        let surface =
            SurfaceCloud::new(&cloud, 0.02).with_hidden_fill(&self.fitted_m, &self.triangles);
        let obstacles = ObstacleSet::new(&self.fitted_m, &self.triangles, &cloud, 0.005, 0.02);
        let mut reach = IkReach::new(self.arm, self.state.joint_positions_rad);
        let landing = self.goal.plan(
            self.plan_id,
            &self.label,
            &start,
            &surface,
            &obstacles,
            &mut reach,
            &LandingConfig::default(),
            &PlannerConfig::default(),
        )?;
        let waypoint_clearance_m = landing
            .plan
            .waypoints
            .iter()
            .map(|w| {
                let tip = isometry_from_pose(&w.robot_base_from_probe_tip);
                obstacles.distance_m(&Point3::from(tip.translation.vector), CLEARANCE_CAP_M)
            })
            .collect();
        Ok(Planned {
            landing,
            waypoint_clearance_m,
        })
    }
}

/// The cloud without the probe and the wrist (points near the probe's axis behind its
/// face), and without non-finite points.
fn patient_points(
    points_m: &[[f32; 3]],
    robot_base_from_probe_tip: &Isometry3<f64>,
) -> Vec<Point3<f64>> {
    let tip = Point3::from(robot_base_from_probe_tip.translation.vector);
    let back: Vector3<f64> = -(robot_base_from_probe_tip.rotation * Vector3::z());
    points_m
        .iter()
        .map(|p| Point3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])))
        .filter(|p| p.coords.iter().all(|c| c.is_finite()))
        .filter(|p| {
            // Only what lies behind the probe face can be the probe or the wrist: the
            // skin in front of a hovering probe is the patient (a cylinder clamped at the
            // tip cut a hole there, right where the next target's patch lies).
            let along = (p - tip).dot(&back);
            if !(-SELF_FILTER_FRONT_M..=SELF_FILTER_LENGTH_M).contains(&along) {
                return true;
            }
            ((tip + back * along) - p).norm() > SELF_FILTER_RADIUS_M
        })
        .collect()
}
