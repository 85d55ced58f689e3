//! Simulated ambulance hardware behind the traits real drivers implement: a patient on the
//! bed (a body from `teleecho-body`, breathing), the arm under impedance control with its
//! F/T sensor and tissue contact, two Kinect v1 cameras by z-buffer rasterisation with
//! their noise model, the markers, and fault injection.

mod arm;
pub mod camera;
pub mod demo_plan;
pub mod drivers;
pub mod faults;
pub mod patient;
pub mod robot;
pub mod tissue;
pub mod world;

pub use arm::SimArm;
pub use camera::{KinectModel, Marker, Scene, SimCamera, default_markers, default_rig};
pub use faults::SimFault;
pub use patient::{PatientError, SimPatient};
pub use robot::{Obstacle, SimRobot, SimRobotConfig};
pub use tissue::{FlatSkin, Skin, SkinPoint, TissueModel};
pub use world::{PatientSource, World, WorldError, WorldOptions};
