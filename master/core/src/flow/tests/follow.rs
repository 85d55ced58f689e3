//! Following an accepted plan: contact, the hold, the retraction, the outcome at rest.

use std::time::Duration;

use teleecho_protocol::{CommandBody, FaultCode, ModeRequest, RequestedMode, RobotMode};

use super::{Bench, TICK, failed};
use crate::flow::{Approver, FlowConfig, FlowOutput, Outcome, Stage, StopKind};

fn retractions(bench: &Bench) -> usize {
    bench
        .commands()
        .iter()
        .filter(|c| {
            c.body
                == CommandBody::ModeRequest(ModeRequest {
                    mode: RequestedMode::Retract,
                })
        })
        .count()
}

#[test]
fn an_unattended_landing_holds_contact_for_its_time_retracts_and_is_reached_with_its_forces() {
    let mut bench = Bench::ready(FlowConfig::default());
    let (plan_id, hash) = bench.held("FAST RUQ");
    assert!(bench.outputs.contains(&FlowOutput::Held { plan_id, hash }));
    let approval_seq = bench
        .flow
        .approve(
            bench.now,
            plan_id,
            hash,
            Approver::Operator("alice".into()),
            &mut bench.session,
        )
        .expect("approvable");
    bench.pump();
    let approval = bench.approvals().pop().expect("an approval on the wire");
    assert_eq!(
        (
            approval.plan_id,
            approval.plan_hash,
            approval.operator.as_str()
        ),
        (plan_id, hash, "alice")
    );
    assert!(matches!(bench.flow.stage(), Stage::Approved { .. }));

    bench.ack(approval_seq);
    assert!(bench.outputs.contains(&FlowOutput::Accepted {
        plan_id,
        contact_force_n: 5.0
    }));
    for mode in [RobotMode::Moving, RobotMode::Approaching] {
        bench.status(mode, None, Some(plan_id));
        assert!(
            bench
                .outputs
                .contains(&FlowOutput::Following { plan_id, mode })
        );
    }
    bench.wrench(0.3); // before contact: not a contact force
    bench.status(RobotMode::Contact, None, Some(plan_id));
    assert!(bench.outputs.contains(&FlowOutput::Contact { plan_id }));
    assert!(bench.flow.stage().contact());
    for force_n in [4.8, 5.2, 5.0] {
        bench.wrench(force_n);
        bench.advance(Duration::from_millis(900));
    }
    assert_eq!(retractions(&bench), 0, "2.7 s of a 3 s hold");
    bench.advance(Duration::from_millis(400));
    assert_eq!(retractions(&bench), 1, "the flow retracts after the hold");
    assert!(bench.outputs.contains(&FlowOutput::RetractRequested {
        plan_id,
        automatic: true
    }));
    bench.wrench(9.0); // lifting off: not part of the hold

    // A status the ambulance sent before it handled the retraction is not its end.
    bench.status(RobotMode::Holding, None, None);
    assert!(bench.flow.stage().is_running());
    bench.ack(bench.seq_of("mode_request"));
    bench.status(RobotMode::Retracting, None, Some(plan_id));
    assert!(bench.outcomes().is_empty());
    bench.status(RobotMode::Holding, None, None);

    let outcome = bench.outcome();
    assert_eq!(outcome.outcome, Outcome::Reached);
    assert_eq!(outcome.forces_n, vec![4.8, 5.2, 5.0]);
    assert_eq!(outcome.median_force_n(), Some(5.0));
    assert_eq!(outcome.max_force_n(), Some(5.2));
    assert_eq!(outcome.approver, Some(Approver::Operator("alice".into())));
    assert_eq!((outcome.hash, outcome.contact), (Some(hash), true));
    assert!(bench.flow.stage().is_idle());
    assert!(bench.logged("contact force 5.00 N, median of 3 samples"));
    // The next target may be chosen at once.
    bench.choose("FAST LUQ");
}

