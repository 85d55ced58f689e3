//! What the controller reports back to the rest of the slave: mode changes, faults, plan
//! refusals and landings. The agent relays faults on the control link and the supervisor
//! learns the real mode from here.

use teleecho_protocol::{FaultCode, PlanId, RobotMode};

/// One thing that happened in the robot loop.
#[derive(Debug, Clone, PartialEq)]
pub enum ControllerEvent {
    /// The controller entered a new mode, or handled a request that left its mode as it
    /// was (so the supervisor learns the loop's real mode after every request it sends).
    ModeChanged {
        /// The mode now.
        mode: RobotMode,
        /// How many requests the controller had handled when it reported this mode,
        /// counting the one being handled. The reports travel back on their own queue, so
        /// a report can reach the supervisor after it sent further requests: one with
        /// fewer requests handled than were sent predates some of them and says nothing
        /// about their outcome.
        requests_handled: u64,
    },
    /// A limit was breached or a sensor failed; `detail` says what was done about it.
    Fault {
        /// The category.
        code: FaultCode,
        /// What happened and the reaction.
        detail: String,
    },
    /// An approved plan failed the loop's own check before its first tick; nothing moved.
    PlanRefused {
        /// The plan.
        plan_id: PlanId,
        /// Why.
        detail: String,
    },
    /// The probe reached contact and the force settled at the setpoint.
    Landed {
        /// The plan.
        plan_id: PlanId,
        /// The settled (filtered) force, newtons.
        force_n: f64,
    },
    /// The plan is no longer active (finished by retraction, aborted, or stopped by a fault).
    PlanEnded {
        /// The plan.
        plan_id: PlanId,
    },
}
