//! Simulated ambulance hardware. It grows with the ambulance issue (bodies, cameras) and the
//! robot-loop issue (arm dynamics, tissue contact, force sensor); for now the arm holds its
//! home pose and reports a state a real driver would report.

mod arm;
mod body;
mod breathing;
pub mod camera;
pub mod demo_plan;
pub mod faults;
pub mod patient;
pub mod robot;
pub mod tissue;
pub mod world;

pub use arm::SimArm;
pub use body::{
    BodyError, BodyMesh, BodyParams, Landmarks, LocalTargets, ObjError, ObjProblem, PatientPose,
    RaceMix, TissueRegion, TorsoCoords, load_obj, original_vertex_indices, parse_obj, synthesize,
    synthesize_with_local, synthesize_with_race,
};
pub use breathing::{Breathing, BreathingError};
pub use camera::{KinectModel, Marker, Scene, SimCamera, default_markers, default_rig};
pub use faults::SimFault;
pub use patient::{PatientError, SimPatient};
pub use robot::{Obstacle, SimRobot, SimRobotConfig};
pub use tissue::{FlatSkin, Skin, SkinPoint, TissueModel};
pub use world::{PatientSource, World, WorldError, WorldOptions};
