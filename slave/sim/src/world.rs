//! [`World`]: the simulated ambulance the agent runs without hardware: a patient on the
//! bed and the arm beside it, built from a few options.

use std::path::PathBuf;
use std::sync::Arc;

use teleecho_slave_core::robot::surface::SurfaceView;

use crate::patient::{PatientError, SimPatient};
use crate::robot::{SimRobot, SimRobotConfig};
use teleecho_body::Breathing;
use teleecho_body::{BodyError, BodyMesh, BodyParams, ObjError, PatientPose, load_obj, synthesize};

/// Half the width of the linear probe's face, metres: the radius clearances allow for.
pub const PROBE_RADIUS_M: f64 = 0.02;

/// Where the patient's body comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum PatientSource {
    /// A body synthesised from the vendored MakeHuman data.
    Synthesized(BodyParams),
    /// An OBJ mesh in metres, in the supine bed frame.
    Obj(PathBuf),
    /// A mesh already built (e.g. a body synthesised with a race mix and local
    /// modifiers), metres, in the supine bed frame.
    Mesh(BodyMesh),
}

/// How to build the simulated ambulance.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldOptions {
    /// The patient's body.
    pub patient: PatientSource,
    /// Where the patient lies on the bed.
    pub pose: PatientPose,
    /// How the patient breathes.
    pub breathing: Breathing,
    /// The arm.
    pub robot: SimRobotConfig,
}

impl Default for WorldOptions {
    /// The average adult lying centred on the bed, breathing quietly, the arm at home.
    fn default() -> Self {
        WorldOptions {
            patient: PatientSource::Synthesized(BodyParams::default()),
            pose: PatientPose::default(),
            breathing: Breathing::default(),
            robot: SimRobotConfig::default(),
        }
    }
}

/// Why the world could not be built.
#[derive(Debug, thiserror::Error)]
pub enum WorldError {
    /// The body could not be synthesised.
    #[error("cannot synthesise the patient: {0}")]
    Body(#[from] BodyError),
    /// The OBJ file could not be read.
    #[error("cannot load the patient mesh: {0}")]
    Obj(#[from] ObjError),
    /// The patient could not be set up.
    #[error("{0}")]
    Patient(#[from] PatientError),
}

/// The simulated ambulance.
pub struct World {
    /// The arm, with the patient as its skin.
    pub robot: SimRobot,
    /// The slave's own view of the patient, in the robot base frame.
    pub view: SurfaceView,
    /// The patient (ground truth).
    pub patient: Arc<SimPatient>,
}

impl World {
    /// Builds the patient and the arm.
    pub fn build(options: &WorldOptions) -> Result<World, WorldError> {
        let body = match &options.patient {
            PatientSource::Synthesized(params) => synthesize(params)?,
            PatientSource::Obj(path) => load_obj(path)?,
            PatientSource::Mesh(mesh) => mesh.clone(),
        };
        let patient = Arc::new(SimPatient::new(
            body.posed(&options.pose),
            options.breathing,
        )?);
        let mut robot = SimRobot::new(options.robot.clone());
        robot.set_skin(Arc::clone(&patient) as Arc<dyn crate::tissue::Skin>);
        let view = patient.view(robot.bed_from_robot_base().inverse(), PROBE_RADIUS_M)?;
        Ok(World {
            robot,
            view,
            patient,
        })
    }
}
