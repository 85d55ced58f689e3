//! Operator commands. Every action the console's UI, an input device or the autopilot
//! takes is one of these: pushed on a [`CommandQueue`] while a frame is drawn, drained
//! once per frame into the backend, and logged there with who issued it. The UI never
//! touches the session or the robot itself, so every action is one value to test, log and
//! audit.

use std::net::SocketAddr;
use std::path::PathBuf;

use teleecho_master_core::shape::Protocol;
use teleecho_protocol::{PlanHash, PlanId};

pub use crate::local::LoopbackRequest;

/// Connecting to a remote ambulance.
#[derive(Debug, Clone, PartialEq)]
pub struct RemoteRequest {
    /// The ambulance's control address (UDP, QUIC).
    pub address: SocketAddr,
    /// The ambulance's name, as its certificate carries it.
    pub ambulance: String,
    /// The certificate directory: ca.crt and this console's identity.
    pub certs: PathBuf,
    /// Which identity of the directory to present (`console` or `observer`).
    pub identity: String,
    /// Zenoh endpoints of the ambulance's data plane (its point-cloud stream).
    pub zenoh_connect: Vec<String>,
    /// The fleet the ambulance belongs to on zenoh.
    pub fleet: String,
    /// How long to wait for the ambulance to answer.
    pub connect_timeout: std::time::Duration,
}

/// What the operator (or a device, or the autopilot) asks for.
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    /// Start a simulated ambulance and connect to it.
    StartLoopback(LoopbackRequest),
    /// Connect to a remote ambulance.
    Connect(RemoteRequest),
    /// List the ambulances of a fleet that are online (zenoh liveliness).
    ListAmbulances {
        /// Zenoh endpoints to ask through.
        zenoh_connect: Vec<String>,
        /// The fleet.
        fleet: String,
    },
    /// Close the session (and stop a loopback ambulance).
    Disconnect,
    /// The operator has looked at the fitted torso and accepts it (Zhang et al.'s
    /// registration approval): targets and plans may use it from now on.
    ApproveFit,
    /// Withdraw the fit's approval and fit afresh from the next frame.
    Refit,
    /// Show this protocol's targets.
    SelectProtocol(Protocol),
    /// Plan a landing on the named target of the model.
    PlanTarget(String),
    /// Plan a landing on a surface point the operator picked (robot base frame).
    PlanPicked {
        /// The point, metres.
        point_m: [f64; 3],
        /// The fitted surface's outward normal there.
        outward_normal: [f64; 3],
    },
    /// Approve the plan the operator was shown: only the confirmation of the approval
    /// dialog (or a device's hold-to-approve) issues this.
    ApprovePlan {
        /// The plan.
        plan_id: PlanId,
        /// The hash of the plan exactly as shown.
        hash: PlanHash,
    },
    /// Drop a proposed plan without running it (the ambulance voids it).
    DiscardPlan,
    /// Lift the probe off back to the entry pose.
    Retract,
    /// Stop whatever runs and hold; voids a plan awaiting approval.
    Abort,
    /// Emergency stop: latches on the ambulance until cleared.
    EStop,
    /// Release a latched emergency stop (nothing moves without a fresh approval).
    ClearEStop,
}

impl Command {
    /// One line for the log.
    pub fn describe(&self) -> String {
        match self {
            Command::StartLoopback(r) => format!(
                "start a loopback ambulance (breathing {}, camera seed {}, voxel {})",
                if r.breathing { "on" } else { "off" },
                r.seed.map_or("default".to_string(), |s| s.to_string()),
                r.voxel_mm
                    .map_or("default".to_string(), |mm| format!("{mm:.1} mm"))
            ),
            Command::Connect(r) => format!("connect to {} at {}", r.ambulance, r.address),
            Command::ListAmbulances { fleet, .. } => format!("list the ambulances of {fleet}"),
            Command::Disconnect => "disconnect".into(),
            Command::ApproveFit => "approve the registration (fit)".into(),
            Command::Refit => "re-fit the torso model".into(),
            Command::SelectProtocol(p) => format!("select the {} protocol", p.as_str()),
            Command::PlanTarget(name) => format!("plan to {name}"),
            Command::PlanPicked { point_m, .. } => format!(
                "plan to the picked point ({:.3}, {:.3}, {:.3}) m",
                point_m[0], point_m[1], point_m[2]
            ),
            Command::ApprovePlan { plan_id, hash } => format!("approve {plan_id} (hash {hash})"),
            Command::DiscardPlan => "discard the proposed plan".into(),
            Command::Retract => "retract the probe".into(),
            Command::Abort => "ABORT".into(),
            Command::EStop => "EMERGENCY STOP".into(),
            Command::ClearEStop => "clear the emergency stop".into(),
        }
    }
}

/// Who issued a command, for the audit log.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// The operator, with the mouse or keyboard on the console's widgets.
    Operator,
    /// The operator, through a 6-DoF input device.
    Device,
    /// The demo autopilot (`--autopilot`), never in a clinical session.
    Autopilot,
}

impl Source {
    /// Its name in the log.
    pub fn as_str(self) -> &'static str {
        match self {
            Source::Operator => "operator",
            Source::Device => "device",
            Source::Autopilot => "autopilot",
        }
    }
}

/// A command and who issued it.
#[derive(Debug, Clone, PartialEq)]
pub struct Issued {
    /// Who.
    pub source: Source,
    /// What.
    pub command: Command,
}

/// The commands of one frame, in the order they were issued.
#[derive(Debug, Default)]
pub struct CommandQueue {
    pending: Vec<Issued>,
}

impl CommandQueue {
    /// Queues `command` from `source`.
    pub fn push(&mut self, source: Source, command: Command) {
        self.pending.push(Issued { source, command });
    }

    /// Takes the queued commands, oldest first.
    pub fn drain(&mut self) -> Vec<Issued> {
        std::mem::take(&mut self.pending)
    }

    /// Whether nothing is queued.
    pub fn is_empty(&self) -> bool {
        self.pending.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_queue_hands_out_its_commands_in_order_once() {
        let mut queue = CommandQueue::default();
        queue.push(Source::Operator, Command::ApproveFit);
        queue.push(Source::Device, Command::EStop);
        let drained = queue.drain();
        assert_eq!(
            drained
                .iter()
                .map(|i| (i.source, i.command.clone()))
                .collect::<Vec<_>>(),
            vec![
                (Source::Operator, Command::ApproveFit),
                (Source::Device, Command::EStop)
            ]
        );
        assert!(queue.is_empty());
        assert!(queue.drain().is_empty());
    }
}
