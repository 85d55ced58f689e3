//! [`FlowConfig`]: the exam flow's policy and deadlines.

use std::time::Duration;

/// How one [`crate::flow::ExamFlow`] behaves: who ends the contact, and how long it waits
/// for the ambulance before it gives a target up.
#[derive(Debug, Clone, PartialEq)]
pub struct FlowConfig {
    /// `Some(hold)`: the flow itself asks for the retraction once the probe has held
    /// contact this long, and every followed plan ends with a retraction and the arm at
    /// rest (the headless exam and the demo autopilot). `None`: the operator retracts
    /// when the image is taken (the console's window).
    pub hold_contact: Option<Duration>,
    /// How long the ambulance may take to answer a proposal, an approval or a stop
    /// (retract, abort, e-stop) before the flow gives the target up as failed. It answers
    /// within a round trip; this only catches a link that carries nothing.
    pub answer_timeout: Duration,
    /// `Some(limit)`: the longest the arm may take from the approval's acceptance to
    /// contact, and from a stop's acceptance to rest, before the flow aborts the plan (to
    /// contact) or gives it up (to rest). `None`: no limit (an operator watches).
    pub motion_timeout: Option<Duration>,
    /// Whether [`crate::flow::Approver::Autopilot`] may approve. Only on a simulated
    /// ambulance: the autopilot stands in for the operator in demos and tests, and a
    /// clinical session has a person approve every plan.
    pub allow_autopilot: bool,
    /// Whether a goal needs the operator's approval of the registration (the fit the
    /// targets come from). `false` only where plans come from the simulated ambulance's
    /// own patient rather than from a fit (the loopback demo exam).
    pub require_registration: bool,
}

impl FlowConfig {
    /// The console's window: the operator retracts, no motion limit (the operator
    /// watches the arm), no autopilot.
    pub fn window() -> FlowConfig {
        FlowConfig {
            hold_contact: None,
            motion_timeout: None,
            ..FlowConfig::default()
        }
    }

    /// An unattended run on the simulated ambulance (the headless exam, the demo
    /// autopilot): contact held for `hold`, then retracted by the flow; the autopilot
    /// may approve.
    pub fn unattended(hold: Duration) -> FlowConfig {
        FlowConfig {
            hold_contact: Some(hold),
            allow_autopilot: true,
            ..FlowConfig::default()
        }
    }
}

impl Default for FlowConfig {
    /// Contact held 3 s, answers within 5 s, landings and retractions within 40 s (what
    /// the headless exam waited for before the flow), no autopilot, a registration
    /// required.
    fn default() -> Self {
        FlowConfig {
            hold_contact: Some(Duration::from_secs(3)),
            answer_timeout: Duration::from_secs(5),
            motion_timeout: Some(Duration::from_secs(40)),
            allow_autopilot: false,
            require_registration: true,
        }
    }
}
