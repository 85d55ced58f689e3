//! The supervisor's answers to admitted commands, one rule at a time.
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]

use std::collections::VecDeque;
use std::time::Duration;

use teleecho_protocol::{
    Abort, Approval, CommandBody, EStop, ModeRequest, NackReason, Plan, PlanHash, PlanId, Pose,
    RequestedMode, RobotMode, Waypoint,
};
use teleecho_slave_core::{Envelope, ExecRequest, Supervisor};

fn plan(id: u64) -> Plan {
    let pose = Pose::from_translation([0.5, 0.0, 0.4]);
    Plan {
        plan_id: PlanId(id),
        label: "test".into(),
        waypoints: vec![Waypoint {
            time_from_start_s: 0.0,
            robot_base_from_probe_tip: pose,
        }],
        robot_base_from_goal: pose,
        contact_force_n: 5.0,
        max_speed_m_per_s: 0.1,
        scan: Vec::new(),
        force_band_n: 1.0,
    }
}

fn approval(plan: &Plan, expires_at_us: u64) -> CommandBody {
    CommandBody::Approval(Approval {
        plan_id: plan.plan_id,
        plan_hash: PlanHash::of(plan).expect("hash"),
        operator: "dr".into(),
        expires_at_us,
    })
}

struct Fixture {
    supervisor: Supervisor,
    exec: VecDeque<ExecRequest>,
}

impl Fixture {
    fn new() -> Fixture {
        Fixture {
            supervisor: Supervisor::new(Envelope::default(), Duration::from_secs(30)),
            exec: VecDeque::new(),
        }
    }

    fn handle(&mut self, now_us: u64, body: CommandBody) -> Result<(), NackReason> {
        self.supervisor
            .handle(now_us, "console", body, &mut self.exec)
    }

    fn drain(&mut self) -> Vec<ExecRequest> {
        self.exec.drain(..).collect()
    }
}

#[test]
fn proposing_moves_nothing_and_approval_runs_the_plan_once() {
    let mut f = Fixture::new();
    let p = plan(1);
    assert_eq!(f.handle(0, CommandBody::Plan(p.clone())), Ok(()));
    assert_eq!(f.supervisor.awaiting_approval(), Some(PlanId(1)));
    assert!(f.drain().is_empty());
    assert_eq!(f.handle(10, approval(&p, 1_000_000)), Ok(()));
    assert!(matches!(f.drain().as_slice(), [ExecRequest::RunPlan(r)] if r.plan == p));
    assert_eq!(f.supervisor.mode(), RobotMode::Moving);
    assert_eq!(f.supervisor.active_plan(), Some(PlanId(1)));
    assert_eq!(
        f.handle(20, approval(&p, 1_000_000)),
        Err(NackReason::ApprovalReplayed)
    );
    assert!(f.drain().is_empty());
}

#[test]
fn an_approval_at_its_expiry_instant_is_void() {
    let mut f = Fixture::new();
    let p = plan(1);
    f.handle(0, CommandBody::Plan(p.clone())).expect("held");
    assert_eq!(
        f.handle(500, approval(&p, 500)),
        Err(NackReason::ApprovalExpired {
            expires_at_us: 500,
            now_us: 500
        })
    );
    assert_eq!(f.handle(499, approval(&p, 500)), Ok(()));
}

#[test]
fn a_new_plan_cannot_be_proposed_while_one_runs_but_abort_always_works() {
    let mut f = Fixture::new();
    let p = plan(1);
    f.handle(0, CommandBody::Plan(p.clone())).expect("held");
    f.handle(1, approval(&p, 1_000_000)).expect("approved");
    f.drain();
    assert!(matches!(
        f.handle(2, CommandBody::Plan(plan(2))),
        Err(NackReason::InvalidState { .. })
    ));
    assert!(matches!(
        f.handle(
            3,
            CommandBody::ModeRequest(ModeRequest {
                mode: RequestedMode::Idle
            })
        ),
        Err(NackReason::InvalidState { .. })
    ));
    assert_eq!(
        f.handle(
            4,
            CommandBody::Abort(Abort {
                plan_id: Some(PlanId(77))
            })
        ),
        Ok(())
    );
    assert_eq!(f.drain(), vec![ExecRequest::Abort]);
    assert_eq!(f.supervisor.mode(), RobotMode::Holding);
    assert_eq!(f.supervisor.active_plan(), None);
    assert_eq!(f.handle(5, CommandBody::Plan(plan(2))), Ok(()));
}

