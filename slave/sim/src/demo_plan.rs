//! A simple landing planner on the slave's own surface view: straight segments up, across
//! and down to an entry pose above a skin point. It needs no fitted model, unlike the
//! console's arc planner (`teleecho_master_core::plan`), so the headless loopback's smoke
//! landing and the robot-loop tests use it; the robot loop checks its plans exactly as it
//! checks any console's.

use nalgebra::{Isometry3, Point3, Rotation3, UnitQuaternion, Vector3};
use teleecho_protocol::{Plan, PlanId, Waypoint};
use teleecho_robot_model::Arm;
use teleecho_slave_core::robot::pose::pose_from_isometry;
use teleecho_slave_core::robot::surface::SurfaceView;
use teleecho_slave_core::robot::{ArmSample, PlanRefusal, RobotLimits, check_plan};

/// In-plane probe rotations tried, radians from the preferred one, nearest first.
const IN_PLANE_TRIES_DEG: [f64; 13] = [
    0.0, 15.0, -15.0, 30.0, -30.0, 45.0, -45.0, 60.0, -60.0, 90.0, -90.0, 135.0, -135.0,
];

/// Why no plan could be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DemoPlanError {
    /// The target is not on the patient the view shows.
    #[error("no patient surface under the target")]
    OffPatient,
    /// Every in-plane rotation tried failed the ambulance's own check; the last reason.
    #[error("no landing the arm can reach: {0}")]
    Unreachable(PlanRefusal),
}

/// The landing pose on the skin under `target_in_bed` (its z ignored): the probe tip on the
/// surface the slave sees, the probe axis along the inward normal, the transducer's x axis
/// across the bed turned by `in_plane_rad` about the probe axis. `None` off the patient.
pub fn landing_pose(
    view: &SurfaceView,
    target_in_bed: Point3<f64>,
    in_plane_rad: f64,
) -> Option<Isometry3<f64>> {
    let above = view.robot_base_from_bed() * Point3::new(target_in_bed.x, target_in_bed.y, 1.0);
    let (surface, outward) = view.surface_point_below(&above)?;
    let z = -outward;
    // The array along the base's x axis (across the bed, towards the torso centre) keeps
    // the wrist comfortable over most of the torso (see the kinematics notes).
    let preferred_x = view.robot_base_from_bed().rotation * Vector3::x();
    let x = (preferred_x - z * z.dot(&preferred_x)).try_normalize(1e-9)?;
    let y = z.cross(&x);
    let rotation = Rotation3::from_basis_unchecked(&[x, y, z]);
    let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), in_plane_rad);
    Some(Isometry3::from_parts(
        surface.coords.into(),
        UnitQuaternion::from_rotation_matrix(&rotation) * turn,
    ))
}

/// A plan from the arm's current state `now` to a landing on the skin under
/// `target_in_bed` that passes the ambulance's own check ([`check_plan`]): the in-plane
/// rotation nearest the preferred one for which the arm reaches the whole path. See
/// [`path_to`] for the path's shape.
pub fn landing_plan(
    id: u64,
    view: &SurfaceView,
    arm: &Arm,
    now: &ArmSample,
    target_in_bed: Point3<f64>,
    force_n: f64,
    limits: &RobotLimits,
) -> Result<Plan, DemoPlanError> {
    let mut last = DemoPlanError::OffPatient;
    for degrees in IN_PLANE_TRIES_DEG {
        let Some(goal) = landing_pose(view, target_in_bed, degrees.to_radians()) else {
            return Err(DemoPlanError::OffPatient);
        };
        let plan = path_to(
            id,
            view,
            &now.robot_base_from_probe_tip,
            &goal,
            force_n,
            limits,
        );
        match check_plan(&plan, limits, arm, Some(view), now) {
            Ok(_) => return Ok(plan),
            Err(refusal) => last = DemoPlanError::Unreachable(refusal),
        }
    }
    Err(last)
}

/// The lowest height (robot base z) at which the probe clears the patient by twice the
/// minimum clearance along the straight line from `start` to above `entry`, and never
/// below the entry pose itself. Travelling low keeps the wrist away from its limits.
fn travel_height_m(
    view: &SurfaceView,
    start: &Isometry3<f64>,
    entry: &Isometry3<f64>,
    limits: &RobotLimits,
) -> f64 {
    let (a, b) = (start.translation.vector, entry.translation.vector);
    let mut needed = entry.translation.z;
    for i in 0..=100 {
        let p = a + (b - a) * (f64::from(i) / 100.0);
        // Clearance is linear in the tip's z: lift the sample to where it clears enough.
        let probe = Point3::new(p.x, p.y, 0.0);
        let clearance_at_zero = view.clearance_m(&probe);
        if clearance_at_zero.is_finite() {
            needed = needed.max(2.0 * limits.min_clearance_m - clearance_at_zero);
        }
    }
    needed.min(limits.workspace_max_m[2] - 0.01)
}

/// A plan from `start` to landing at `goal`: lift to a safe height above the patient,
/// travel there while turning to the landing orientation, descend to the entry pose 30 mm
/// above the goal along its axis. Segments are timed at 0.08 m/s and 0.4 rad/s, well
/// inside the limits. Unchecked: [`landing_plan`] checks it.
pub fn path_to(
    id: u64,
    view: &SurfaceView,
    start: &Isometry3<f64>,
    goal: &Isometry3<f64>,
    force_n: f64,
    limits: &RobotLimits,
) -> Plan {
    let goal = *goal;
    let entry = teleecho_slave_core::robot::pose::along_axis(&goal, -0.03);
    let safe_z = travel_height_m(view, start, &entry, limits);
    let mut lift = *start;
    lift.translation.z = safe_z;
    let mut over = entry;
    over.translation.z = safe_z.max(entry.translation.z);
    let poses = [*start, lift, over, entry];
    let mut t_s = 0.0;
    let mut waypoints = vec![Waypoint {
        time_from_start_s: 0.0,
        robot_base_from_probe_tip: pose_from_isometry(start),
    }];
    for pair in poses.windows(2) {
        let [a, b] = pair else { continue };
        let length_m = (b.translation.vector - a.translation.vector).norm();
        let angle_rad = a.rotation.angle_to(&b.rotation);
        if length_m < 1e-4 && angle_rad < 1e-3 {
            continue;
        }
        t_s += (length_m / 0.08).max(angle_rad / 0.4).max(0.5);
        waypoints.push(Waypoint {
            time_from_start_s: t_s,
            robot_base_from_probe_tip: pose_from_isometry(b),
        });
    }
    Plan {
        plan_id: PlanId(id),
        label: format!("landing {id}"),
        waypoints,
        robot_base_from_goal: pose_from_isometry(&goal),
        contact_force_n: force_n,
        max_speed_m_per_s: 0.1,
        scan: Vec::new(),
        force_band_n: 1.0,
    }
}
