//! A silent ambulance and answers that never come.

use std::time::Duration;

use teleecho_protocol::{CommandBody, RobotMode};

use super::{Bench, TICK, failed};
use crate::flow::{Approver, FlowConfig, FlowError, Outcome};

#[test]
fn a_lost_link_while_running_fails_the_target_at_once() {
    let mut bench = Bench::ready(FlowConfig::default());
    let plan_id = bench.running("FAST RUQ");
    bench.status(RobotMode::Contact, None, Some(plan_id));
    bench.silent = true;
    bench.advance(Duration::from_millis(100));
    assert!(bench.outcomes().is_empty(), "within the peer timeout");
    bench.advance(Duration::from_millis(200));
    let outcome = bench.outcome();
    assert!(
        failed(outcome).starts_with("the link was lost"),
        "{outcome:?}"
    );
    assert!(outcome.contact);
    assert!(bench.flow.stage().is_idle());
    assert!(bench.logged("it holds or retracts on its own"));
    assert_eq!(
        bench.flow.choose("FAST LUQ", &bench.session),
        Err(FlowError::PeerLost)
    );
    // Heard again: the late statuses of the lost plan change nothing; a new target may start.
    bench.silent = false;
    bench.advance(Duration::from_millis(100));
    bench.status(RobotMode::Holding, None, None);
    assert_eq!(bench.outcomes().len(), 1);
    bench.choose("FAST LUQ");
}

#[test]
fn a_lost_link_voids_a_held_plan_but_not_the_plan_being_made() {
    let mut bench = Bench::ready(FlowConfig::default());
    bench.held("FAST RUQ");
    bench.silent = true;
    bench.advance(Duration::from_millis(300));
    assert!(failed(bench.outcome()).starts_with("the link was lost"));

    let mut bench = Bench::ready(FlowConfig::default());
    let plan_id = bench.choose("FAST RUQ");
    bench.silent = true;
    bench.advance(Duration::from_millis(300));
    assert!(bench.outcomes().is_empty());
    bench.silent = false;
    bench.advance(Duration::from_millis(100));
    bench.planned(plan_id);
    assert!(matches!(
        bench.last_command().body,
        CommandBody::Plan(ref p) if p.plan_id == plan_id
    ));
}

#[test]
fn an_approval_without_an_answer_fails_after_the_deadline_and_is_aborted() {
    let mut bench = Bench::ready(FlowConfig::default());
    let (plan_id, hash) = bench.held("FAST RUQ");
    bench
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
    assert_eq!(
        bench.flow.poll_timeout(),
        Some(bench.now + Duration::from_secs(5))
    );
    bench.advance(Duration::from_millis(4_990));
    assert!(bench.outcomes().is_empty());
    bench.advance(Duration::from_millis(20));
    assert_eq!(
        failed(bench.outcome()),
        "no answer to the approval within 5.0 s; abort sent"
    );
    assert!(matches!(
        bench.last_command().body,
        CommandBody::Abort(ref a) if a.plan_id == Some(plan_id)
    ));
    // A late Ack of the approval starts nothing in the console.
    bench.ack(bench.seq_of("approval"));
    assert!(bench.flow.stage().is_idle());
}

#[test]
fn a_proposal_without_an_answer_fails_after_the_deadline() {
    let mut bench = Bench::ready(FlowConfig::default());
    let plan_id = bench.choose("FAST RUQ");
    bench.planned(plan_id);
    bench.advance(Duration::from_secs(6));
    assert_eq!(
        failed(bench.outcome()),
        "no answer to the proposal within 5.0 s; abort sent"
    );
    bench.ack(bench.seq_of("plan"));
    assert!(
        bench.flow.stage().is_idle(),
        "a late hold is not approvable"
    );
}

#[test]
fn a_retraction_without_an_answer_fails_after_the_deadline() {
    let mut bench = Bench::ready(FlowConfig::window());
    bench.running("FAST RUQ");
    bench.advance(TICK);
    bench
        .flow
        .retract(bench.now, &mut bench.session)
        .expect("sent");
    bench.advance(Duration::from_secs(6));
    assert_eq!(
        failed(bench.outcome()),
        "no answer to the retraction within 5.0 s"
    );
}

#[test]
fn a_session_that_ends_ends_the_target_and_the_registration() {
    let mut bench = Bench::ready(FlowConfig::default());
    bench.running("FAST RUQ");
    bench.flow.session_ended("closed by the operator");
    bench.pump();
    assert_eq!(
        bench.outcome().outcome,
        Outcome::Failed("the session ended: closed by the operator".into())
    );
    assert!(!bench.flow.fit_approved());
    assert!(bench.flow.robot_state().is_none());
}