#[test]
fn estop_latches_refuses_motion_and_clearing_only_holds() {
    let mut f = Fixture::new();
    let p = plan(1);
    f.handle(0, CommandBody::Plan(p.clone())).expect("held");
    f.handle(
        1,
        CommandBody::EStop(EStop {
            reason: "key".into(),
        }),
    )
    .expect("stop");
    assert!(f.supervisor.estop_latched());
    assert_eq!(
        f.supervisor.awaiting_approval(),
        None,
        "the held plan is void"
    );
    assert_eq!(
        f.handle(2, approval(&p, 1_000_000)),
        Err(NackReason::EStopLatched)
    );
    assert_eq!(
        f.handle(
            3,
            CommandBody::ModeRequest(ModeRequest {
                mode: RequestedMode::Retract
            })
        ),
        Err(NackReason::EStopLatched)
    );
    // A second e-stop is accepted (stopping is always allowed) and abort too.
    assert_eq!(
        f.handle(
            4,
            CommandBody::EStop(EStop {
                reason: "again".into()
            })
        ),
        Ok(())
    );
    assert_eq!(
        f.handle(5, CommandBody::Abort(Abort { plan_id: None })),
        Ok(())
    );
    assert_eq!(f.supervisor.mode(), RobotMode::EStop);
    assert_eq!(f.handle(6, CommandBody::EStopClear), Ok(()));
    assert!(!f.supervisor.estop_latched());
    assert_eq!(f.supervisor.mode(), RobotMode::Holding);
    let requests = f.drain();
    assert!(
        matches!(requests.first(), Some(ExecRequest::EStop { reason }) if reason == "console: key")
    );
    assert_eq!(requests.last(), Some(&ExecRequest::EStopClear));
    assert!(
        !requests
            .iter()
            .any(|r| matches!(r, ExecRequest::RunPlan(_)))
    );
}

#[test]
fn link_loss_voids_plans_and_refuses_new_ones_until_restored() {
    let mut f = Fixture::new();
    let p = plan(1);
    f.handle(0, CommandBody::Plan(p.clone())).expect("held");
    f.supervisor.on_link_lost(&mut f.exec);
    f.supervisor.on_link_lost(&mut f.exec);
    assert_eq!(f.drain(), vec![ExecRequest::LinkLost], "reported once");
    assert_eq!(f.supervisor.awaiting_approval(), None);
    assert!(matches!(
        f.handle(1, CommandBody::Plan(plan(2))),
        Err(NackReason::InvalidState { .. })
    ));
    f.supervisor.on_link_restored(&mut f.exec);
    assert_eq!(f.drain(), vec![ExecRequest::LinkRestored]);
    assert_eq!(
        f.handle(2, approval(&p, 1_000_000)),
        Err(NackReason::UnknownPlan { plan_id: PlanId(1) }),
        "the plan held before the loss is gone"
    );
}

#[test]
fn a_stop_on_the_patient_is_assumed_a_retraction_never_a_hold() {
    use teleecho_slave_core::robot::ControllerEvent;
    for abort in [false, true] {
        for (loop_mode, assumed) in [
            (RobotMode::Contact, RobotMode::Retracting),
            (RobotMode::Scanning, RobotMode::Retracting),
            (RobotMode::Approaching, RobotMode::Retracting),
            (RobotMode::Retracting, RobotMode::Retracting),
            (RobotMode::Moving, RobotMode::Holding),
        ] {
            let mut f = Fixture::new();
            f.supervisor
                .on_controller_event(&ControllerEvent::ModeChanged {
                    mode: loop_mode,
                    requests_handled: 0,
                });
            if abort {
                assert_eq!(
                    f.handle(1, CommandBody::Abort(Abort { plan_id: None })),
                    Ok(())
                );
                assert_eq!(f.drain(), vec![ExecRequest::Abort]);
            } else {
                f.supervisor.on_link_lost(&mut f.exec);
            }
            // The loop lifts the probe off the patient (an abort or a lost link while
            // pressing retracts); until it reports, the status must not say the arm is
            // at rest.
            assert_eq!(
                f.supervisor.mode(),
                assumed,
                "from {loop_mode:?}, abort {abort}"
            );
        }
    }
}