#[test]
fn in_the_window_the_operator_retracts_and_only_statuses_after_its_ack_count() {
    let mut bench = Bench::ready(FlowConfig::window());
    let plan_id = bench.running("FAST RUQ");
    bench.status(RobotMode::Contact, None, Some(plan_id));
    bench.advance(Duration::from_secs(30));
    assert_eq!(retractions(&bench), 0, "the operator ends the contact");
    assert_eq!(bench.flow.poll_timeout(), None, "nothing waits on time");

    bench
        .flow
        .retract(bench.now, &mut bench.session)
        .expect("sent");
    bench.pump();
    assert!(bench.outputs.contains(&FlowOutput::RetractRequested {
        plan_id,
        automatic: false
    }));
    assert!(matches!(
        bench.flow.stage(),
        Stage::Running {
            stopping: Some(StopKind::Retract { automatic: false }),
            ..
        }
    ));
    bench.status(RobotMode::Idle, None, None);
    assert!(
        bench.outcomes().is_empty(),
        "sent before the retraction's Ack"
    );
    bench.ack(bench.seq_of("mode_request"));
    bench.status(RobotMode::Holding, None, None);
    assert_eq!(bench.outcome().outcome, Outcome::Reached);
}

#[test]
fn a_fault_in_contact_fails_the_target_once_the_arm_rests() {
    let mut bench = Bench::ready(FlowConfig::window());
    let plan_id = bench.running("FAST RUQ");
    bench.status(RobotMode::Contact, None, Some(plan_id));
    bench.fault(
        FaultCode::ForceLimit,
        "axial force 21 N over the cap; retracting",
    );
    bench.status(RobotMode::Retracting, None, Some(plan_id));
    assert!(bench.outcomes().is_empty(), "followed until the arm rests");
    bench.status(RobotMode::Fault, None, None);
    let outcome = bench.outcome();
    assert!(failed(outcome).contains("ForceLimit"), "{outcome:?}");
    assert!(outcome.contact);
    assert!(bench.logged("ambulance fault ForceLimit"));
}

#[test]
fn unattended_a_plan_the_robot_loop_refused_still_ends_with_a_retraction_and_fails() {
    let mut bench = Bench::ready(FlowConfig::default());
    let plan_id = bench.running("FAST RUQ");
    bench.fault(
        FaultCode::PlanRefused,
        "plan#1 refused before motion: out of reach",
    );
    bench.status(RobotMode::Holding, None, None);
    assert_eq!(retractions(&bench), 1, "the landing ends at the entry pose");
    assert!(bench.outcomes().is_empty());
    bench.ack(bench.seq_of("mode_request"));
    bench.status(RobotMode::Holding, None, None);
    let outcome = bench.outcome();
    assert!(failed(outcome).contains("PlanRefused"), "{outcome:?}");
    assert!(!outcome.contact);
    assert_eq!(outcome.plan_id, plan_id);
}

#[test]
fn a_landing_without_contact_within_the_motion_limit_is_aborted_and_fails() {
    let config = FlowConfig {
        motion_timeout: Some(Duration::from_secs(10)),
        ..FlowConfig::default()
    };
    let mut bench = Bench::ready(config);
    let plan_id = bench.running("FAST RUQ");
    bench.advance(Duration::from_millis(9_900));
    assert!(!bench.commands().iter().any(|c| c.body.name() == "abort"));
    bench.advance(Duration::from_millis(200));
    let abort = bench.last_command();
    assert!(matches!(abort.body, CommandBody::Abort(ref a) if a.plan_id == Some(plan_id)));
    bench.ack(abort.seq);
    bench.status(RobotMode::Holding, None, None);
    assert_eq!(failed(bench.outcome()), "no contact within 10 s");
}

#[test]
fn an_operator_retraction_before_contact_is_an_abort_of_the_target() {
    let mut bench = Bench::ready(FlowConfig::window());
    bench.running("FAST RUQ");
    bench.advance(TICK);
    bench
        .flow
        .retract(bench.now, &mut bench.session)
        .expect("sent");
    bench.pump();
    bench.ack(bench.seq_of("mode_request"));
    bench.status(RobotMode::Holding, None, None);
    assert_eq!(
        bench.outcome().outcome,
        Outcome::Aborted("retracted by the operator before contact".into())
    );
}
