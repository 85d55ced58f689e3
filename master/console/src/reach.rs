//! The planner's reach model: the simulated arm's own inverse
//! kinematics (the ambulance checks every plan with the same kinematics, so a plan this
//! accepts is one the ambulance can run).

use nalgebra::Isometry3;
use teleecho_master_core::plan::ReachModel;
use teleecho_robot_model::Arm;
use teleecho_robot_model::JOINTS;

/// Reach by inverse kinematics, each solve warm-started from the last along a path.
pub struct IkReach {
    /// The arm, with the ambulance's joint margin.
    pub arm: Arm,
    /// The arm's joints when the path starts.
    pub start_rad: [f64; JOINTS],
    seed_rad: [f64; JOINTS],
}

impl IkReach {
    /// Reach for `arm` starting from joints `start_rad`.
    pub fn new(arm: Arm, start_rad: [f64; JOINTS]) -> IkReach {
        IkReach {
            arm,
            start_rad,
            seed_rad: start_rad,
        }
    }
}

impl ReachModel for IkReach {
    fn reaches(&mut self, robot_base_from_probe_tip: &Isometry3<f64>) -> bool {
        match self
            .arm
            .solve_probe_tip(robot_base_from_probe_tip, &self.seed_rad)
        {
            Ok(solution) if self.arm.near_limit(&solution.q).is_none() => {
                self.seed_rad = solution.q;
                true
            }
            _ => false,
        }
    }

    fn restart(&mut self) {
        self.seed_rad = self.start_rad;
    }
}
