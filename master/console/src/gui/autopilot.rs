//! The demo autopilot (`--autopilot`): plays the operator through the exam of the shown
//! protocol, with the same commands the operator's widgets issue, each logged as the
//! autopilot's. It makes the screenshot and the frame-time benchmark reproducible; a
//! clinical session never runs it.

use super::command::{Command, CommandQueue, Source};
use super::snapshot::{Phase, Snapshot, TargetStatus};

/// Fits to watch before approving the registration.
const FITS_BEFORE_APPROVAL: u64 = 15;
/// Seconds of contact before retracting.
const CONTACT_S: f64 = 3.0;

/// Where the autopilot is.
#[derive(Debug, Default)]
pub struct Autopilot {
    /// When contact began at the current target (snapshot seconds).
    contact_since_s: Option<f64>,
    /// The plan whose approval or retraction was already asked for.
    acted_on: Option<(teleecho_protocol::PlanId, bool)>,
    /// Whether the exam is over (every target visited).
    done: bool,
}

impl Autopilot {
    /// Whether every target has been visited.
    pub fn done(&self) -> bool {
        self.done
    }

    /// Looks at the snapshot and queues the operator's next step, if any.
    pub fn step(&mut self, view: &Snapshot, queue: &mut CommandQueue) {
        if view.connection.phase != Phase::Connected || self.done {
            return;
        }
        let Some(fit) = &view.fit else { return };
        if !view.fit_approved {
            if fit.trustworthy && fit.updates >= FITS_BEFORE_APPROVAL {
                queue.push(Source::Autopilot, Command::ApproveFit);
            }
            return;
        }
        if let Some(execution) = &view.execution {
            if execution.contact {
                let since = *self.contact_since_s.get_or_insert(view.now_s);
                if view.now_s - since >= CONTACT_S
                    && self.acted_on != Some((execution.plan_id, true))
                {
                    self.acted_on = Some((execution.plan_id, true));
                    queue.push(Source::Autopilot, Command::Retract);
                }
            }
            return;
        }
        self.contact_since_s = None;
        if let Some(plan) = &view.plan {
            if plan.held && !plan.approved && self.acted_on != Some((plan.plan_id, false)) {
                self.acted_on = Some((plan.plan_id, false));
                queue.push(
                    Source::Autopilot,
                    Command::ApprovePlan {
                        plan_id: plan.plan_id,
                        hash: plan.hash,
                    },
                );
            }
            return;
        }
        if view
            .targets
            .iter()
            .any(|t| matches!(t.status, TargetStatus::Planning | TargetStatus::Executing))
        {
            return;
        }
        match view.targets.iter().find(|t| t.status == TargetStatus::Open) {
            Some(next) => queue.push(Source::Autopilot, Command::PlanTarget(next.name.clone())),
            None => self.done = true,
        }
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;
    use crate::gui::snapshot::tests::held_plan;
    use crate::gui::snapshot::{ExecutionView, FitView, TargetView};

    fn connected(updates: u64, approved: bool) -> Snapshot {
        let mut view = Snapshot::default();
        view.connection.phase = Phase::Connected;
        view.fit = Some(FitView {
            rms_mm: 1.5,
            inlier_share: 0.9,
            trustworthy: true,
            reason: None,
            params_sd: vec![],
            vertices_m: Arc::new(vec![]),
            version: updates,
            robot_base_from_model: nalgebra::Isometry3::identity(),
            update_ms: 5.0,
            updates,
        });
        view.fit_approved = approved;
        view.targets = ["a", "b"]
            .iter()
            .map(|name| TargetView {
                name: (*name).into(),
                position_m: None,
                status: TargetStatus::Open,
            })
            .collect();
        view
    }

    fn step(autopilot: &mut Autopilot, view: &Snapshot) -> Vec<Command> {
        let mut queue = CommandQueue::default();
        autopilot.step(view, &mut queue);
        queue
            .drain()
            .into_iter()
            .inspect(|i| assert_eq!(i.source, Source::Autopilot))
            .map(|i| i.command)
            .collect()
    }

    #[test]
    fn it_approves_a_settled_fit_then_plans_approves_once_and_retracts_after_contact() {
        let mut autopilot = Autopilot::default();
        assert!(step(&mut autopilot, &connected(3, false)).is_empty());
        assert_eq!(
            step(&mut autopilot, &connected(20, false)),
            vec![Command::ApproveFit]
        );
        let mut view = connected(20, true);
        assert_eq!(
            step(&mut autopilot, &view),
            vec![Command::PlanTarget("a".into())]
        );
        view.plan = Some(held_plan(1));
        let approve = Command::ApprovePlan {
            plan_id: teleecho_protocol::PlanId(1),
            hash: teleecho_protocol::PlanHash([1; 32]),
        };
        assert_eq!(step(&mut autopilot, &view), vec![approve]);
        assert!(step(&mut autopilot, &view).is_empty(), "approves once");
        view.execution = Some(ExecutionView {
            plan_id: teleecho_protocol::PlanId(1),
            target: "a".into(),
            progress: 1.0,
            stage: "in contact".into(),
            contact: true,
        });
        view.now_s = 10.0;
        assert!(step(&mut autopilot, &view).is_empty());
        view.now_s = 13.5;
        assert_eq!(step(&mut autopilot, &view), vec![Command::Retract]);
        assert!(step(&mut autopilot, &view).is_empty(), "retracts once");
        view.execution = None;
        view.plan = None;
        view.targets[0].status = TargetStatus::Reached;
        view.targets[1].status = TargetStatus::Refused("unreachable".into());
        assert!(step(&mut autopilot, &view).is_empty());
        assert!(autopilot.done());
    }

    #[test]
    fn it_does_nothing_without_a_session() {
        let mut autopilot = Autopilot::default();
        let mut view = connected(20, false);
        view.connection.phase = Phase::Disconnected;
        assert!(step(&mut autopilot, &view).is_empty());
    }
}
