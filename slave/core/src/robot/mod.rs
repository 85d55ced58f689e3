//! The robot loop's sans-IO parts: the driver seam, the arm's kinematics, the slave's own
//! view of the patient surface, the limits, the plan re-check and the 1 kHz controller.

pub mod controller;
pub mod driver;
pub mod events;
pub mod force;
pub mod limits;
pub mod plan_check;
pub mod pose;
pub mod sensor;
pub mod shaper;
pub mod surface;
pub mod view;

pub use controller::{Controller, ControllerConfig, ControllerStatus, Reaction};
pub use driver::{
    ArmSample, CartesianCommand, DriverError, JOINTS, RobotDriver, RobotReading, Stiffness,
    WrenchReading,
};
pub use events::ControllerEvent;
pub use limits::RobotLimits;
pub use plan_check::{CheckedPlan, PlanRefusal, check_plan};
pub use view::RobotView;
