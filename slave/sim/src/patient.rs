//! [`SimPatient`]: a body lying on the bed, breathing, as skin the probe can press on and as
//! ground truth for tests and reports.

use nalgebra::Point3;
use teleecho_slave_core::robot::surface::{HeightField, SurfaceError, SurfaceView};

use crate::tissue::{
    BELLY_STIFFNESS_N_PER_M, CHEST_STIFFNESS_N_PER_M, OTHER_STIFFNESS_N_PER_M, Skin, SkinPoint,
};
use teleecho_body::Breathing;
use teleecho_body::{BodyMesh, Landmarks, TissueRegion};

/// Cell size of the patient's height field, metres: fine against the probe's 20 mm radius
/// and the 2 mm position tolerances, coarse enough to build in tens of milliseconds.
pub const SKIN_CELL_M: f64 = 0.003;

/// A patient on the bed. See the module docs.
#[derive(Debug, Clone)]
pub struct SimPatient {
    mesh: BodyMesh,
    landmarks: Option<Landmarks>,
    breathing: Breathing,
    heights: HeightField,
}

/// Why a patient could not be set up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PatientError {
    /// The mesh could not be rasterised.
    #[error("cannot build the patient surface: {0}")]
    Surface(#[from] SurfaceError),
    /// The breathing settings are invalid.
    #[error("{0}")]
    Breathing(#[from] teleecho_body::BreathingError),
}

impl SimPatient {
    /// A patient from a body mesh already placed in the bed frame. Breathing and the
    /// chest/belly regions need anatomical landmarks, which only MakeHuman-topology meshes
    /// have; any other mesh lies still and counts as one tissue region.
    pub fn new(mesh_in_bed: BodyMesh, breathing: Breathing) -> Result<SimPatient, PatientError> {
        breathing.validate()?;
        let landmarks = Landmarks::from_mesh(&mesh_in_bed).ok();
        let breathing = if landmarks.is_some() {
            breathing
        } else {
            Breathing::off()
        };
        let heights = HeightField::from_triangles(
            &mesh_in_bed.vertices_m,
            &mesh_in_bed.triangles,
            SKIN_CELL_M,
            0.03,
        )?;
        Ok(SimPatient {
            mesh: mesh_in_bed,
            landmarks,
            breathing,
            heights,
        })
    }

    /// The body at rest, bed frame.
    pub fn mesh(&self) -> &BodyMesh {
        &self.mesh
    }

    /// Its landmarks, if it has MakeHuman topology.
    pub fn landmarks(&self) -> Option<&Landmarks> {
        self.landmarks.as_ref()
    }

    /// How it breathes.
    pub fn breathing(&self) -> &Breathing {
        &self.breathing
    }

    /// The skin at rest as a height field (bed frame).
    pub fn heights(&self) -> &HeightField {
        &self.heights
    }

    /// Ground truth: the skin surface at `t_s` (the body deformed by breathing).
    pub fn surface_at(&self, t_s: f64) -> BodyMesh {
        match &self.landmarks {
            Some(landmarks) => self.breathing.deform(&self.mesh, landmarks, t_s),
            None => self.mesh.clone(),
        }
    }

    /// Ground truth skin height above the bed at `(x_m, y_m)` and `t_s`, metres.
    pub fn height_m(&self, x_m: f64, y_m: f64, t_s: f64) -> f64 {
        let rest_m = self.heights.height_m(x_m, y_m);
        rest_m + self.breathing_dz(x_m, y_m, rest_m, t_s)
    }

    /// The slave's view of this patient for the robot loop, with the bed at
    /// `robot_base_from_bed`: the skin at full inhalation, so every clearance and depth
    /// check is conservative whatever the phase. This is what the simulated ambulance knows
    /// of its patient; the cameras' cloud does not feed it.
    pub fn view(
        &self,
        robot_base_from_bed: nalgebra::Isometry3<f64>,
        probe_radius_m: f64,
    ) -> Result<SurfaceView, PatientError> {
        let inhaled = match (
            &self.landmarks,
            self.breathing.chest_amplitude_m > 0.0 || self.breathing.belly_amplitude_m > 0.0,
        ) {
            (Some(landmarks), true) => {
                let peak_s = self.peak_inhale_s();
                self.heights.map_heights(|x, y, h| {
                    h + self
                        .breathing
                        .displacement_m(landmarks, &Point3::new(x, y, h), peak_s)
                        .z
                })?
            }
            _ => self.heights.clone(),
        };
        Ok(SurfaceView::new(
            robot_base_from_bed,
            inhaled,
            probe_radius_m,
        )?)
    }

    fn breathing_dz(&self, x_m: f64, y_m: f64, rest_m: f64, t_s: f64) -> f64 {
        match &self.landmarks {
            Some(landmarks) if rest_m > 0.0 => {
                self.breathing
                    .displacement_m(landmarks, &Point3::new(x_m, y_m, rest_m), t_s)
                    .z
            }
            _ => 0.0,
        }
    }

    /// A time of full inhalation (the phase function's maximum), seconds.
    fn peak_inhale_s(&self) -> f64 {
        let period_s = self.breathing.period_s();
        (0..1000)
            .map(|i| f64::from(i) * period_s / 1000.0)
            .fold((0.0, f64::NEG_INFINITY), |(best_t, best), t| {
                let phase = self.breathing.phase(t);
                if phase > best {
                    (t, phase)
                } else {
                    (best_t, best)
                }
            })
            .0
    }
}

impl Skin for SimPatient {
    fn skin_at(&self, x_m: f64, y_m: f64, t_s: f64) -> Option<SkinPoint> {
        if !self.heights.contains(x_m, y_m) {
            return None;
        }
        let rest_m = self.heights.height_m(x_m, y_m);
        if rest_m.is_nan() || rest_m <= 0.0 {
            return None;
        }
        let region = self
            .landmarks
            .as_ref()
            .map_or(TissueRegion::Other, |l| l.region(x_m, y_m));
        let stiffness_n_per_m = match region {
            TissueRegion::Chest => CHEST_STIFFNESS_N_PER_M,
            TissueRegion::Belly => BELLY_STIFFNESS_N_PER_M,
            TissueRegion::Other => OTHER_STIFFNESS_N_PER_M,
        };
        Some(SkinPoint {
            height_m: rest_m + self.breathing_dz(x_m, y_m, rest_m, t_s),
            normal: self.heights.normal(x_m, y_m),
            stiffness_n_per_m,
        })
    }
}
