//! The robot loop's sans-IO parts: the driver seam, the slave's own view of the patient
//! surface, the limits and the guards that hold them at every tick, the plan re-check and
//! the 1 kHz controller. The arm's kinematics are the shared `teleecho-robot-model`.

pub mod controller;
pub mod driver;
pub mod events;
pub mod force;
pub mod guards;
pub mod limits;
pub mod plan_check;
pub mod pose;
pub mod sensor;
pub mod shaper;
pub mod surface;
pub mod view;

pub use controller::{Controller, ControllerConfig, ControllerStatus};
pub use driver::{
    ArmSample, CartesianCommand, DriverError, JOINTS, RobotDriver, RobotReading, Stiffness,
    WrenchReading,
};
pub use events::ControllerEvent;
pub use guards::Reaction;
pub use limits::RobotLimits;
pub use plan_check::{CheckedPlan, PlanRefusal, check_plan};
pub use view::RobotView;
