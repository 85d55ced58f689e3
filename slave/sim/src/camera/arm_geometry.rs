//! The arm as the cameras see it: a tessellated occluder of capped cylinders along the
//! iiwa's links and a box for the probe.
//!
//! The core's kinematics exposes only the flange and probe tip poses, so the link end
//! points (shoulder, elbow, wrist) come from the same Denavit–Hartenberg chain, rebuilt
//! here from its public lengths and the alpha signs its module docs give; a test checks
//! the rebuilt chain ends at [`Arm::robot_base_from_flange`].

use nalgebra::{Isometry3, Matrix3, Point3, Vector3};
use teleecho_robot_model::Arm;
use teleecho_robot_model::iiwa::{D_BS_M, D_EW_M, D_SE_M, D_WF_M};
use teleecho_slave_core::robot::JOINTS;

use super::scene::{ARM_PART, ARM_RGB, PROBE_PART, PROBE_RGB, Scene};

/// Radius of the arm's link cylinders, metres (the iiwa 7's links are about 0.12 m across).
pub const LINK_RADIUS_M: f64 = 0.06;
/// Radius of the F/T sensor and probe adapter between the flange and the probe, metres.
pub const ADAPTER_RADIUS_M: f64 = 0.035;
/// Length of the F/T sensor and adapter along the flange z axis, metres.
pub const ADAPTER_LENGTH_M: f64 = 0.04;
/// The probe body's size along the probe tip's x (the transducer array), y and z axes,
/// metres; its face is the probe tip.
pub const PROBE_SIZE_M: [f64; 3] = [0.04, 0.02, 0.12];
/// Sides of each link cylinder.
const LINK_SEGMENTS: u32 = 16;

/// `(d, sin alpha)` of each joint, from `teleecho_slave_core::robot::kinematics`'s
/// DH table (every `a` and `cos alpha` is 0 except A7's `cos alpha = 1`).
const DH: [(f64, f64); JOINTS] = [
    (D_BS_M, -1.0),
    (0.0, 1.0),
    (D_SE_M, 1.0),
    (0.0, -1.0),
    (D_EW_M, -1.0),
    (0.0, 1.0),
    (D_WF_M, 0.0),
];

/// The arm's joint centres for joint angles `q_rad`, robot base frame, metres: the base
/// (A1 foot), shoulder (A2 axis), elbow (A4), wrist (A6) and flange.
pub fn link_points_in_robot_base(q_rad: &[f64; JOINTS]) -> [Point3<f64>; 5] {
    let mut rotation = Matrix3::identity();
    let mut position = Vector3::zeros();
    let mut points = [Point3::origin(); 5];
    for (joint, (&(d_m, sin_alpha), angle)) in DH.iter().zip(q_rad).enumerate() {
        position += rotation.column(2).into_owned() * d_m;
        let cos_alpha = if sin_alpha == 0.0 { 1.0 } else { 0.0 };
        let (s, c) = angle.sin_cos();
        // Rz(q) · Rx(alpha).
        rotation *= Matrix3::new(
            c,
            -s * cos_alpha,
            s * sin_alpha,
            s,
            c * cos_alpha,
            -c * sin_alpha,
            0.0,
            sin_alpha,
            cos_alpha,
        );
        if joint % 2 == 0 {
            points[joint / 2 + 1] = Point3::from(position);
        }
    }
    points
}

impl Scene {
    /// Adds the arm at joint angles `q_rad` standing at `bed_from_robot_base`: link
    /// cylinders of [`LINK_RADIUS_M`] from the base to the flange as [`ARM_PART`], then the
    /// F/T adapter and the probe box (its face at the probe tip of `arm`'s tool transform)
    /// as [`PROBE_PART`].
    pub fn add_arm(
        &mut self,
        arm: &Arm,
        bed_from_robot_base: &Isometry3<f64>,
        q_rad: &[f64; JOINTS],
    ) {
        let first = self.triangle_count() as usize;
        let points = link_points_in_robot_base(q_rad).map(|p| bed_from_robot_base * p);
        for (i, pair) in points.windows(2).enumerate() {
            let (a, b) = (pair[0], pair[1]);
            let Some(axis) = (b - a).try_normalize(1e-9) else {
                continue;
            };
            // The wrist link is slimmer; every link but the first starts one radius early
            // so consecutive cylinders cover the joint between them.
            let r = if i == 3 {
                0.8 * LINK_RADIUS_M
            } else {
                LINK_RADIUS_M
            };
            let start = if i == 0 { a } else { a - axis * r };
            self.push_cylinder(&start, &b, r, LINK_SEGMENTS, ARM_RGB);
        }
        self.close_part(ARM_PART, first);

        let first = self.triangle_count() as usize;
        let bed_from_flange = bed_from_robot_base * arm.robot_base_from_flange(q_rad);
        let adapter_end = bed_from_flange * Point3::new(0.0, 0.0, ADAPTER_LENGTH_M);
        self.push_cylinder(
            &(bed_from_flange * Point3::origin()),
            &adapter_end,
            ADAPTER_RADIUS_M,
            LINK_SEGMENTS,
            PROBE_RGB,
        );
        let bed_from_tip = bed_from_flange * arm.flange_from_probe_tip;
        let [sx, sy, sz] = PROBE_SIZE_M;
        let bed_from_probe_box = bed_from_tip * Isometry3::translation(0.0, 0.0, -0.5 * sz);
        self.push_box(
            &bed_from_probe_box,
            &Vector3::new(0.5 * sx, 0.5 * sy, 0.5 * sz),
            PROBE_RGB,
        );
        self.close_part(PROBE_PART, first);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::HOME_RAD;

    #[test]
    fn rebuilt_chain_ends_at_the_flange() {
        let arm = Arm::default();
        for q in [
            [0.0; JOINTS],
            HOME_RAD,
            [0.3, -0.7, 1.1, -1.4, 0.5, 0.9, -2.0],
        ] {
            let flange = arm.robot_base_from_flange(&q).translation.vector;
            let points = link_points_in_robot_base(&q);
            assert!((points[4].coords - flange).norm() < 1e-12, "{q:?}");
            assert!((points[1].coords - Vector3::new(0.0, 0.0, D_BS_M)).norm() < 1e-12);
            assert!(((points[2] - points[1]).norm() - D_SE_M).abs() < 1e-12);
            assert!(((points[3] - points[2]).norm() - D_EW_M).abs() < 1e-12);
        }
    }

    #[test]
    fn arm_parts_are_added() {
        let mut scene = Scene::new();
        scene.add_arm(
            &Arm::default(),
            &crate::robot::default_bed_from_robot_base(),
            &HOME_RAD,
        );
        let arm = scene.part(ARM_PART).map(|p| p.triangles.len());
        let probe = scene.part(PROBE_PART).map(|p| p.triangles.len());
        assert_eq!(arm, Some(4 * 4 * LINK_SEGMENTS as usize));
        assert_eq!(probe, Some(4 * LINK_SEGMENTS as usize + 12));
        // The arm is placed in the bed frame: its lowest point is the foot of the base
        // column, where the robot base stands (0.1 m above the bed top), well below the
        // probe face at home (0.35 m above the bed centre).
        let lowest = scene
            .vertices_in_bed()
            .iter()
            .map(|v| v.z)
            .fold(f64::INFINITY, f64::min);
        let base_z = crate::robot::default_bed_from_robot_base().translation.z;
        assert!(
            (lowest - base_z).abs() < 1e-9,
            "lowest {lowest} m, base {base_z} m"
        );
    }
}
