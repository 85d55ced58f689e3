//! The loopback's ground truth for the headless exam: where a model landmark really is on
//! the simulated patient. Landmarks are stored against MakeHuman's original vertex
//! numbering, so on a MakeHuman-topology patient (every synthesised body, and OBJ exports of one) the same
//! definition evaluates on the true mesh. Breathing moves the skin: with breathing on,
//! the truth is the mean over one breath of the landmark and its normal (the errors then
//! include up to half the breath's excursion). The true normal is the skin's at the probe
//! face's scale (`BodyMesh::outward_normal_near`, 20 mm radius), as the accuracy benchmark
//! (`tests/benches/accuracy.rs`) judges it.

use nalgebra::{Isometry3, Point3, Vector3};
use teleecho_body::BodyMesh;
use teleecho_console::local::GroundTruth;
use teleecho_master_core::shape::ModelLandmark;
use teleecho_slave_sim::SimPatient;

/// Breath phases the truth is averaged over.
const PHASES: usize = 8;
/// Radius of the true normal's patch: half the probe face, metres.
const NORMAL_RADIUS_M: f64 = 0.02;

/// The true patient, in the robot base frame.
pub struct Truth {
    meshes_in_robot_base: Vec<BodyMesh>,
    patient: SimPatient,
    robot_base_from_bed: Isometry3<f64>,
}

impl Truth {
    /// The truth for `patient`, or `None` if its mesh is not of MakeHuman's topology.
    pub fn new(patient: &SimPatient, robot_base_from_bed: &Isometry3<f64>) -> Option<Truth> {
        let expected = teleecho_body::original_vertex_indices().ok()?.len();
        if patient.mesh().vertices_m.len() != expected {
            return None;
        }
        let period_s = patient.breathing().period_s();
        let times: Vec<f64> = if period_s.is_finite() && period_s > 0.0 {
            (0..PHASES)
                .map(|k| period_s * k as f64 / PHASES as f64)
                .collect()
        } else {
            vec![0.0]
        };
        let meshes_in_robot_base = times
            .iter()
            .map(|&t| {
                let mut mesh = patient.surface_at(t);
                for v in &mut mesh.vertices_m {
                    *v = robot_base_from_bed * *v;
                }
                mesh
            })
            .collect();
        Some(Truth {
            meshes_in_robot_base,
            patient: patient.clone(),
            robot_base_from_bed: *robot_base_from_bed,
        })
    }

    /// Whether the patient breathes (the truth is then a mean over one breath).
    fn breathes(&self) -> bool {
        self.meshes_in_robot_base.len() > 1
    }
}

impl GroundTruth for Truth {
    /// The landmark's true point and outward unit normal (mean over the breath).
    fn landmark(&self, landmark: &ModelLandmark) -> Option<(Point3<f64>, Vector3<f64>)> {
        let mut point = Vector3::zeros();
        let mut normal = Vector3::zeros();
        for mesh in &self.meshes_in_robot_base {
            let p = landmark.position_on_original_mesh(&mesh.vertices_m).ok()?;
            let [a, b, c] = landmark
                .triangle_original
                .map(|i| mesh.vertices_m.get(i as usize));
            let (a, b, c) = (a?, b?, c?);
            let reference = (b - a).cross(&(c - a));
            normal += mesh.outward_normal_near(&p, &reference, NORMAL_RADIUS_M)?;
            point += p.coords;
        }
        let n = self.meshes_in_robot_base.len() as f64;
        Some((Point3::from(point / n), normal.try_normalize(1e-12)?))
    }

    /// The true skin at simulation time `t_s` (a cloud frame's `capture_time_s`: the
    /// simulated cameras render the patient at that time), robot base frame.
    fn surface_at(&self, t_s: f64) -> BodyMesh {
        let mut mesh = self.patient.surface_at(t_s);
        for v in &mut mesh.vertices_m {
            *v = self.robot_base_from_bed * *v;
        }
        mesh
    }

    /// Every phase's true mesh (robot base frame).
    fn meshes(&self) -> &[BodyMesh] {
        &self.meshes_in_robot_base
    }

    fn describe(&self) -> String {
        if self.breathes() {
            "the simulated body, mean over one breath".into()
        } else {
            "the simulated body".into()
        }
    }
}
